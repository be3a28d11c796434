"""The TAWE exoskeleton composed with a forearm-hand model: mounting, the loop-closing weld, closure solve.

Mounting (the published TAWE geometry of the J. Biomech. Eng. model): the exo base sits at (-68.6, 12, 21.5) mm in
the published forearm frame and the wrist centre at (-6.28, 70, -41) mm; we identify the published wrist centre with
the ellipsoid centre at neutral, so the base is at P·(base − wrist centre) + (0, 0, c0) in our fixed frame (P:
published (x lateral, y distal, z dorsal) → ours (x dorsal, y lateral, z distal)), i.e. 62.5 mm dorsal, 62.3 mm
radial and 58 mm proximal of the ellipsoid centre.

Hand cuff. The published hand-attachment offset is given in a hand frame we cannot reconstruct from the
published numbers (it places the cuff about 200 mm from where the linkage reaches at its neutral angles), so
we follow the J. Biomech. Eng. model's procedure: the exo starts at its published neutral angles
(0, 45, -90, 45, 0, 0)° with the wrist at neutral, and the hand cuff is defined where the exo's end frame is
then. A weld equality between the exo end site ``tawe_cuff`` and the hand site ``hand_cuff`` closes the loop:
2 wrist DOF + 6 exo joints − 6 weld constraints = 2 DOF, driven by the motors at J1 and J2.
"""
from __future__ import annotations

import importlib.resources
import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .parameters import GRAVITY

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy.typing as npt

    from .wrist import Wrist

EXOSKELETONS = ("tawe",)
EXO_JOINTS = ("tawe_j1", "tawe_j2", "tawe_j3", "tawe_j4", "tawe_j5", "tawe_j6")
NEUTRAL_ANGLES = np.radians([0.0, 45.0, -90.0, 45.0, 0.0, 0.0])
_PUBLISHED_TO_FIXED = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_BASE_PUBLISHED = np.array([-68.6, 12.0, 21.5]) * 1e-3
_WRIST_CENTRE_PUBLISHED = np.array([-6.28, 70.0, -41.0]) * 1e-3


def check_exo(exo: str | None) -> str | None:
    """``exo`` if it names an exoskeleton of ``EXOSKELETONS`` (or is None: the bare wrist).

    :param exo: the exoskeleton's name, or None.
    :returns: ``exo``.
    :raises ValueError: for an unknown exoskeleton.
    """
    if exo is not None and exo not in EXOSKELETONS:
        raise ValueError(f"unknown exoskeleton {exo!r}; valid: None, {', '.join(EXOSKELETONS)}")
    return exo


def base_position(c0: float) -> np.ndarray:
    """Exo base position in the fixed frame for an ellipsoid with semi-axis c0 along z.

    :param c0: the semi-axis along z, m.
    :returns: (3,), m.
    """
    return _PUBLISHED_TO_FIXED @ (_BASE_PUBLISHED - _WRIST_CENTRE_PUBLISHED) + np.array([0.0, 0.0, c0])


def attach_tawe(spec: mujoco.MjSpec, c0: float, solref: Sequence[float], solimp: Sequence[float]) -> mujoco.MjSpec:
    """Attach the TAWE (assets/tawe.xml) to a forearm-hand spec and weld its cuff to the hand.

    :param spec: the forearm-hand spec (changed in place).
    :param c0: the ellipsoid's semi-axis along z, m.
    :param solref: the cuff weld's solref.
    :param solimp: the cuff weld's solimp.
    :returns: ``spec``.
    """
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


