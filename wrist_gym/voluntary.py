"""Voluntary reference motions ρ(t) for (q1, q2) = (FE, RUD), with analytic ρ̇ and ρ̈ (rad, rad/s, rad/s²).

=================  ==========================================================================================
name               motion
=================  ==========================================================================================
``eq33``           ellipsoidal-joint paper Eq. 33: (π/8)[2 sin(πt) + cos(3πt), 0.5 cos(πt) − 0.5 sin(2πt)]
``quasiperiodic``  Σ_k a sin(2π f_k t + φ_k), ``n_components`` = 10 frequencies U(0.2, 0.4) Hz, phases U(−π, π),
                   a = ``amplitude`` / n on FE (peak ≤ 0.4 rad) and × ``rud_scale`` = 0.5 on RUD, drawn at
                   reset from the episode's generator (RA-L 2021 authors' voluntary motion), plus ``centre``
``hold``           a constant ``posture`` (default (0, 0)), the MPC paper's tremor tests
=================  ==========================================================================================

``evaluate(t)`` takes an array of times (s) and returns (ρ, ρ̇, ρ̈), each (len(t), 2); ``ref(t)`` is the same
for one time, each (2,).
"""
from __future__ import annotations

import numpy as np

from . import validation

REFERENCES = ("eq33", "quasiperiodic", "hold")


class Reference:
    name = "base"

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the random parts (if any) from the episode's generator."""

    def evaluate(self, t):
        raise NotImplementedError

    def __call__(self, t: float):
        rho, drho, ddrho = self.evaluate(np.array([t], dtype=float))
        return rho[0], drho[0], ddrho[0]


class Eq33Reference(Reference):
    """The ellipsoidal-joint paper's Eq. 33."""

    name = "eq33"

    def __init__(self):
        pass

    def evaluate(self, t):
        t = np.asarray(t, float)
        a, p = np.pi / 8.0, np.pi
        s1, c1 = np.sin(p * t), np.cos(p * t)
        s2, c2 = np.sin(2 * p * t), np.cos(2 * p * t)
        s3, c3 = np.sin(3 * p * t), np.cos(3 * p * t)
        rho = a * np.stack([2 * s1 + c3, 0.5 * c1 - 0.5 * s2], axis=-1)
        drho = a * np.stack([2 * p * c1 - 3 * p * s3, -0.5 * p * s1 - p * c2], axis=-1)
        ddrho = a * np.stack([-2 * p * p * s1 - 9 * p * p * c3, -0.5 * p * p * c1 + 2 * p * p * s2], axis=-1)
        return rho, drho, ddrho


class HoldReference(Reference):
    """A constant posture (rad)."""

    name = "hold"

    def __init__(self, posture=(0.0, 0.0)):
        self.posture = np.asarray(posture, float)
        if self.posture.shape != (2,) or not np.all(np.isfinite(self.posture)):
            raise ValueError(f"posture must be a finite (FE, RUD) pair in rad, got {posture!r}")

    def evaluate(self, t):
        n = np.size(t)
        return np.tile(self.posture, (n, 1)), np.zeros((n, 2)), np.zeros((n, 2))


class QuasiperiodicReference(Reference):
    """Multi-harmonic voluntary motion with incommensurate frequencies, drawn at reset."""

    name = "quasiperiodic"

    def __init__(self, n_components=10, band=(0.2, 0.4), amplitude=0.4, rud_scale=0.5, centre=(0.0, 0.0)):
        n_components = validation.integer("n_components", n_components, low=1)
        try:
            band = (float(band[0]), float(band[1])) if len(band) == 2 else ()
        except (TypeError, ValueError):
            band = ()
        if not (len(band) == 2 and np.all(np.isfinite(band)) and 0 < band[0] < band[1]):
            raise ValueError(f"band must be (f_low, f_high) Hz with 0 < f_low < f_high, finite, got {band!r}")
        self.n_components, self.band = n_components, band
        self.amplitude = validation.number("amplitude", amplitude, low=0.0, unit="rad")
        self.rud_scale = validation.number("rud_scale", rud_scale, low=0.0)
        self.centre = validation.array("centre", centre, (2,), unit="rad")
        self.reset(np.random.default_rng(0))

    def reset(self, rng):
        shape = (self.n_components, 2)
        self.omega = 2 * np.pi * rng.uniform(*self.band, shape)
        self.phase = rng.uniform(-np.pi, np.pi, shape)
        self.gain = (self.amplitude / self.n_components) * np.array([1.0, self.rud_scale])

    def evaluate(self, t):
        arg = np.asarray(t, float).reshape(-1, 1, 1) * self.omega[None] + self.phase[None]   # (n, k, 2)
        s, c = np.sin(arg), np.cos(arg)
        rho = self.centre + self.gain * s.sum(axis=1)
        drho = self.gain * (self.omega[None] * c).sum(axis=1)
        ddrho = -self.gain * (self.omega[None] ** 2 * s).sum(axis=1)
        return rho, drho, ddrho


def make_reference(name: str = "hold", **kwargs) -> Reference:
    classes = {"eq33": Eq33Reference, "quasiperiodic": QuasiperiodicReference, "hold": HoldReference}
    if name not in classes:
        raise ValueError(f"unknown reference {name!r}; valid references: {', '.join(REFERENCES)}")
    try:
        return classes[name](**kwargs)
    except TypeError as error:
        raise ValueError(f"bad options for reference {name!r}: {error}") from None
