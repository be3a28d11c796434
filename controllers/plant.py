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
"""
from __future__ import annotations

import mujoco
import numpy as np

from wrist_gym.wrist import Wrist


class NominalPlant:
    def __init__(self, env, model_params: dict | None = None):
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
        mujoco.mjd_transitionFD(m, d, 1e-6, False, self._a_full, self._b_full, None, None)
        t = w.angle_map
        nv = m.nv
        a = self._a_full
        self.A[:2, :2] = t @ a[:nv, :nv] @ tangent
        self.A[:2, 2:] = t @ a[:nv, nv:] @ tangent
        self.A[2:, :2] = t @ a[nv:, :nv] @ tangent
        self.A[2:, 2:] = t @ a[nv:, nv:] @ tangent
        for target, actuators in ((self.B, self.control_actuators), (self.B_d, self.disturbance_actuators)):
            target[:2] = t @ self._b_full[:nv, actuators]
            target[2:] = t @ self._b_full[nv:, actuators]
        self.B_d_pinv = np.linalg.pinv(self.B_d)
        mujoco.mj_step(m, d)
        w.read_state(self._state)
        self.c = self._state - self.A @ np.asarray(state, float) - self.B @ np.asarray(action, float)
        if self.exo is not None:
            dofs = [m.joint(n).dofadr[0] for n in ("tawe_j1", "tawe_j2")]
            self.input_jacobian = tangent[dofs]
        return self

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