class TaweLoop:
    """The TAWE's closed chain inside a composed :class:`~wrist_gym.wrist.Wrist`.

    Its joint indices, the loop-closing solve, the input Jacobian J_u and the cuff error. The wrist owns the MuJoCo
    model and its state; this object holds what only the exoskeleton needs (``Wrist.loop``; ``None`` for the bare
    wrist), so that the wrist's own code holds the forearm-hand alone.

    The last solved posture and its exo angles are kept (``solution``): closing the loop again starts from them (see
    :meth:`close`).

    :param wrist: the composed wrist.
    """

    def __init__(self, wrist: Wrist) -> None:
        m = wrist.model
        self.wrist = wrist
        self.index = np.array([int(m.jnt_qposadr[m.joint(n).id]) for n in EXO_JOINTS])   # qpos of J1..J6
        self.dofs = m.jnt_dofadr[[m.joint(n).id for n in EXO_JOINTS]]                     # qvel of J1..J6
        j1, j2 = self.dofs[:2].tolist()
        #: J1's and J2's rows of a tangent map: a slice where they are adjacent (a view, not a gather)
        self._motor_rows = slice(j1, j1 + 2) if j2 == j1 + 1 else self.dofs[:2]
        self.motors = (m.actuator("tawe_j1_motor").id, m.actuator("tawe_j2_motor").id)
        self.weld = m.equality("tawe_cuff_to_hand").id
        self.cuff_sites = (m.site("tawe_cuff").id, m.site("hand_cuff").id)
        self.solution = (np.zeros(2), NEUTRAL_ANGLES.copy())     # (posture, exo angles) last solved
        self.predict = True          # False while the model is built: continuation only (the same bits as before)

    def close(self, q: np.ndarray, tolerance: float = 1e-12, max_iterations: int = 30) -> None:
        """Newton on the exo joint angles until the cuff weld holds at wrist posture q, from the last solution.

        The wrist's qpos is already at its configuration. Within 0.1 rad of the last solved posture, Newton starts from
        its exo angles. Farther away it starts from the first-order prediction angles + (∂angles/∂q) Δq, the derivative
        being the tangent map's exo rows at the last solution (one Newton solve, about 0.2 ms, where continuation in 0.1
        rad steps took up to 30 ms); should that not converge, continuation in 0.1 rad steps (also while the model is
        built, so that a new Wrist's state does not depend on the prediction).

        :param q: the wrist posture (q1, q2), rad.
        :param tolerance: the residual at which Newton stops.
        :param max_iterations: the most Newton iterations per solve.
        :raises RuntimeError: if the loop does not close.
        """
        d = self.wrist.data
        wrist_qpos = d.qpos.copy()
        last_q, angles = self.solution
        distance = np.abs(q - last_q).max()
        if distance > 0.1 and self.predict:
            predicted = angles + self.rate(last_q, angles) @ (q - last_q)
            d.qpos[:] = wrist_qpos
            d.qpos[self.index] = predicted
            residual = self._newton(tolerance, 12)
            if np.abs(residual).max() <= tolerance:
                self.solution = (q.copy(), d.qpos[self.index].copy())
                return
        steps = max(1, int(np.ceil(distance / 0.1)))
        for i in range(1, steps + 1):
            fraction = i / steps
            d.qpos[:] = self.wrist.configuration(*(last_q + fraction * (q - last_q))) if i < steps else wrist_qpos
            d.qpos[self.index] = angles
            residual = self._newton(tolerance, max_iterations)
            angles = d.qpos[self.index].copy()
        if np.abs(residual).max() > 1e-9:
            raise RuntimeError(f"the exoskeleton loop did not close at q = {q} (residual {np.abs(residual).max():.1e})")
        self.solution = (q.copy(), angles)

    def _newton(self, tolerance, max_iterations):
        """Newton (least-squares steps) on the exo angles in qpos until the weld residual is below tolerance;
        returns the last residual (the data is then at mj_fwdPosition of the final angles)."""
        w = self.wrist
        m, d, dofs, index = w.model, w.data, self.dofs, self.index
        for _ in range(max_iterations):
            mujoco.mj_fwdPosition(m, d)
            residual, jacobian = w._equality_jacobian(self.weld)
            if np.abs(residual).max() < tolerance:
                break
            d.qpos[index] -= np.linalg.lstsq(jacobian[:, dofs], residual, rcond=None)[0]
        return residual

    def rate(self, q: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """∂(exo angles)/∂(q1, q2) on the closed loop (the wrist's qpos is restored).

        :param q: the wrist posture (q1, q2), rad.
        :param angles: the exo angles there (6,), rad.
        :returns: (6, 2).
        """
        w = self.wrist
        d = w.data
        saved = d.qpos.copy()
        d.qpos[:] = w.configuration(*q)
        d.qpos[self.index] = angles
        mujoco.mj_fwdPosition(w.model, d)
        rate = w.tangent_map()[self.dofs]
        d.qpos[:] = saved
        return rate

    def closure_error(self) -> tuple:
        """Distance and rotation angle between the exo cuff and the hand cuff frames.

        :returns: (metres, radians).
        """
        w = self.wrist
        w._update_kinematics()
        a, b = self.cuff_sites
        d = w.data
        distance = float(np.linalg.norm(d.site_xpos[a] - d.site_xpos[b]))
        relative = d.site_xmat[a].reshape(3, 3).T @ d.site_xmat[b].reshape(3, 3)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, relative.ravel())
        angle = float(2.0 * np.arctan2(np.linalg.norm(quat[1:]), abs(quat[0])))
        return distance, angle

    def angles(self) -> np.ndarray:
        """The six TAWE joint angles J1..J6.

        :returns: (6,), rad.
        """
        return self.wrist.data.qpos[self.index].copy()

    def input_jacobian(self) -> np.ndarray:
        """J_u = ∂(θ_J1, θ_J2)/∂(q1, q2) at the wrist's current posture (the tangent map's J1, J2 rows).

        :returns: (2, 2).
        """
        w = self.wrist
        mujoco.mj_fwdPosition(w.model, w.data)        # constraint Jacobian at the current positions
        return w.tangent_map()[self._motor_rows]

    def apply_torque(self, u1: float, u2: float) -> None:
        """Motor torques at TAWE joints J1 and J2; held until changed.

        :param u1: J1's torque, N·m.
        :param u2: J2's torque, N·m.
        :raises ValueError: for non-finite torques.
        """
        if not (math.isfinite(u1) and math.isfinite(u2)):
            raise ValueError(f"torques must be finite, got ({u1}, {u2})")
        ctrl = self.wrist.data.ctrl
        ctrl[self.motors[0]], ctrl[self.motors[1]] = u1, u2


