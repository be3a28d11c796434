"""The controllers' nominal plant: the environment's MJCF without tremor, linearised in (q, q̇).

A controller never sees the true tremor. It builds its own copy of the plant from ``env.plant_kwargs``
(optionally with mismatched parameters), stepping at the control period with ``implicitfast`` (RK4 is
rejected by ``mjd_transitionFD``), and linearises it about the measured state:

    x_{k+1} ≈ A x_k + B u_k + B_d d_k + c,    x = (q1, q2, q̇1, q̇2),

where u are the env's actions (wrist torques for Wrist-v0, J1/J2 motor torques for TAWE-v0), d a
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

import mujoco
import numpy as np

from wrist_gym.wrist import Wrist


class NominalPlant:
    METHODS = ("tangent", "mjd")

    def __init__(self, env, model_params: dict | None = None, method: str = "tangent", epsilon: float = 1e-6):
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
        self.gravity = np.zeros(2)          # wrist generalized torque that holds the linearisation posture
        self._state = np.zeros(4)

    def linearize(self, state, action):
        """Relinearise about state (q1, q2, q̇1, q̇2) with the action held; updates A, B, B_d, c, J_u, g."""
        w = self.wrist
        m, d = w.model, w.data
        w.set_angles(*state)
        d.ctrl[:] = 0.0
        tangent = w.tangent_map()
        # generalized gravity (and passive) torque at zero velocity: what the wrist needs to hold still
        qvel = d.qvel.copy()
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.gravity = tangent.T @ (d.qfrc_bias - d.qfrc_passive)
        d.qvel[:] = qvel
        d.ctrl[self.control_actuators] = action
        mujoco.mj_forward(m, d)
        if self.method == "mjd":
            self._linearize_mjd(tangent, state)
        else:
            self._linearize_tangent(tangent, state)
        self.B_d_pinv = np.linalg.pinv(self.B_d)
        self.c = self._next - self.A @ np.asarray(state, float) - self.B @ np.asarray(action, float)
        if self.exo is not None:
            dofs = [m.joint(n).dofadr[0] for n in ("tawe_j1", "tawe_j2")]
            self.input_jacobian = tangent[dofs]
        return self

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

    def _linearize_tangent(self, tangent, state):
        d, eps = self.wrist.data, self.epsilon
        perturbed = self._perturbed_states(state, tangent)
        qpos, qvel, ctrl, warm = d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.qacc_warmstart.copy()
        self._next = self._step_from(qpos, qvel, ctrl, warm)
        for j, (p, v) in enumerate(perturbed):
            self.A[:, j] = (self._step_from(p, v, ctrl, warm) - self._next) / eps
        for target, actuators in ((self.B, self.control_actuators), (self.B_d, self.disturbance_actuators)):
            for j, actuator in enumerate(actuators):
                pushed = ctrl.copy()
                pushed[actuator] += eps
                target[:, j] = (self._step_from(qpos, qvel, pushed, warm) - self._next) / eps
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl

    def _linearize_mjd(self, tangent, state):
        w = self.wrist
        m, d = w.model, w.data
        perturbed = self._perturbed_states(state, tangent)
        mujoco.mjd_transitionFD(m, d, self.epsilon, False, self._a_full, self._b_full, None, None)
        directions = np.stack([np.concatenate([mujoco_difference(m, d.qpos, p), v - d.qvel]) / self.epsilon
                               for p, v in perturbed], axis=1)                   # (2 nv, 4)
        t = w.angle_map
        nv = m.nv
        full = self._a_full @ directions
        self.A[:2], self.A[2:] = t @ full[:nv], t @ full[nv:]
        for target, actuators in ((self.B, self.control_actuators), (self.B_d, self.disturbance_actuators)):
            target[:2] = t @ self._b_full[:nv, actuators]
            target[2:] = t @ self._b_full[nv:, actuators]
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        mujoco.mj_step(m, d)
        self._next = w.read_state(np.empty(4))
        d.qpos[:], d.qvel[:] = qpos, qvel

    def predict(self, state, action, disturbance=None):
        """One control step ahead with the current linearisation."""
        x = self.A @ state + self.B @ action + self.c
        if disturbance is not None:
            x += self.B_d @ disturbance
        return x

    def to_action(self, wrist_torque):
        """Env action that produces the wrist generalized torque τ: τ itself, or J_u⁻ᵀ τ for the exoskeleton."""
        if self.exo is None:
            return np.asarray(wrist_torque, float)
        return np.linalg.solve(self.input_jacobian.T, wrist_torque)


def mujoco_difference(model, base, other):
    """qpos difference in the tangent space (nv,), as mjd_transitionFD's state convention."""
    out = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, out, 1.0, base, other)
    return out


def holding_torque(wrist, q) -> np.ndarray:
    """The generalized torque on (q1, q2) that holds ``wrist`` still at posture q against gravity and its
    passive springs (its state is overwritten)."""
    wrist.set_angles(float(q[0]), float(q[1]))
    d = wrist.data
    d.ctrl[:] = 0.0
    mujoco.mj_forward(wrist.model, d)
    return wrist.tangent_map().T @ (d.qfrc_bias - d.qfrc_passive)
