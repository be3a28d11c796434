"""The controllers' nominal plant: the environment's MJCF without tremor, linearised in (q, q̇).

A controller never sees the true tremor. It builds its own copy of the plant from ``env.plant_kwargs``
(optionally with mismatched parameters), stepping at the control period with ``implicitfast`` (RK4 is
rejected by ``mjd_transitionFD``), and linearises it about the measured state:

    x_{k+1} ≈ A x_k + B u_k + B_d d_k + c,    x = (q1, q2, q̇1, q̇2),

where u are the env's actions (wrist torques for Wrist-v1, J1/J2 motor torques for TAWE-v1), d a
generalized disturbance torque on (FE, RUD) (the muscle channel: where tremor enters), and c the affine term
of the linearisation point. MuJoCo's raw transition matrices live in all nv coordinates and carry the
constraint modes; they are projected onto the two minimal coordinates with the tangent map G (nv × 2) and the
angle map T (2 × nv): A = diag(T, T) A_full diag(G, G), B = diag(T, T) B_full.

A perturbation of the minimal state must stay on the constraint manifold to first order in positions *and*
velocities: δq moves qpos by G δq but also changes the full velocity by (∂G/∂q δq) q̇. Holding the full qvel
instead leaves a velocity-level constraint violation that the (nearly hard) equality solver removes within
the step, which shows up as a spurious, velocity-proportional stiffness in A (0.09 instead of 0.06 per step
here). So position perturbations re-solve the full velocity at the perturbed positions, G(q + ε e_j) q̇.

Two ways to get the matrices (``method=``): ``"mjd"`` runs ``mujoco.mjd_transitionFD`` on all 2·nv + nu
columns and applies them to those consistent perturbations; ``"tangent"`` (default) finite-differences the
nominal step along the four consistent directions and the four inputs only (a test checks both against each
other and against the analytic reduced model).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wrist_gym.wrist import Wrist

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator
    from typing import Any

    import gymnasium

    from wrist_gym.controllers.base import DeviceView



class NominalPlant:
    """A controller's own MuJoCo copy of the plant, linearised about the measured state (see the module docstring).

    :param env: the env, or a suppress controller's :class:`~wrist_gym.controllers.base.DeviceView` of it: its
        ``plant_kwargs``, ``exo`` and ``control_dt``.
    :param model_params: keyword arguments of :class:`wrist_gym.Wrist` that override ``env.plant_kwargs`` (a mismatched
        model).
    :param method: how the matrices are found, ``"tangent"`` or ``"mjd"`` (see the module docstring).
    :param epsilon: the finite-difference step.
    :raises ValueError: for an unknown ``method``.
    """
    METHODS = ("tangent", "mjd")

    def __init__(self, env: gymnasium.Env | DeviceView, model_params: dict | None = None, method: str = "tangent",
                 epsilon: float = 1e-6) -> None:
        if method not in self.METHODS:
            raise ValueError(f"unknown linearisation method {method!r}; valid: {', '.join(self.METHODS)}")
        self.method, self.epsilon = method, float(epsilon)
        env = env.unwrapped
        kwargs = dict(env.plant_kwargs, **(model_params or {}))
        self.dt = env.control_dt
        self.exo = env.exo
        self.wrist = Wrist(exo=env.exo, timestep=self.dt, integrator="implicitfast", **kwargs)
        m = self.wrist.model
        names = ("tawe_j1_motor", "tawe_j2_motor") if env.exo else ("fe_motor", "rud_motor")
        self.control_actuators = np.array([m.actuator(n).id for n in names])
        self.disturbance_actuators = np.array([m.actuator(n).id for n in ("fe_muscle", "rud_muscle")])
        nx = 2 * m.nv
        self._a_full = np.zeros((nx, nx))
        self._b_full = np.zeros((nx, m.nu))
        self.A = np.eye(4)
        self.B = np.zeros((4, 2))
        self.B_d = np.zeros((4, 2))
        self.c = np.zeros(4)
        self.B_d_pinv = np.zeros((2, 4))
        self.input_jacobian = np.eye(2)
        self._input_inverse_t = np.eye(2)   # J_u⁻ᵀ of the committed refresh (to_action)
        self.gravity = np.zeros(2)          # wrist generalized torque that holds the linearisation posture
        self._state = np.zeros(4)
        self._stage = None
        self.dynamics = None                # ReducedDynamics after a "dynamics" refresh
        self._full_mass = np.zeros((m.nv, m.nv))
        if env.exo:
            self._exo_input_dofs = self.wrist.loop.dofs[:2]   # J1, J2 of the closed chain
        d = self.wrist.data
        self._initial_data = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.qacc_warmstart.copy())
        self._initial_kinematics = self.wrist._kinematics_current
        loop = getattr(self.wrist, "loop", None)          # TAWE: the loop closure's Newton starts from its last solution
        self._initial_solution = tuple(a.copy() for a in loop.solution) if loop is not None else None

    LEVELS = ("kinematics", "dynamics", "linear")

    def reset(self) -> None:
        """Back to the MjData of construction (positions, velocities, controls, the solver's warm start, from
        which the loop closure's Newton and the finite differences start): an episode after a reset repeats,
        to the bit, the episode of a fresh controller, whatever ran before (ARS's paired rollouts need it)."""
        d = self.wrist.data
        d.qpos[:], d.qvel[:], d.ctrl[:], d.qacc_warmstart[:] = self._initial_data
        self.wrist._kinematics_current = self._initial_kinematics
        if self._initial_solution is not None:
            self.wrist.loop.solution = tuple(a.copy() for a in self._initial_solution)

    def linearize(self, state: np.ndarray, action: np.ndarray) -> NominalPlant:
        """Relinearise about ``state`` with ``action`` held; updates A, B, B_d, c, J_u, g.

        :param state: (q1, q2, q̇1, q̇2).
        :param action: the env action held during the step.
        :returns: the plant itself.
        """
        for _ in self.phases(state, action, "linear"):
            pass
        self.commit()
        return self

    def phases(self, state: np.ndarray, action: np.ndarray, level: str = "linear",
               extra: Callable[[np.ndarray], Any] | None = None) -> Iterator[None]:
        """The relinearisation as a generator, one yield per phase, results staged until :meth:`commit`.

        0. the MuJoCo configuration of the posture (closed-form kinematics); on TAWE then
        1. the loop closure (Newton from the last solution; in the same phase as 0 except for ``"linear"``, whose five
        phases fill the MPC's five steps per relinearisation; with an ``extra``, the other levels end their first phase
        after it, and the tangent map below takes a phase of its own with the extra);

        then the tangent map, J_u, the holding torque g and, with ``level="dynamics"``, the reduced mass matrix M = Gᵀ
        M_full G and its derivatives ∂M/∂q_k (MuJoCo's M at consistently perturbed postures: the Christoffel symbols);
        with ``level="linear"`` two more phases, the A columns, then B, B_d and c, by finite differences of the nominal
        step.

        :class:`Refresh` runs one phase per control step, so no step pays the whole relinearisation; ``linearize`` runs
            them all at once.

        :param state: (q1, q2, q̇1, q̇2).
        :param action: the env action held during the step.
        :param level: ``"kinematics"``, ``"dynamics"`` or ``"linear"`` (see above).
        :param extra: run as ``extra(state)`` in a light phase (``"linear"``: the configuration's; the other levels on
            the exo: the tangent map's; on the bare wrist: a phase of its own), so it must not use this plant's data;
            its result is what :meth:`commit` returns. It adds a phase to ``"kinematics"`` and ``"dynamics"``, none to
            ``"linear"``.
        :returns: a generator of None, one per phase.
        :raises ValueError: for an unknown ``level`` or a non-finite ``state``.
        """
        if level not in self.LEVELS:
            raise ValueError(f"unknown level {level!r}; valid: {', '.join(self.LEVELS)}")
        w = self.wrist
        m, d = w.model, w.data
        state = np.array(state, float)
        action = np.array(action, float)
        # Wrist.set_angles, in two phases
        if not np.all(np.isfinite(state)):
            raise ValueError(f"angles and velocities must be finite, got {state}")
        d.qpos[:] = w.configuration(state[0], state[1])
        d.qvel[:] = 0.0
        # the extra (its own data: where it runs changes no result) takes a light phase: the configuration's of the
        # MPC's five, the tangent map's on the exo's other levels, its own on the bare wrist's
        staged_extra = extra(state) if extra is not None and level == "linear" else None
        if self.exo is not None:
            if level == "linear":      # the MPC's five phases fill its five steps; the others close the loop at once
                yield
            w.loop.close(state[:2].copy())
            if extra is not None and level != "linear":     # the tangent map in a phase of its own, with the extra
                yield
        # one forward at zero velocity gives the tangent map (positions only) and the holding torque; one more
        # with the measured velocity and the action gives the state the finite differences start from
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        tangent = w.tangent_map()
        # generalized gravity (and passive) torque at zero velocity: what the wrist needs to hold still
        stage = {"gravity": tangent.T @ (d.qfrc_bias - d.qfrc_passive), "state": state, "extra": staged_extra}
        if self.exo is not None:
            stage["input_jacobian"] = tangent[self._exo_input_dofs]
        if level == "dynamics":
            yield
            stage["mass"], stage["mass_derivatives"] = self._mass_and_derivatives(tangent)
        if state[2] != 0.0 or state[3] != 0.0:
            d.qvel[:] = tangent @ state[2:]
        w._kinematics_current = True
        d.ctrl[self.control_actuators] = action
        if level == "linear":
            mujoco.mj_forward(m, d)
        self._stage = stage
        if extra is not None and level != "linear" and self.exo is not None:
            stage["extra"] = extra(state)
        yield
        if level == "linear":
            A, B, B_d = np.eye(4), np.zeros((4, 2)), np.zeros((4, 2))
            if self.method == "mjd":
                self._linearize_mjd(tangent, state, A, B, B_d)
            else:
                yield from self._linearize_tangent(tangent, state, A, B, B_d)
            stage.update(A=A, B=B, B_d=B_d, B_d_pinv=np.linalg.pinv(B_d), c=self._next - A @ state - B @ action)
            yield
        elif extra is not None and self.exo is None:
            stage["extra"] = extra(state)
            yield

    def commit(self) -> Any:
        """Install the staged results of :meth:`phases`, all at once (A, B, c, g, J_u and M stay consistent).

        :returns: the result of the ``extra`` given to :meth:`phases` (None if none, or nothing staged).
        """
        stage, self._stage = self._stage, None
        if stage is None:
            return None
        for key in ("A", "B", "B_d", "B_d_pinv", "c", "gravity", "input_jacobian"):
            if key in stage:
                setattr(self, key, stage[key])
        if "input_jacobian" in stage:            # J_u⁻ᵀ once per refresh, not a solve per control step
            self._input_inverse_t = np.linalg.inv(self.input_jacobian.T)
        if "mass" in stage:
            self.dynamics = ReducedDynamics(stage["state"][:2], stage["mass"], stage["mass_derivatives"])
        return stage["extra"]

    def _mass_and_derivatives(self, tangent):
        """M = Gᵀ M_full G at the current posture (after mj_forward) and ∂M/∂q_k (2, 2, 2), last index k, by
        forward differences along qpos + ε G e_k (G re-solved there); the data is restored."""
        w, eps = self.wrist, self.epsilon
        m, d = w.model, w.data
        full = self._full_mass
        mujoco.mj_fullM(m, d, full)
        mass = tangent.T @ full @ tangent
        qpos = d.qpos.copy()
        derivatives = np.empty((2, 2, 2))
        for k in range(2):
            d.qpos[:] = qpos + eps * tangent[:, k]
            mujoco.mj_fwdPosition(m, d)
            g = w.tangent_map()
            mujoco.mj_fullM(m, d, full)
            derivatives[:, :, k] = (g.T @ full @ g - mass) / eps
        d.qpos[:] = qpos
        mujoco.mj_fwdPosition(m, d)
        return mass, derivatives

    def _step_from(self, qpos, qvel, ctrl, warmstart):
        """One nominal step from the given full state; returns the minimal state after it."""
        d = self.wrist.data
        d.qpos[:], d.qvel[:], d.ctrl[:], d.qacc_warmstart[:] = qpos, qvel, ctrl, warmstart
        mujoco.mj_step(self.wrist.model, d)
        return self.wrist.read_state(np.empty(4))

    def _perturbed_states(self, state, tangent):
        """Full (qpos, qvel) at state + ε e_j for j = 0..3, all on the constraints; the base state restored.

        Position directions: qpos + ε G e_j (on the constraints to first order), with the velocity re-solved
        there, G(q + ε e_j) q̇; velocity directions: qvel + ε G e_j.
        """
        w, eps = self.wrist, self.epsilon
        m, d = w.model, w.data
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        rates = np.asarray(state, float)[2:]
        states = []
        for j in range(2):
            d.qpos[:] = qpos + eps * tangent[:, j]
            mujoco.mj_fwdPosition(m, d)
            states.append((d.qpos.copy(), w.tangent_map() @ rates))
        for j in range(2):
            states.append((qpos, qvel + eps * tangent[:, j]))
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        return states

    def _linearize_tangent(self, tangent, state, A, B, B_d):
        d, eps = self.wrist.data, self.epsilon
        perturbed = self._perturbed_states(state, tangent)
        qpos, qvel, ctrl, warm = d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.qacc_warmstart.copy()
        self._next = self._step_from(qpos, qvel, ctrl, warm)
        for j, (p, v) in enumerate(perturbed):
            A[:, j] = (self._step_from(p, v, ctrl, warm) - self._next) / eps
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl
        yield
        for target, actuators in ((B, self.control_actuators), (B_d, self.disturbance_actuators)):
            for j, actuator in enumerate(actuators):
                pushed = ctrl.copy()
                pushed[actuator] += eps
                target[:, j] = (self._step_from(qpos, qvel, pushed, warm) - self._next) / eps
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl

    def _linearize_mjd(self, tangent, state, A, B, B_d):
        w = self.wrist
        m, d = w.model, w.data
        perturbed = self._perturbed_states(state, tangent)
        mujoco.mjd_transitionFD(m, d, self.epsilon, False, self._a_full, self._b_full, None, None)
        directions = np.stack([np.concatenate([mujoco_difference(m, d.qpos, p), v - d.qvel]) / self.epsilon
                               for p, v in perturbed], axis=1)                   # (2 nv, 4)
        t = w.angle_map
        nv = m.nv
        full = self._a_full @ directions
        A[:2], A[2:] = t @ full[:nv], t @ full[nv:]
        for target, actuators in ((B, self.control_actuators), (B_d, self.disturbance_actuators)):
            target[:2] = t @ self._b_full[:nv, actuators]
            target[2:] = t @ self._b_full[nv:, actuators]
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        mujoco.mj_step(m, d)
        self._next = w.read_state(np.empty(4))
        d.qpos[:], d.qvel[:] = qpos, qvel

    def predict(self, state: np.ndarray, action: np.ndarray,
                disturbance: np.ndarray | None = None) -> np.ndarray:
        """One control step ahead with the current linearisation.

        :param state: (q1, q2, q̇1, q̇2).
        :param action: the env action.
        :param disturbance: a generalized torque on (FE, RUD), entering through B_d.
        :returns: the predicted next state.
        """
        x = self.A @ state + self.B @ action + self.c
        if disturbance is not None:
            x += self.B_d @ disturbance
        return x

    def to_action(self, wrist_torque: np.ndarray) -> np.ndarray:
        """The env action that produces the wrist generalized torque τ.

        :param wrist_torque: τ on (FE, RUD) in N·m.
        :returns: τ itself on the bare wrist, J_u⁻ᵀ τ (the J1, J2 motor torques) on the exoskeleton.
        """
        if self.exo is None:
            return np.asarray(wrist_torque, float)
        return self._input_inverse_t @ wrist_torque


def mujoco_difference(model: mujoco.MjModel, base: np.ndarray, other: np.ndarray) -> np.ndarray:
    """The qpos difference in the tangent space, as mjd_transitionFD's state convention.

    :param model: the MuJoCo model.
    :param base: the reference qpos.
    :param other: the other qpos.
    :returns: ``other - base`` as an (nv,) tangent vector.
    """
    out = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, out, 1.0, base, other)
    return out


def holding_torque(wrist: Wrist, q: np.ndarray) -> np.ndarray:
    """The generalized torque that holds ``wrist`` still at a posture against gravity and its passive springs.

    :param wrist: the :class:`wrist_gym.Wrist`; its state is overwritten.
    :param q: the posture (q1, q2) in rad.
    :returns: the torque on (q1, q2) in N·m.
    """
    d = wrist.data
    d.ctrl[:] = 0.0
    wrist.set_angles(float(q[0]), float(q[1]))          # its mj_forward at zero velocity: bias, passive, tangent
    return wrist.tangent_map().T @ (d.qfrc_bias - d.qfrc_passive)


class ReducedDynamics:
    """M(q) and C(q, q̇) on (q1, q2) from MuJoCo's mass matrix projected with the tangent map, refreshed about q0.

    Built by :meth:`NominalPlant.phases` with ``level="dynamics"``: M(q) = M(q0) + Σ_k ∂M/∂q_k (q − q0)_k to first
    order, C from the Christoffel symbols of the first kind at q0, C_ij = Σ_k Γ_ijk q̇_k. The interface of
    :class:`wrist_gym.reduced_model.ReducedWristModel` that
    :func:`~wrist_gym.controllers.computed_torque.computed_torque` uses (J_u is applied by the plant's ``to_action``, so
    ``input_jacobian`` is the identity here). A few µs per call.

    :param q0: the posture (q1, q2) of the refresh.
    :param mass: M(q0), (2, 2).
    :param mass_derivatives: ∂M/∂q_k at q0, (2, 2, 2), last index k.
    """

    def __init__(self, q0: np.ndarray, mass: np.ndarray, mass_derivatives: np.ndarray) -> None:
        self.q0 = np.array(q0, float)
        self.mass = mass
        self.mass_derivatives = mass_derivatives
        dm = mass_derivatives                  # dm[a, b, c] = ∂M_ab/∂q_c;  Γ_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk)
        self.christoffel = 0.5 * (dm + np.einsum("ikj->ijk", dm) - np.einsum("jki->ijk", dm))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), to first order about q0.

        :param q: the posture (q1, q2).
        :returns: the (2, 2) mass matrix.
        """
        return self.mass + self.mass_derivatives @ (np.asarray(q, float) - self.q0)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q̇) from the Christoffel symbols at q0.

        :param q: the posture (unused: the symbols are those of q0).
        :param qd: the velocities (q̇1, q̇2).
        :returns: the (2, 2) Coriolis matrix.
        """
        return self.christoffel @ np.asarray(qd, float)

    def input_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The identity: the plant's ``to_action`` applies J_u.

        :param q: the posture (unused).
        :returns: the (2, 2) identity.
        """
        return np.eye(2)


class Refresh:
    """Relinearises a controller's nominal plant every ``every`` control steps, one phase per step.

    At a refresh step the plant's :meth:`~NominalPlant.phases` start about the measured state; each later step runs the
    next phase, then everything is installed at once (``plant.commit()`` and ``on_commit(extra_result)``). So the new
    model acts a few steps (4-8 ms) after its state was measured, and no step pays more than one phase: this keeps the
    100 Hz relinearisation out of the 500 Hz loop's tail. The first refresh of an episode (no model yet), or
    ``spread=False``, runs all phases at once. Call it as ``refresh(step, state, action)`` every control step.

    :param plant: the plant to relinearise.
    :param every: the refresh period in control steps.
    :param level: the :meth:`~NominalPlant.phases` level.
    :param on_commit: called with the ``extra`` result when a refresh is installed.
    :param extra: ``extra(state)``, e.g. the bare wrist's holding torque, run in one of the phases.
    :param spread: False: every refresh runs all its phases at once.
    """

    def __init__(self, plant: NominalPlant, every: int, level: str = "linear",
                 on_commit: Callable[[Any], None] | None = None, extra: Callable[[np.ndarray], Any] | None = None,
                 spread: bool = True) -> None:
        self.plant, self.every, self.level = plant, int(every), level
        self.on_commit, self.extra, self.spread = on_commit, extra, bool(spread)
        self.reset()

    def reset(self) -> None:
        """Forget any unfinished refresh: the next refresh of the episode runs all its phases at once."""
        self._pending = None
        self._ready = False

    def __call__(self, step, state, action):
        if step % self.every == 0:
            if self._pending is not None:          # the last one is unfinished: finish it first
                self._drain()
            self._pending = self._run(np.array(state, float), np.array(action, float))
            if not (self._ready and self.spread):
                self._drain()
                return
        if self._pending is not None:
            try:
                next(self._pending)
            except StopIteration:
                self._pending = None

    def _drain(self):
        for _ in self._pending:
            pass
        self._pending = None

    def _run(self, state, action):
        yield from self.plant.phases(state, action, self.level, self.extra)
        result = self.plant.commit()
        if self.on_commit is not None:
            self.on_commit(result)
        self._ready = True
