"""Analytic reduced 2-DOF dynamics of the wrist ([Wang2020] Eqs. 16-23), in numpy.

The hand is one rigid body (mass m, centre of mass d0 in the hand frame, inertia Φ about it). With the
kinematics of :mod:`wrist_gym.kinematics` the centre of mass moves as ``d_m = R d0 + q_d`` (Eq. 16) and
the body-frame angular velocity is ``ω_b = Rᵀ J_ω q̇`` (Eq. 17). Then (Eqs. 18-22)

    M(q) = J_bᵀ Φ J_b + m J_dᵀ J_d,          M q̈ + C(q, q̇) q̇ = τ + J_dᵀ m g − K q − B q̇,

with C built from the Christoffel symbols of M, so that Ṁ − 2C is skew-symmetric. ∂M/∂q_k is taken by the
complex-step method on the analytic Jacobians (exact to round-off, no step-size trade-off). ``τ`` are the
generalized torques on (q1, q2) in N·m; the wrist's input Jacobian J_u (Eq. 22) is the identity because
the exoskeleton torques of :class:`wrist_gym.Wrist` act directly on (q1, q2).

This is the oracle for the MuJoCo model's tests and a model the controllers may use.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import kinematics
from .parameters import WristParameters

if TYPE_CHECKING:
    from collections.abc import Callable

_COMPLEX_STEP = 1e-30


def _mv(matrices, vectors):
    """``matrices[i] @ vectors[i]`` for a stack: (n, a, b) @ (n, b) -> (n, a)."""
    return np.matmul(matrices, vectors[..., None])[..., 0]


class ReducedWristModel:
    """Reduced dynamics of one joint model with given parameters. All methods take q, q̇ of shape (2,).

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param params: the hand's and the wrist's parameters.
    """

    def __init__(self, joint: str, params: WristParameters) -> None:
        self.joint = kinematics.check_joint(joint)
        self.params = params.validate()
        self._semi_axes = params.semi_axes
        self._com = params.com_vector
        self._inertia = params.inertia_matrix
        self._mass = params.mass
        self._gravity = params.gravity_vector
        self._stiffness = np.asarray(params.stiffness, float)
        self._damping = np.asarray(params.damping, float)
        #: the FE–RUD coupled impedance (2×2 matrices); None when diagonal (the diagonal products stay as they were)
        self._coupled = (params.stiffness_matrix, params.damping_matrix) if params.coupled else None

    # --- kinematics -------------------------------------------------------------------------------------
    def jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The body-frame angular and the centre-of-mass linear velocity Jacobians.

        :param q: (q1, q2), rad.
        :returns: (J_b, J_d), each (3, 2).
        """
        rotation, j_omega = kinematics.rotation_and_angular_jacobian(self.joint, q)
        j_centre = kinematics.centre_velocity_jacobian(rotation, j_omega, self._semi_axes)
        j_com = j_centre + kinematics.cross_columns(j_omega, rotation @ self._com)
        return rotation.T @ j_omega, j_com

    def com_position(self, q: np.ndarray) -> np.ndarray:
        """Hand centre of mass d_m in the fixed frame, Eq. 16.

        :param q: (q1, q2), rad.
        :returns: d_m (3,), m.
        """
        rotation = kinematics.hand_rotation(self.joint, q)
        return kinematics.centre_from_rotation(rotation, self._semi_axes) + rotation @ self._com

    # --- dynamics ---------------------------------------------------------------------------------------
    def _mass_matrix_from(self, j_body, j_com):
        return j_body.T @ self._inertia @ j_body + self._mass * (j_com.T @ j_com)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), kg·m².

        :param q: (q1, q2), rad.
        :returns: (2, 2).
        """
        return self._mass_matrix_from(*self.jacobians(q))

    def mass_matrix_derivatives(self, q: np.ndarray) -> np.ndarray:
        """∂M/∂q_k, by the complex-step method.

        :param q: (q1, q2), rad.
        :returns: (2, 2, 2), the last index k.
        """
        q = np.asarray(q, dtype=float)
        out = np.empty((2, 2, 2))
        for k in range(2):
            qc = q.astype(complex)
            qc[k] += 1j * _COMPLEX_STEP
            out[:, :, k] = self.mass_matrix(qc).imag / _COMPLEX_STEP
        return out

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q̇) from Christoffel symbols of the first kind: C_ij = Σ_k Γ_ijk q̇_k.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :returns: (2, 2).
        """
        dm = self.mass_matrix_derivatives(q)
        # dm[a, b, c] = ∂M_ab/∂q_c;  Γ_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk)
        gamma = 0.5 * (dm + np.einsum("ikj->ijk", dm) - np.einsum("jki->ijk", dm))
        return gamma @ np.asarray(qd, dtype=float)

    def mass_matrix_rate(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Ṁ(q, q̇) = Σ_k ∂M/∂q_k q̇_k.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :returns: (2, 2).
        """
        return self.mass_matrix_derivatives(q) @ np.asarray(qd, dtype=float)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity force J_dᵀ m g on (q1, q2) (moves the hand downhill; no springs).

        :param q: (q1, q2), rad.
        :returns: (2,), N·m.
        """
        _, j_com = self.jacobians(q)
        return self._mass * (j_com.T @ self._gravity)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ − g(q) − (−K q − B q̇): the generalized torque that gives q̈ at (q, q̇).
        The same operations as the four methods called apart, with the real Jacobians evaluated once.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :param qdd: (q̈1, q̈2), rad/s².
        :returns: (2,), N·m.
        """
        j_body, j_com = self.jacobians(q)
        gravity = self._mass * (j_com.T @ self._gravity)
        return (self._mass_matrix_from(j_body, j_com) @ qdd + self.coriolis_matrix(q, qd) @ qd - gravity
                - self.passive_torque(q, qd))

    def inverse_dynamics_many(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """:meth:`inverse_dynamics` of n states at once, row by row the same bits (the kinematics of
        :func:`wrist_gym.kinematics.rotations_and_angular_jacobians`, the products as matmul stacks).

        :param q: (n, 2) angles, rad.
        :param qd: (n, 2) velocities, rad/s.
        :param qdd: (n, 2) accelerations, rad/s².
        :returns: (n, 2), N·m.
        """
        q, qd, qdd = (np.asarray(v, float).reshape(-1, 2) for v in (q, qd, qdd))
        j_body, j_com = self._jacobians_many(q)
        gravity = self._mass * _mv(np.swapaxes(j_com, 1, 2), np.broadcast_to(self._gravity, (len(q), 3)))
        derivatives = np.empty((len(q), 2, 2, 2))
        for k in range(2):                              # mass_matrix_derivatives, each row's complex step
            qc = q.astype(complex)
            qc[:, k] += 1j * _COMPLEX_STEP
            derivatives[:, :, :, k] = self._mass_matrices_from(*self._jacobians_many(qc)).imag / _COMPLEX_STEP
        # coriolis_matrix: Γ_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk), then Γ q̇ (a stack of (2, 2) @ (2,))
        gamma = 0.5 * (derivatives + np.swapaxes(derivatives, 2, 3) - derivatives.transpose(0, 3, 1, 2))
        coriolis = np.matmul(gamma, qd[:, None, :, None])[..., 0]
        if self._coupled is not None:
            stiffness, damping = self._coupled
            passive = (-_mv(np.broadcast_to(stiffness, (len(q), 2, 2)), q)
                       - _mv(np.broadcast_to(damping, (len(q), 2, 2)), qd))
        else:
            passive = -self._stiffness * q - self._damping * qd
        return (_mv(self._mass_matrices_from(j_body, j_com), qdd) + _mv(coriolis, qd) - gravity - passive)

    def _jacobians_many(self, q):
        """:meth:`jacobians` of (n, 2) postures: (n, 3, 2) each."""
        rotation, j_omega = kinematics.rotations_and_angular_jacobians(self.joint, q)
        j_centre = kinematics.centre_velocity_jacobians(rotation, j_omega, self._semi_axes)
        com = np.broadcast_to(self._com, (len(q), 3))
        j_com = j_centre + kinematics.cross_columns_many(j_omega, _mv(rotation, com))
        return np.swapaxes(rotation, 1, 2) @ j_omega, j_com

    def _mass_matrices_from(self, j_body, j_com):
        j_body_t = np.swapaxes(j_body, 1, 2)
        return j_body_t @ self._inertia @ j_body + self._mass * (np.swapaxes(j_com, 1, 2) @ j_com)

    def input_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_u of Eq. 22: maps input torques to generalized forces (identity for the bare wrist).

        :param q: (q1, q2), rad.
        :returns: (2, 2).
        """
        return np.eye(2)

    def passive_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Passive wrist impedance −K q − B q̇ on (q1, q2) (zero by default); K and B are 2×2 with the FE–RUD
        coupling terms (``stiffness_coupling``, ``damping_coupling``) when they are given.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :returns: (2,), N·m.
        """
        if self._coupled is not None:
            stiffness, damping = self._coupled
            return -stiffness @ np.asarray(q, float) - damping @ np.asarray(qd, float)
        return -self._stiffness * np.asarray(q, float) - self._damping * np.asarray(qd, float)

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ from M q̈ = τ + g(q) − K q − B q̇ − C(q, q̇) q̇.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :param tau: the generalized input torques (2,), N·m.
        :returns: q̈ (2,), rad/s².
        """
        j_body, j_com = self.jacobians(q)
        gravity = self._mass * (j_com.T @ self._gravity)
        rhs = np.asarray(tau, float) + gravity + self.passive_torque(q, qd) - self.coriolis_matrix(q, qd) @ qd
        return np.linalg.solve(self._mass_matrix_from(j_body, j_com), rhs)

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic energy ½ q̇ᵀ M(q) q̇.

        :param q: (q1, q2), rad.
        :param qd: (q̇1, q̇2), rad/s.
        :returns: J.
        """
        return 0.5 * qd @ self.mass_matrix(q) @ qd

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravity plus passive-spring potential energy.

        :param q: (q1, q2), rad.
        :returns: J.
        """
        q = np.asarray(q, float)
        if self._coupled is not None:
            return -self._mass * (self._gravity @ self.com_position(q)) + 0.5 * q @ self._coupled[0] @ q
        return -self._mass * (self._gravity @ self.com_position(q)) + 0.5 * self._stiffness @ q**2

    def state_derivative(self, t: float, state: np.ndarray,
                         torque_fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
        """dx/dt for x = (q1, q2, q̇1, q̇2), for scipy's solve_ivp.

        :param t: time, s.
        :param state: x.
        :param torque_fn: ``torque_fn(t, q, q̇) -> τ``.
        :returns: dx/dt (4,).
        """
        q, qd = state[:2], state[2:]
        return np.concatenate([qd, self.acceleration(q, qd, torque_fn(t, q, qd))])

    def simulate(self, q0: np.ndarray, dq0: np.ndarray,
                 torque_fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray], dt: float,
                 steps: int) -> np.ndarray:
        """Integrate with classical RK4 at step ``dt``, the torque held over each step (zero-order hold).

        ``torque_fn(t, q, q̇) -> τ`` is sampled at the start of each step, as a discrete controller driving
        :class:`wrist_gym.Wrist` would be.

        :param q0: the initial angles (2,), rad.
        :param dq0: the initial velocities (2,), rad/s.
        :param torque_fn: the input torque.
        :param dt: the step, s.
        :param steps: the number of steps.
        :returns: the states (steps + 1, 4) = (q1, q2, q̇1, q̇2).
        """
        states = np.empty((steps + 1, 4))
        states[0] = np.concatenate([np.asarray(q0, float), np.asarray(dq0, float)])
        for i in range(steps):
            t, x = i * dt, states[i]
            tau = np.asarray(torque_fn(t, x[:2], x[2:]), float)

            def f(y):
                return np.concatenate([y[2:], self.acceleration(y[:2], y[2:], tau)])

            k1 = f(x)
            k2 = f(x + 0.5 * dt * k1)
            k3 = f(x + 0.5 * dt * k2)
            k4 = f(x + dt * k3)
            states[i + 1] = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return states
