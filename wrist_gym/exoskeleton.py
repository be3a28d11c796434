"""The TAWE exoskeleton composed with a forearm-hand model: mounting, the loop-closing weld, closure solve.

Mounting (``shared/reference/tawe.md``): the exo base sits at (-68.6, 12, 21.5) mm in the published forearm
frame and the wrist centre at (-6.28, 70, -41) mm; we identify the published wrist centre with the
ellipsoid centre at neutral, so the base is at P·(base − wrist centre) + (0, 0, c0) in our fixed frame
(P: published (x lateral, y distal, z dorsal) → ours (x dorsal, y lateral, z distal)), i.e. 62.5 mm dorsal,
62.3 mm radial and 58 mm proximal of the ellipsoid centre.

Hand cuff. The published hand-attachment offset is given in a hand frame we cannot reconstruct from the
published numbers (it places the cuff about 200 mm from where the linkage reaches at its neutral angles), so
we follow the J. Biomech. Eng. model's procedure: the exo starts at its published neutral angles
(0, 45, -90, 45, 0, 0)° with the wrist at neutral, and the hand cuff is defined where the exo's end frame is
then. A weld equality between the exo end site ``tawe_cuff`` and the hand site ``hand_cuff`` closes the loop:
2 wrist DOF + 6 exo joints − 6 weld constraints = 2 DOF, driven by the motors at J1 and J2.
"""
from __future__ import annotations

import importlib.resources
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

EXOSKELETONS = ("tawe",)
EXO_JOINTS = ("tawe_j1", "tawe_j2", "tawe_j3", "tawe_j4", "tawe_j5", "tawe_j6")
NEUTRAL_ANGLES = np.radians([0.0, 45.0, -90.0, 45.0, 0.0, 0.0])
_PUBLISHED_TO_FIXED = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_BASE_PUBLISHED = np.array([-68.6, 12.0, 21.5]) * 1e-3
_WRIST_CENTRE_PUBLISHED = np.array([-6.28, 70.0, -41.0]) * 1e-3


def check_exo(exo: str | None) -> str | None:
    if exo is not None and exo not in EXOSKELETONS:
        raise ValueError(f"unknown exoskeleton {exo!r}; valid: None, {', '.join(EXOSKELETONS)}")
    return exo


def base_position(c0: float) -> np.ndarray:
    """Exo base position in the fixed frame (m) for an ellipsoid with semi-axis c0 along z."""
    return _PUBLISHED_TO_FIXED @ (_BASE_PUBLISHED - _WRIST_CENTRE_PUBLISHED) + np.array([0.0, 0.0, c0])


def attach_tawe(spec: mujoco.MjSpec, c0: float, solref: Sequence[float], solimp: Sequence[float]) -> mujoco.MjSpec:
    """Attach the TAWE (assets/tawe.xml) to a forearm-hand spec and weld its cuff to the hand."""
    path = importlib.resources.files("wrist_gym.assets").joinpath("tawe.xml")
    with importlib.resources.as_file(path) as real_path:
        tawe = mujoco.MjSpec.from_file(str(real_path))
    frame = spec.worldbody.add_frame(pos=base_position(c0))
    spec.attach(tawe, frame=frame, prefix="tawe_")
    # Where the cuff is with the wrist and the exo at neutral: that pose, seen from the hand, is the hand cuff.
    model = spec.compile()
    data = mujoco.MjData(model)
    for name, angle in zip(EXO_JOINTS, NEUTRAL_ANGLES):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = angle
    mujoco.mj_kinematics(model, data)
    cuff = model.site("tawe_cuff").id
    hand = model.body("hand").id
    hand_rotation = data.xmat[hand].reshape(3, 3)
    local_pos = hand_rotation.T @ (data.site_xpos[cuff] - data.xpos[hand])
    local_mat = hand_rotation.T @ data.site_xmat[cuff].reshape(3, 3)
    local_quat = np.empty(4)
    mujoco.mju_mat2Quat(local_quat, local_mat.ravel())
    spec.body("hand").add_site(name="hand_cuff", pos=local_pos, quat=local_quat, size=[0.003] * 3, group=3)
    weld = spec.add_equality(name="tawe_cuff_to_hand", type=mujoco.mjtEq.mjEQ_WELD,
                             objtype=mujoco.mjtObj.mjOBJ_SITE, name1="tawe_cuff", name2="hand_cuff")
    weld.solref = list(solref)
    weld.solimp = list(solimp)
    return spec
