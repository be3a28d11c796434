"""Computed-torque tracking law of the ellipsoidal-joint paper (Eqs. 25-31)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from wrist_gym.controllers.plant import ReducedDynamics
    from wrist_gym.reduced_model import ReducedWristModel


def computed_torque(model: ReducedWristModel | ReducedDynamics, q: npt.ArrayLike, dq: npt.ArrayLike, rho: npt.ArrayLike,
                    drho: npt.ArrayLike, ddrho: npt.ArrayLike, kp: npt.ArrayLike = 1.0, kd: npt.ArrayLike = 1.0,
                    gravity_compensation: bool = True) -> np.ndarray:
    """u = −Kp ε − Kd ε̇ + J_u^{-T}(M ρ̈ − C(q, q̇) ρ̇) [− g(q)], ε = q − ρ (Eq. 25 with u_c of Eq. 31).

    ``model`` is a :class:`wrist_gym.reduced_model.ReducedWristModel` (or anything with ``mass_matrix``,
    ``coriolis_matrix``, ``gravity_torque`` and ``input_jacobian``). Gains are scalars or (2, 2) matrices
    (N·m/rad, N·m·s/rad). Returns the input torques (2,) in N·m. The paper has no gravity; with gravity on,
    cancelling g(q) keeps the Lyapunov argument of Eq. 31 valid.
    """
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    kp, kd = (np.asarray(g, float) * np.eye(2) if np.ndim(g) == 0 else np.asarray(g, float) for g in (kp, kd))
    error, error_rate = q - rho, dq - drho
    generalized = model.mass_matrix(q) @ ddrho - model.coriolis_matrix(q, dq) @ drho
    if gravity_compensation:
        generalized = generalized - model.gravity_torque(q)
    feedforward = np.linalg.solve(model.input_jacobian(q).T, generalized)
    return -kp @ error - kd @ error_rate + feedforward