# --- the TAWE alone: the device maker's model -----------------------------------------------------------
class TaweModel:
    """The exoskeleton alone (``assets/tawe.xml``), base frame = forearm frame, gravity −x: forward
    kinematics of the cuff, its 6x6 Jacobian and the exo's own inverse dynamics."""

    def __init__(self) -> None:
        path = importlib.resources.files("wrist_gym.assets").joinpath("tawe.xml")
        with importlib.resources.as_file(path) as real_path:
            self.model = mujoco.MjModel.from_xml_path(str(real_path))
        self.model.opt.gravity[:] = (-GRAVITY, 0.0, 0.0)
        self.data = mujoco.MjData(self.model)
        self._site = self.model.site("cuff").id
        self.neutral = self.cuff_pose(NEUTRAL_ANGLES)

    def cuff_pose(self, angles: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The cuff's pose in the base frame at the given joint angles.

        :param angles: the six joint angles, rad.
        :returns: (R (3, 3), p (3,)).
        """
        self.data.qpos[:] = angles
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xmat[self._site].reshape(3, 3).copy(), self.data.site_xpos[self._site].copy()

    def jacobian_and_inverse_dynamics(self, angles: npt.ArrayLike, velocities: npt.ArrayLike,
                                      accelerations: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The cuff's Jacobian and the joint torques the exo alone needs.

        :param angles: the six joint angles, rad.
        :param velocities: their rates, rad/s.
        :param accelerations: their accelerations, rad/s².
        :returns: J (6, 6) (linear; angular) and the torques (6,), N·m.
        """
        m, d = self.model, self.data
        d.qpos[:], d.qvel[:], d.qacc[:] = angles, velocities, accelerations
        mujoco.mj_inverse(m, d)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, self._site)
        return np.concatenate([jacp, jacr]), d.qfrc_inverse.copy()


_TAWE_MODEL = None


def tawe_model() -> TaweModel:
    """The shared :class:`TaweModel` (built once per process; callers set its state before each use).

    :returns: the model.
    """
    global _TAWE_MODEL
    if _TAWE_MODEL is None:
        _TAWE_MODEL = TaweModel()
    return _TAWE_MODEL
