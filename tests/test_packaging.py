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
assert importlib.util.find_spec("studies") is None, "the repository's studies/ installed"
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


# --- the sdist and the wheel hold what they need -------------------------------------------------------------
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _build(kind, out):
    """Build the sdist or the wheel of this checkout with setuptools' PEP 517 backend (no isolation, no network:
    a few seconds); return the archive's member names, relative to the archive's root."""
    import shutil
    import tarfile
    import zipfile
    # from a clean copy: setuptools adds whatever a stale *.egg-info/SOURCES.txt lists, which would hide a file
    # that MANIFEST.in misses
    source = out / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "out", "build", "*.egg-info",
                                                                 "__pycache__", ".pytest_cache", "site"))
    code = f"from setuptools import build_meta as b; print(b.build_{kind}({str(out)!r}))"
    result = subprocess.run([sys.executable, "-c", code], cwd=source, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    archive = out / result.stdout.strip().splitlines()[-1]
    if kind == "sdist":
        with tarfile.open(archive) as tar:
            return {name.split("/", 1)[1] for name in tar.getnames() if "/" in name}
    with zipfile.ZipFile(archive) as whl:
        return set(whl.namelist())


def test_sdist_holds_tests_docs_examples_and_the_readme_images(tmp_path):
    import re
    members = _build("sdist", tmp_path)
    needed = {"LICENSE", "README.md", "Makefile", "constraints.txt", "mkdocs.yml", "pyproject.toml", "MANIFEST.in",
              "tests/conftest.py", "wrist_gym/py.typed"}
    needed |= {str(p.relative_to(ROOT)) for pattern in ("tests/*.py", "docs/*.md", "examples/*", "assets/*",
                                                        "benchmarks/suite_files/*.toml", "wrist_gym/policies/*",
                                                        "wrist_gym/rl/configs/*.toml")
               for p in ROOT.glob(pattern) if p.is_file() and "__pycache__" not in p.parts}
    assert any(n.endswith(".toml") for n in needed if n.startswith("examples/"))      # the training configs
    images = set(re.findall(r"\]\(([^)#\s]+\.(?:png|svg|jpg|gif))\)", (ROOT / "README.md").read_text()))
    assert images, "the README shows its picture and its headline figure"
    needed |= images
    # the figures the docs pages name (studies/figures/*.png, *.json) and the studies that make them ship too
    figures = {str(p.relative_to(ROOT)) for p in (ROOT / "studies" / "figures").glob("*") if p.is_file()}
    assert len(figures) >= 10
    needed |= figures
    needed |= {str(p.relative_to(ROOT)) for p in (ROOT / "studies").glob("*") if p.suffix in (".py", ".md")}
    missing = sorted(needed - members)
    assert not missing, f"not in the sdist (fix MANIFEST.in): {missing}"
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode == 0 and tracked.stdout:                      # in a git checkout: every tracked file
        untracked_ok = {".gitignore"}
        missing = sorted(set(tracked.stdout.split()) - members - untracked_ok)
        assert not missing, f"tracked files missing from the sdist (fix MANIFEST.in): {missing}"


def test_wheel_holds_the_package_data(tmp_path):
    members = _build("wheel", tmp_path)
    needed = {"wrist_gym/py.typed", "wrist_gym/assets/README.md", "wrist_gym/controllers/mpc.py",
              "wrist_gym/benchmarks/runner.py"}
    needed |= {f"wrist_gym/assets/{p.name}" for p in ROOT.glob("assets/*.xml")}
    needed |= {f"wrist_gym/benchmarks/suite_files/{p.name}" for p in ROOT.glob("benchmarks/suite_files/*.toml")}
    needed |= {f"wrist_gym/policies/{p.name}" for p in ROOT.glob("wrist_gym/policies/*") if p.suffix in (".pt", ".json")}
    needed |= {f"wrist_gym/rl/configs/{p.name}" for p in ROOT.glob("wrist_gym/rl/configs/*.toml")}   # training configs
    needed |= {f"wrist_gym/controllers/tuned/{p.name}" for p in ROOT.glob("controllers/tuned/*.json")}  # tuning cards
    assert len([n for n in needed if n.startswith("wrist_gym/controllers/tuned/")]) >= 8
    assert len([n for n in needed if n.startswith("wrist_gym/rl/configs/")]) >= 2
    assert len([n for n in needed if n.endswith(".pt")]) >= 2
    missing = sorted(needed - members)
    assert not missing, f"not in the wheel (fix [tool.setuptools.package-data]): {missing}"
    top = {name.split("/", 1)[0] for name in members if not name.split("/", 1)[0].endswith(".dist-info")}
    assert top == {"wrist_gym"}, f"the wheel installs other top-level names: {sorted(top - {'wrist_gym'})}"
    # the studies and their figures stay in the repository (studies/), outside the package
    studies = {p.stem for p in ROOT.glob("studies/*.py") if p.stem != "__init__"}
    assert len(studies) >= 6
    shipped = {n for n in members if any(n.endswith(f"/{s}.py") for s in studies) or "figures/" in n
               or n.endswith(".png")}
    assert not shipped, f"studies or figures in the wheel: {sorted(shipped)}"


STUDIES = sorted(p.stem for p in ROOT.glob("studies/*.py") if p.stem != "__init__")


@pytest.mark.parametrize("study", STUDIES)
def test_every_study_runs_from_the_repository_root(study):
    """``python -m studies.NAME --help`` from the repository root, the way studies/README.md runs them."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    result = subprocess.run([sys.executable, "-m", f"studies.{study}", "--help"], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.startswith("usage:"), result.stdout[:500]
