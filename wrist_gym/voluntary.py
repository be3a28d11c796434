"""Voluntary reference motions ρ(t) for (q1, q2) = (FE, RUD), with analytic ρ̇ and ρ̈ (rad, rad/s, rad/s²)."""
from __future__ import annotations

import numpy as np


class Eq33Reference:
    """The ellipsoidal-joint paper's Eq. 33: ρ = (π/8)[2 sin(πt) + cos(3πt), 0.5 cos(πt) − 0.5 sin(2πt)]."""

    name = "eq33"

    def __call__(self, t: float):
        """(ρ, ρ̇, ρ̈), each (2,), at time t (s)."""
        a = np.pi / 8.0
        p = np.pi
        s1, c1 = np.sin(p * t), np.cos(p * t)
        s2, c2 = np.sin(2 * p * t), np.cos(2 * p * t)
        s3, c3 = np.sin(3 * p * t), np.cos(3 * p * t)
        rho = a * np.array([2 * s1 + c3, 0.5 * c1 - 0.5 * s2])
        drho = a * np.array([2 * p * c1 - 3 * p * s3, -0.5 * p * s1 - p * c2])
        ddrho = a * np.array([-2 * p * p * s1 - 9 * p * p * c3, -0.5 * p * p * c1 + 2 * p * p * s2])
        return rho, drho, ddrho
