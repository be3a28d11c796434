"""Tremor torque generators: seeded, precomputed per episode at the control rate.

Tremor enters the plant as a muscle torque on (q1, q2) = (FE, RUD), N·m (``Wrist.apply_muscle_torque``).
Controllers never see it except through the motion it causes.

Presets (sources in ``shared/reference/tremor-and-control.md``):

=================  ===========  =====================================================================
name               band (Hz)    generator
=================  ===========  =====================================================================
``parkinsonian``   3-6          7 frequencies linspace(3, 6, 7); sine and cosine coefficients
                                U(−0.1, 0.1) N·m per axis (MPC paper; RA-L 2021 authors' code)
``essential``      4-12         17 frequencies linspace(4, 12, 17); coefficients U(−0.1, 0.1) N·m
                                (band of the 2018 consensus statement; the generator mirrors the above)
``jbme``           4-8          17 sines at 4, 4.25, …, 8 Hz, amplitude 0.2·U(0, 1) N·m, phase U(−π, π)
                                (J. Biomech. Eng. 2020 authors' code)
``none``           —            zero torque
``recorded``       —            a user's CSV (time s, FE N·m, RUD N·m) resampled to the control rate
=================  ===========  =====================================================================

Options beyond the papers (all presets): ``band`` (Hz, replaces the preset's and re-spaces its
frequencies), ``n_components``, ``rms`` (N·m; a number for both axes or an (FE, RUD) pair, rescaling the
drawn amplitudes), ``rud_ratio`` (RUD/FE RMS ratio, applied after ``rms``), ``am_depth`` and ``am_hz``
(slow amplitude modulation 1 + depth·sin(2π f t + φ)), ``drift_hz`` and ``drift_period`` (the modal
frequency wanders sinusoidally by ± drift_hz, about ±1.5 Hz in patients).
"""
from __future__ import annotations

import csv
import dataclasses
import pathlib

import numpy as np

PRESETS = ("parkinsonian", "essential", "jbme", "none", "recorded")


@dataclasses.dataclass(frozen=True)
class MultisineSpec:
    band: tuple            # (f_low, f_high), Hz
    n_components: int
    style: str             # "coefficients": sin & cos coefficients U(-a, a); "amplitude-phase": a·U(0,1), U(-π, π)
    scale: float           # a, N·m


_MULTISINE_PRESETS = {
    "parkinsonian": MultisineSpec((3.0, 6.0), 7, "coefficients", 0.1),
    "essential": MultisineSpec((4.0, 12.0), 17, "coefficients", 0.1),
    "jbme": MultisineSpec((4.0, 8.0), 17, "amplitude-phase", 0.2),
}


def _pair(value, name):
    pair = np.broadcast_to(np.asarray(value, dtype=float), (2,)).copy()
    if not np.all(np.isfinite(pair)) or np.any(pair < 0):
        raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
    return pair


class Tremor:
    """Base class: ``reset(rng, n_steps, dt)`` precomputes the torque (n_steps + 1, 2); ``torque[k]`` at t = k·dt."""

    name = "base"
    band = None

    def __init__(self):
        self.torque = np.zeros((1, 2))

    def reset(self, rng: np.random.Generator, n_steps: int, dt: float) -> np.ndarray:
        self.torque = np.zeros((n_steps + 1, 2))
        return self.torque


class NoTremor(Tremor):
    name = "none"

    def __init__(self, **kwargs):
        if kwargs:
            raise ValueError(f"tremor 'none' takes no options, got {sorted(kwargs)}")
        super().__init__()


