"""The :class:`Wrist`: one MuJoCo forearm-hand model and its state, addressed in the paper's coordinates."""
from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.linalg import _umath_linalg

from . import kinematics
from .exoskeleton import TaweLoop, attach_tawe, check_exo
from .model import SimulationOptions, build_spec
from .parameters import WristParameters, make_parameters
from .reduced_model import ReducedWristModel

# Hand joints of each variant as linear functions of (q1, q2, θz).
_HAND_JOINTS = {
    "ellipsoidal": {"twist": (0.0, 0.0, 1.0), "fe": (1.0, 0.0, 0.0), "rud": (0.0, 1.0, 0.0)},
    "fe-rud": {"fe": (1.0, 0.0, 0.0), "rud": (0.0, 1.0, 0.0)},
    "rud-fe": {"fe": (1.0, 0.0, 0.0), "rud": (0.0, 1.0, 0.0)},
    "double-universal": {"fe_rc": (0.5, 0.0, 0.0), "fe_mc": (0.5, 0.0, 0.0),
                         "rud_rc": (0.0, 0.5, 0.0), "rud_mc": (0.0, 0.5, 0.0)},
}
_CENTRE_SLIDES = ("centre_x", "centre_y", "centre_z")


#: the gufunc behind np.linalg.solve (a matrix right-hand side)
_lapack_solve = _umath_linalg.solve


def _gimbal_angles(direction, rest_direction):
    """(α, β) with Rx(α) Ry(β) rest = direction, both unit vectors; the branch nearest (0, 0)."""
    ux, uy, uz = direction
    dx, dy, dz = rest_direction
    r = math.hypot(uy, uz)
    phi = math.atan2(uz, uy)
    delta = math.acos(max(-1.0, min(1.0, dy / r)))
    candidates = [phi + delta, phi - delta]
    alpha = min(candidates, key=lambda a: abs(math.remainder(a, 2 * math.pi)))
    alpha = math.remainder(alpha, 2 * math.pi)
    ca, sa = math.cos(alpha), math.sin(alpha)
    vx, vz = ux, -uy * sa + uz * ca          # Rx(-α) u, x and z components
    beta = math.atan2(dz * vx - dx * vz, dx * vx + dz * vz)
    return alpha, beta


