"""The installed package works outside the repository, and the shipped MJCF matches the builder."""
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from wrist_gym.model import MODEL_FILES, asset_path, build_model
from wrist_gym.parameters import make_parameters

OUTSIDE = """
import importlib.util, importlib.resources
import wrist_gym, wrist_gym.controllers, wrist_gym.benchmarks
assert importlib.util.find_spec("controllers") is None, "generic top-level 'controllers' installed"
assert importlib.util.find_spec("benchmarks") is None, "generic top-level 'benchmarks' installed"
assert importlib.resources.files("wrist_gym.assets").joinpath("wrist_ellipsoidal.xml").is_file()
w = wrist_gym.Wrist(); w.set_angles(0.2, -0.1); w.step(5)
print("ok")
"""


def test_package_imports_from_outside_the_repository(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run([sys.executable, "-c", OUTSIDE], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


@pytest.mark.parametrize("joint", list(MODEL_FILES))
def test_mjcf_file_holds_the_default_parameters(joint):
    """The literal numbers in assets/*.xml equal what the MjSpec builder writes for Eq. 32."""
    raw = mujoco.MjModel.from_xml_path(str(asset_path(MODEL_FILES[joint])))
    built = build_model(joint, make_parameters("paper"))
    for field in ("body_mass", "body_ipos", "body_inertia", "body_pos", "site_pos", "jnt_axis", "geom_size",
                  "geom_pos", "eq_solref", "eq_solimp", "dof_armature"):
        np.testing.assert_allclose(getattr(raw, field), getattr(built, field), atol=1e-12, err_msg=field)
    assert raw.opt.timestep == built.opt.timestep
    assert raw.opt.integrator == built.opt.integrator
    np.testing.assert_allclose(raw.opt.gravity, built.opt.gravity)


def test_auxiliary_bodies_carry_exactly_the_hand_inertia(joint="ellipsoidal"):
    """Total mass and centre of mass of all moving bodies equal the hand's (m, d0) at neutral."""
    params = make_parameters("paper")
    model = build_model(joint, params)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    moving = slice(1, None)
    total = model.body_mass[moving].sum()
    com = (model.body_mass[moving, None] * data.xipos[moving]).sum(axis=0) / total
    assert total == pytest.approx(params.mass, rel=1e-12)
    np.testing.assert_allclose(com, params.com_vector + [0.0, 0.0, params.c0], atol=1e-12)


def test_every_subpackage_is_listed_for_the_wheel():
    """Editable installs find unlisted subpackages; a wheel would silently miss them."""
    import pathlib
    import tomllib
    root = pathlib.Path(__file__).resolve().parents[1]
    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    for init in (root / "wrist_gym").rglob("__init__.py"):
        relative = init.parent.relative_to(root)
        assert ".".join(relative.parts) in listed, f"{relative} is not in [tool.setuptools] packages"
    for mapped in ("wrist_gym.assets", "wrist_gym.controllers", "wrist_gym.benchmarks", "wrist_gym.policies"):
        assert mapped in listed