class MultisineTremor(Tremor):
    """Sum of sines on each axis, drawn anew at every reset from the episode's random generator."""

    def __init__(self, preset: str, band=None, n_components=None, rms=None, rud_ratio=None,
                 am_depth=0.0, am_hz=0.2, drift_hz=0.0, drift_period=10.0):
        super().__init__()
        spec = _MULTISINE_PRESETS[preset]
        self.name = preset
        self.band = tuple(float(f) for f in (band if band is not None else spec.band))
        if not (len(self.band) == 2 and 0.0 < self.band[0] < self.band[1]):
            raise ValueError(f"band must be (f_low, f_high) with 0 < f_low < f_high (Hz), got {band!r}")
        self.n_components = int(n_components if n_components is not None else spec.n_components)
        if self.n_components < 1:
            raise ValueError(f"n_components must be >= 1, got {n_components!r}")
        self.style, self.scale = spec.style, spec.scale
        self.rms = None if rms is None else _pair(rms, "rms")
        self.rud_ratio = None if rud_ratio is None else float(_pair(rud_ratio, "rud_ratio")[0])
        if not 0.0 <= am_depth < 1.0:
            raise ValueError(f"am_depth must be in [0, 1), got {am_depth!r}")
        if drift_hz < 0 or drift_hz >= self.band[0]:
            raise ValueError(f"drift_hz must be in [0, f_low), got {drift_hz!r}")
        self.am_depth, self.am_hz = float(am_depth), float(am_hz)
        self.drift_hz, self.drift_period = float(drift_hz), float(drift_period)
        self.frequencies = np.linspace(*self.band, self.n_components)

    def _draw(self, rng):
        """Amplitudes (n, 2) and phases (n, 2) of a·sin(2π f t + φ)."""
        shape = (self.n_components, 2)
        if self.style == "coefficients":
            sin_c = rng.uniform(-self.scale, self.scale, shape)
            cos_c = rng.uniform(-self.scale, self.scale, shape)
            return np.hypot(sin_c, cos_c), np.arctan2(cos_c, sin_c)
        return self.scale * rng.uniform(0.0, 1.0, shape), rng.uniform(-np.pi, np.pi, shape)

    def reset(self, rng, n_steps, dt):
        amplitude, phase = self._draw(rng)
        stationary_rms = np.sqrt(0.5 * (amplitude**2).sum(axis=0))
        gain = np.ones(2)
        if self.rms is not None:
            gain = self.rms / np.maximum(stationary_rms, 1e-300)
        if self.rud_ratio is not None:
            gain[1] = self.rud_ratio * gain[0] * stationary_rms[0] / max(stationary_rms[1], 1e-300)
        amplitude = amplitude * gain
        t = np.arange(n_steps + 1) * dt
        # instantaneous frequency f_k + δ(t), δ = drift_hz·sin(2π t / T + ψ): phase = 2π(f_k t + ∫δ)
        psi = rng.uniform(-np.pi, np.pi)
        drift_phase = np.zeros_like(t)
        if self.drift_hz > 0:
            omega = 2 * np.pi / self.drift_period
            drift_phase = (self.drift_hz / omega) * (np.cos(psi) - np.cos(omega * t + psi))
        arg = 2 * np.pi * (np.outer(t, self.frequencies) + drift_phase[:, None])      # (n+1, n_comp)
        torque = (np.sin(arg[:, :, None] + phase[None, :, :]) * amplitude[None, :, :]).sum(axis=1)
        if self.am_depth > 0:
            am_phase = rng.uniform(-np.pi, np.pi, 2)
            torque *= 1.0 + self.am_depth * np.sin(2 * np.pi * self.am_hz * t[:, None] + am_phase[None, :])
        self.torque = torque
        return torque


class RecordedTremor(Tremor):
    """Replays a CSV of (time s, FE torque N·m, RUD torque N·m), linearly resampled to the control rate.

    Episodes longer than the recording wrap around to its start (a recording is a sample of a stationary
    tremor; the period is its duration plus one sample interval). ``rms`` rescales each axis as for the synthetic presets.
    """

    name = "recorded"

    def __init__(self, path=None, rms=None, band=None):
        super().__init__()
        if path is None:
            raise ValueError("tremor 'recorded' needs tremor_kwargs={'path': 'file.csv'} (time, FE, RUD)")
        self.path = pathlib.Path(path)
        rows = []
        with open(self.path, newline="") as handle:
            for row in csv.reader(handle):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    rows.append([float(v) for v in row[:3]])
                except ValueError:
                    if rows:
                        raise ValueError(f"{self.path}: non-numeric row {row!r}") from None
                    continue                                   # a header line
        data = np.asarray(rows, float)
        if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != 3:
            raise ValueError(f"{self.path}: need at least two rows of time, FE torque, RUD torque")
        if not np.all(np.diff(data[:, 0]) > 0) or not np.all(np.isfinite(data)):
            raise ValueError(f"{self.path}: times must be strictly increasing and all values finite")
        self.times, self.values = data[:, 0] - data[0, 0], data[:, 1:]
        self.rms = None if rms is None else _pair(rms, "rms")
        self.band = None if band is None else tuple(band)

    def reset(self, rng, n_steps, dt):
        # the recording repeats with period = its duration plus one sample interval
        period = self.times[-1] + float(np.median(np.diff(self.times)))
        t = np.arange(n_steps + 1) * dt
        torque = np.stack([np.interp(t, self.times, self.values[:, j], period=period) for j in range(2)], axis=1)
        if self.rms is not None:
            torque *= self.rms / np.maximum(np.sqrt((self.values**2).mean(axis=0)), 1e-300)
        self.torque = torque
        return torque


def make_tremor(name: str = "parkinsonian", **kwargs) -> Tremor:
    """A tremor generator by preset name; kwargs as in the module docstring."""
    if name not in PRESETS:
        raise ValueError(f"unknown tremor {name!r}; valid tremors: {', '.join(PRESETS)}")
    if name == "none":
        return NoTremor(**kwargs)
    if name == "recorded":
        return RecordedTremor(**kwargs)
    import inspect
    valid = set(inspect.signature(MultisineTremor).parameters) - {"preset"}
    unknown = sorted(set(kwargs) - valid)
    if unknown:
        raise ValueError(f"unknown tremor option(s) {unknown}; valid: {', '.join(sorted(valid))}")
    return MultisineTremor(name, **kwargs)