class Wrist:
    """A forearm-hand MuJoCo model with one of the wrist joints, and its simulation state.

    Coordinates: ``q1`` = FE (extension > 0), ``q2`` = RUD (radial > 0), radians; for ``ellipsoidal``
    (q1, q2) = (θy, θx) of Eq. 1, for the universal variants the joint angles of Eqs. 2-4 ([Wang2020]).
    Everything is in the fixed frame (origin at the contact point, z along the forearm, x up; gravity -x).
    The wrist starts at rest at neutral, (q1, q2) = (0, 0).

    :param joint: ``"ellipsoidal"`` (default), ``"fe-rud"``, ``"rud-fe"`` or ``"double-universal"``.
    :param hand: parameter preset, ``"paper"`` (Eq. 32), ``"tawe"`` (measured hand) or ``"human"``
        (anthropometric).
    :param exo: ``None`` (bare forearm-hand) or ``"tawe"``: the TAWE exoskeleton welded to the hand, its loop
        closed by :meth:`set_angles` (see :mod:`wrist_gym.exoskeleton`).
    :param timestep: physics time step, s (None: the :class:`~wrist_gym.model.SimulationOptions` default).
    :param integrator: MuJoCo integrator by name (None: the default, ``"rk4"``).
    :param armature: armature of the coincident hinges, kg·m² (None: the default).
    :param params: parameter overrides (c0, kc, l0, m, phi0, kphi, com, inertia, gravity, stiffness, damping,
        stiffness_coupling, damping_coupling; human: body_mass, hand_length), as
        :func:`~wrist_gym.parameters.make_parameters` takes them.
    :raises ValueError: for an unknown joint, hand or exoskeleton, invalid parameters or simulation options,
        or a model MuJoCo cannot compile (naming the settings given).
    """

    def __init__(self, joint: str = "ellipsoidal", hand: str = "paper", *, exo: str | None = None,
                 timestep: float | None = None, integrator: str | None = None, armature: float | None = None,
                 **params: float) -> None:
        self.joint = kinematics.check_joint(joint)
        self.exo = check_exo(exo)
        self.params: WristParameters = make_parameters(hand, **params)
        self.hand = hand
        defaults = SimulationOptions()
        self.options = SimulationOptions(
            timestep=defaults.timestep if timestep is None else timestep,
            integrator=defaults.integrator if integrator is None else integrator,
            armature=defaults.armature if armature is None else armature,
        ).validate()
        spec = self.build_spec()
        try:
            self.model = spec.compile()
        except ValueError as error:               # MuJoCo's compiler: name the settings that built the model
            given = {"timestep": timestep, "integrator": integrator, "armature": armature, **params}
            given = ", ".join(f"{k}={v!r}" for k, v in given.items() if v is not None) or "the defaults"
            raise ValueError(f"MuJoCo could not compile the {self.joint} wrist model with {given} "
                             f"(hand={hand!r}, exo={exo!r}): {error}. Check these parameters.") from None
        self.data = mujoco.MjData(self.model)
        self._init_indices()
        if self.loop is not None:            # construction keeps continuation: the same bits as before
            self.loop.predict = False
        self._init_tangent_system()
        self.set_angles(0.0, 0.0)
        if self.loop is not None:
            self.loop.predict = True

    # --- set-up -------------------------------------------------------------------------------------
    def build_spec(self) -> mujoco.MjSpec:
        """The :class:`mujoco.MjSpec` this wrist's model is compiled from (a new one each call; with
        ``exo="tawe"`` the TAWE attached and welded to the hand).

        :returns: a new, uncompiled spec.
        """
        spec = build_spec(self.joint, self.params, self.options)
        if self.exo == "tawe":
            timeconst = self.options.solref_timeconst_steps * self.options.timestep
            attach_tawe(spec, self.params.c0, (timeconst, 1.0), self.options.solimp)
        return spec

    def to_xml(self) -> str:
        """The composed model as MJCF text (MjSpec.to_xml): ``mujoco.MjModel.from_xml_string`` of it gives
        the same dynamics as :attr:`model` (tested by stepping both).

        :returns: the MJCF text.
        """
        spec = self.build_spec()
        spec.compile()
        return spec.to_xml()

    def _qpos_index(self, name):
        return int(self.model.jnt_qposadr[self.model.joint(name).id])

    def _init_indices(self):
        m = self.model
        self._hand_body = m.body("hand").id
        self._centre_body = m.body("centre").id
        self._hand_joints = [(self._qpos_index(n), np.array(c)) for n, c in _HAND_JOINTS[self.joint].items()]
        self._centre_index = np.array([self._qpos_index(n) for n in _CENTRE_SLIDES])
        self._swing_index = ([self._qpos_index(n) for n in ("swing_a", "swing_b", "swing_a3")]
                             if self.joint == "ellipsoidal" else None)
        # configuration()'s constants (the parameters are frozen): the semi-axes, the centre slides' offset and the
        # foci in the hand frame, each as configuration() made it per call
        semi_axes = self.params.semi_axes
        self._configuration_constants = (
            semi_axes, np.array([0.0, 0.0, semi_axes[2]]),
            tuple(np.array([0.0, sign * self.params.focal_distance, 0.0]) for sign in (1.0, -1.0)))
        for array in (semi_axes, self._configuration_constants[1], *self._configuration_constants[2]):
            array.flags.writeable = False
        self._rods = []
        for tag in ("pos", "neg"):
            rest = np.array(m.joint(f"focal_rod_{tag}_slide").axis)
            idx = [self._qpos_index(f"focal_rod_{tag}_{s}") for s in ("x", "y", "slide")]
            self._rods.append((tag, rest, idx))
        self._motor_fe, self._motor_rud = m.actuator("fe_motor").id, m.actuator("rud_motor").id
        self._muscle_fe, self._muscle_rud = m.actuator("fe_muscle").id, m.actuator("rud_muscle").id
        # Fixed tendons fe_angle, rud_angle: q = T qpos, q̇ = T qvel (all joints are hinges/slides, nq = nv).
        assert m.nq == m.nv
        self.angle_map = np.zeros((2, m.nv))
        for row, name in enumerate(("fe_angle", "rud_angle")):
            tendon = m.tendon(name).id
            for w in range(m.tendon_adr[tendon], m.tendon_adr[tendon] + m.tendon_num[tendon]):
                assert m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT
                self.angle_map[row, m.jnt_dofadr[m.wrap_objid[w]]] += m.wrap_prm[w]
        # the same map as (index, coefficient) terms, for scalar reads on the hot path
        self._angle_terms = [[(int(i), float(row[i])) for i in np.flatnonzero(row)] for row in self.angle_map]
        self._bind_views()
        self._kinematics_current = True
        # the exoskeleton's closed chain (indices, loop closure, J_u) lives in its own module
        self.loop = TaweLoop(self) if self.exo is not None else None

    _VIEWS = ("_ctrl", "_qpos", "_qvel", "_tangent_top")

    def _bind_views(self):
        """Views into MjData (valid for its lifetime) and into the tangent system's buffer: re-bound after a copy
        or unpickling (a new MjData, a new buffer)."""
        self._ctrl = self.data.ctrl
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        system = self.__dict__.get("_tangent_system")
        if system is not None:
            self._tangent_top = system[: len(self._independent_rows)].reshape(-1)

    def __getstate__(self):
        state = self.__dict__.copy()
        for key in self._VIEWS:
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    def reference_model(self) -> ReducedWristModel:
        """The analytic reduced model with the same joint and parameters (the tests' oracle).

        :returns: a new :class:`~wrist_gym.reduced_model.ReducedWristModel`.
        """
        return ReducedWristModel(self.joint, self.params)

    # --- state --------------------------------------------------------------------------------------
    def configuration(self, q1: float, q2: float) -> np.ndarray:
        """MuJoCo qpos (nq,) that puts the whole mechanism on its constraints at (q1, q2).

        From the closed-form kinematics (hand, ellipsoid centre, swing, focal rods); the exoskeleton's joints,
        if any, keep ``qpos0`` (:meth:`set_angles` closes its loop).

        :param q1: FE angle, rad.
        :param q2: RUD angle, rad.
        :returns: a new qpos array; the simulation state is not changed.
        """
        q = np.array([q1, q2], dtype=float)
        rotation = kinematics.hand_rotation(self.joint, q)
        theta_z = kinematics.twist_eq5(q1, q2) if self.joint == "ellipsoidal" else 0.0
        qpos = self.model.qpos0.copy()
        generalized = np.array([q1, q2, theta_z])
        for index, coefficients in self._hand_joints:
            qpos[index] = coefficients @ generalized
        semi_axes, centre_offset, focal_offsets = self._configuration_constants
        centre = kinematics.centre_from_rotation(rotation, semi_axes)
        qpos[self._centre_index] = centre - centre_offset
        if self._swing_index is not None:
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, rotation.ravel())
            if quat[0] < 0:
                quat = -quat
            w, x, y = quat[:3]                       # z component is zero on the constraint (Eq. 5)
            a = math.atan2(x, w)
            b = 2.0 * math.atan2(y, math.hypot(w, x))
            qpos[self._swing_index] = (a, b, a)
        cb = semi_axes[1]
        for offset, (tag, rest, idx) in zip(focal_offsets, self._rods):
            focus = centre + rotation @ offset
            length = math.sqrt(focus.dot(focus))             # np.linalg.norm's own sum and root, its bits
            alpha, beta = _gimbal_angles(focus / length, rest)
            qpos[idx] = (alpha, beta, length - cb)
        return qpos

    def set_angles(self, q1: float, q2: float, dq1: float = 0.0, dq2: float = 0.0) -> None:
        """Set every MuJoCo coordinate and velocity consistently with the constraints at (q1, q2, q̇1, q̇2).

        Wrist positions come from the closed-form kinematics; with an exoskeleton its joint angles are solved
        to close the loop (:meth:`loop_closure_error` reports the residual). Velocities are
        :meth:`tangent_map` · (q̇1, q̇2).

        :param q1: FE angle, rad.
        :param q2: RUD angle, rad.
        :param dq1: FE velocity, rad/s.
        :param dq2: RUD velocity, rad/s.
        :raises ValueError: if any of them is not finite.
        """
        values = np.array([q1, q2, dq1, dq2], dtype=float)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"angles and velocities must be finite, got {values}")
        m, d = self.model, self.data
        d.qpos[:] = self.configuration(q1, q2)
        d.qvel[:] = 0.0
        if self.loop is not None:
            self.loop.close(np.array([q1, q2]))
        mujoco.mj_forward(m, d)
        if dq1 != 0.0 or dq2 != 0.0:
            d.qvel[:] = self.tangent_map() @ np.array([dq1, dq2])
            mujoco.mj_forward(m, d)
        self._kinematics_current = True

    def _equality_jacobian(self, equality_id=None):
        """(efc_pos, efc_J) rows of all equalities (or of one), after mj_fwdPosition/mj_forward.

        Equality rows come first in MuJoCo's constraint list and their number is fixed for a model."""
        d, nv = self.data, self.model.nv
        n = self._n_equality_rows
        jacobian = np.asarray(d.efc_J)[: n * nv].reshape(n, nv)
        residual = np.asarray(d.efc_pos)[:n]
        if equality_id is None:
            return residual, jacobian
        rows = np.asarray(d.efc_id)[:n] == equality_id
        return residual[rows], jacobian[rows]

    def _init_tangent_system(self):
        """Find the equality rows that are not identically zero (a weld of two frames on one point has three);
        with them and the angle map, the velocity system J_eq G = 0, T G = I is square (nv x nv)."""
        d, m = self.data, self.model
        mujoco.mj_forward(m, d)
        self._n_equality_rows = int((np.asarray(d.efc_type) == mujoco.mjtConstraint.mjCNSTR_EQUALITY).sum())
        self._square_tangent = False                          # until the rows are known
        self.set_angles(0.31, -0.23)                          # a generic posture
        _, jacobian = self._equality_jacobian()
        self._independent_rows = np.flatnonzero(np.abs(jacobian).max(axis=1) > 0)
        self._tangent_rhs = np.zeros((m.nv, 2))
        self._tangent_rhs[-2:] = np.eye(2)
        self._square_tangent = len(self._independent_rows) + 2 == m.nv
        # the square system's buffer for the hot path (tangent_map): J_eq's independent rows taken straight from
        # MuJoCo's flat efc_J, the angle map below them
        self._tangent_system = np.concatenate([jacobian[self._independent_rows], self.angle_map])
        self._bind_views()
        self._tangent_take = (self._independent_rows[:, None] * m.nv + np.arange(m.nv)).reshape(-1)

    def tangent_map(self) -> np.ndarray:
        """G (nv, 2): MuJoCo velocities per unit (q̇1, q̇2) on the constraints, at the current positions.

        Solves J_eq G = 0, T G = I with MuJoCo's equality Jacobian J_eq and the angle map T (least squares
        where the system is not square or singular). Call after mj_fwdPosition/mj_forward (set_angles does).

        :returns: G, (nv, 2).
        """
        if self._square_tangent:
            # np.linalg.solve's own LAPACK routine on the same system (the same bits) without its wrapper's
            # copies; a singular or non-finite system takes the general path below (lstsq where singular)
            np.take(self.data.efc_J, self._tangent_take, out=self._tangent_top)
            with np.errstate(invalid="ignore", divide="ignore", over="ignore", under="ignore"):
                tangent = _lapack_solve(self._tangent_system, self._tangent_rhs, signature="dd->d")
            if math.isfinite(tangent.sum()):
                return tangent
        return self._tangent_of(self._equality_jacobian()[1])

    def tangent_maps(self, equality_jacobians: np.ndarray) -> np.ndarray:
        """:meth:`tangent_map` (N, nv, 2) of N equality Jacobians (N, :attr:`n_equality_rows`, nv) of this
        model, e.g. copied from N MjData after ``mj_fwdPosition``: one batched solve (the same bits as N calls
        of :meth:`tangent_map`), per posture where a system is singular.

        :param equality_jacobians: (N, :attr:`n_equality_rows`, nv), MuJoCo's equality rows of ``efc_J``.
        :returns: the N maps G, (N, nv, 2).
        """
        n = len(equality_jacobians)
        if self._square_tangent:
            systems = np.concatenate([equality_jacobians[:, self._independent_rows],
                                      np.broadcast_to(self.angle_map, (n,) + self.angle_map.shape)], axis=1)
            try:
                return np.linalg.solve(systems, self._tangent_rhs)
            except np.linalg.LinAlgError:
                pass
        return np.stack([self._tangent_of(j_eq) for j_eq in equality_jacobians]) if n else \
            np.zeros((0,) + self._tangent_rhs.shape)

    def _tangent_of(self, j_eq):
        if self._square_tangent:
            system = np.concatenate([j_eq[self._independent_rows], self.angle_map])
            try:
                return np.linalg.solve(system, self._tangent_rhs)
            except np.linalg.LinAlgError:
                pass
        system = np.concatenate([j_eq, self.angle_map])
        rhs = np.concatenate([np.zeros((j_eq.shape[0], 2)), np.eye(2)])
        return np.linalg.lstsq(system, rhs, rcond=None)[0]

    def loop_closure_error(self) -> tuple:
        """How far the exoskeleton's loop is from closed, at the current positions.

        :returns: (metres, radians): distance and rotation angle between the exo cuff and the hand cuff frames.
        :raises ValueError: for a wrist without an exoskeleton.
        """
        return self._exo("loop_closure_error").closure_error()

    def exo_angles(self) -> np.ndarray:
        """The six TAWE joint angles J1..J6 (rad).

        :returns: the angles, (6,).
        :raises ValueError: for a wrist without an exoskeleton.
        """
        return self._exo("exo_angles").angles()

    @property
    def n_equality_rows(self) -> int:
        """MuJoCo's equality constraint rows of this model (first in its constraint list; fixed)."""
        return self._n_equality_rows

    @property
    def angle_terms(self) -> list[list[tuple[int, float]]]:
        """The angle map as (qpos/qvel index, coefficient) terms per angle: q_i = Σ c qpos[index]."""
        return self._angle_terms

    @property
    def torque_actuators(self) -> tuple[int, int]:
        """Actuator ids of the device's two inputs: the generalized torques on (q1, q2), or TAWE's J1, J2 motors."""
        return tuple(self.loop.motors) if self.loop is not None else (self._motor_fe, self._motor_rud)

    @property
    def muscle_actuators(self) -> tuple[int, int]:
        """Actuator ids of the muscle (tremor) torques on (q1, q2)."""
        return self._muscle_fe, self._muscle_rud

    def input_jacobians(self, equality_jacobians: np.ndarray) -> np.ndarray:
        """:meth:`input_jacobian` (N, 2, 2) from N equality Jacobians (see :meth:`tangent_maps`).

        :param equality_jacobians: (N, :attr:`n_equality_rows`, nv), as :meth:`tangent_maps` takes them.
        :returns: the N input Jacobians J_u, (N, 2, 2) (identities for the bare wrist).
        """
        if self.loop is None:
            return np.broadcast_to(np.eye(2), (len(equality_jacobians), 2, 2)).copy()
        return self.tangent_maps(equality_jacobians)[:, self.loop.dofs[:2]]

    def kinematics_changed(self) -> None:
        """Say that the data moved outside :meth:`step` (e.g. ``mj_step`` called directly): the next kinematic
        query recomputes MuJoCo's kinematics."""
        self._kinematics_current = False

    def input_jacobian(self) -> np.ndarray:
        """J_u (2, 2) = ∂(θ_J1, θ_J2)/∂(q1, q2) at the current posture: motor torques u give the wrist the
        generalized torques J_uᵀ u (virtual work). Identity for the bare wrist.

        :returns: J_u, (2, 2).
        """
        if self.loop is None:
            return np.eye(2)
        return self.loop.input_jacobian()

    def apply_exo_torque(self, u1: float, u2: float) -> None:
        """Motor torques at TAWE joints J1 and J2 (N·m); held until changed.

        :param u1: torque of motor J1 (the pan joint), N·m.
        :param u2: torque of motor J2, N·m.
        :raises ValueError: for a wrist without an exoskeleton.
        """
        self._exo("apply_exo_torque").apply_torque(u1, u2)

    def _exo(self, method):
        if self.loop is None:
            raise ValueError(f"{method}() needs an exoskeleton: Wrist(..., exo='tawe')")
        return self.loop

    def angles(self) -> np.ndarray:
        """(q1, q2) in rad, read back from the simulation.

        :returns: a new array (2,).
        """
        return self.angle_map @ self.data.qpos

    def velocities(self) -> np.ndarray:
        """(q̇1, q̇2) in rad/s, read back from the simulation.

        :returns: a new array (2,).
        """
        return self.angle_map @ self.data.qvel

    def read_state(self, out: np.ndarray) -> np.ndarray:
        """Write (q1, q2, q̇1, q̇2) into ``out`` (4,) without allocating; the same map as angles()/velocities().

        :param out: the array (4,) to fill.
        :returns: ``out``.
        """
        out[:] = self.state_values()
        return out

    def state_values(self) -> list[float]:
        """(q1, q2, q̇1, q̇2) as Python floats: :meth:`read_state`'s values (each Σ c·qpos[i] from 0, in the
        same order), without an array.

        :returns: a new list of 4 floats, rad and rad/s.
        """
        (a, b) = self._angle_terms
        if len(a) == 1 and len(b) == 1:           # one term a row (the joints' angles): 0 + c·q, as sum() gives it
            qpos, qvel = self._qpos, self._qvel
            (i, c), (j, d) = a[0], b[0]
            return [0 + c * qpos.item(i), 0 + d * qpos.item(j), 0 + c * qvel.item(i), 0 + d * qvel.item(j)]
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        return [sum([c * qpos[i] for i, c in a]), sum([c * qpos[i] for i, c in b]),
                sum([c * qvel[i] for i, c in a]), sum([c * qvel[i] for i, c in b])]

    def _update_kinematics(self):
        if not self._kinematics_current:
            mujoco.mj_kinematics(self.model, self.data)
            self._kinematics_current = True

    def hand_rotation(self) -> np.ndarray:
        """Hand orientation (3, 3) in the fixed frame, from MuJoCo's forward kinematics.

        :returns: a new rotation matrix (3, 3).
        """
        self._update_kinematics()
        return self.data.xmat[self._hand_body].reshape(3, 3).copy()

    def twist(self) -> float:
        """θz (rad) of hand_rotation() = Rz(θz) Ry(θy) Rx(θx).

        :returns: the twist about the forearm axis, rad.
        """
        return float(kinematics.zyx_angles(self.hand_rotation())[2])

    def centre(self) -> np.ndarray:
        """q_d (3,): the ellipsoid centre in metres, fixed frame (origin at the contact point).

        :returns: a new array (3,).
        """
        self._update_kinematics()
        return self.data.xpos[self._centre_body].copy()

    def twist_residual(self) -> float:
        """r_zθ of Eq. 5 on hand_rotation(): minus the forearm-axis (z) component of the rotation
        quaternion (w ≥ 0). Zero for the ellipsoidal joint; ±sin(q1/2)sin(q2/2) (Eqs. 6-8) otherwise.

        :returns: r_zθ.
        """
        return float(kinematics.twist_constraint_eq5(*kinematics.zyx_angles(self.hand_rotation())))

    # --- inputs and stepping --------------------------------------------------------------------------
    def apply_torque(self, tau1: float, tau2: float) -> None:
        """Exoskeleton generalized torques on (q1, q2) in N·m; held until changed.

        :param tau1: torque on q1 (FE), N·m.
        :param tau2: torque on q2 (RUD), N·m.
        :raises ValueError: if either is not finite.
        """
        if not (math.isfinite(tau1) and math.isfinite(tau2)):
            raise ValueError(f"torques must be finite, got ({tau1}, {tau2})")
        ctrl = self._ctrl
        ctrl[self._motor_fe], ctrl[self._motor_rud] = tau1, tau2

    def apply_muscle_torque(self, tau1: float, tau2: float) -> None:
        """Muscle (e.g. tremor) generalized torques on (q1, q2) in N·m; held until changed.

        :param tau1: torque on q1 (FE), N·m.
        :param tau2: torque on q2 (RUD), N·m.
        :raises ValueError: if either is not finite.
        """
        if not (math.isfinite(tau1) and math.isfinite(tau2)):
            raise ValueError(f"torques must be finite, got ({tau1}, {tau2})")
        ctrl = self._ctrl
        ctrl[self._muscle_fe], ctrl[self._muscle_rud] = tau1, tau2

    def step(self, n: int = 1) -> None:
        """Advance the simulation by n physics steps of ``model.opt.timestep`` seconds.

        :param n: the number of steps.
        """
        mujoco.mj_step(self.model, self.data, nstep=int(n))
        self._kinematics_current = False

    @property
    def time(self) -> float:
        """The simulation time, s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """The physics time step, s."""
        return float(self.model.opt.timestep)
