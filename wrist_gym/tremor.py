"""Tremor torque generators: seeded per episode, evaluated at the control rate in blocks.

``start(rng, n_steps, dt)`` draws an episode's random parts; ``block(start, stop)`` then gives the torques at
samples start..stop−1 (t = k·dt), so memory and reset time do not grow with the episode (the environment asks
for a few seconds at a time). ``reset(rng, n_steps, dt)`` is both at once for the whole episode, (n_steps + 1, 2);
a block holds exactly the same values as the same rows of ``reset``'s array (the closed form at the same times).

Tremor enters the plant as a muscle torque on (q1, q2) = (FE, RUD), N·m (``Wrist.apply_muscle_torque``).
Controllers never see it except through the motion it causes.

Presets (sources by key, full citations in docs/references.md):

| name | band (Hz) | generator |
|---|---|---|
| ``parkinsonian`` | 3-6 | 7 frequencies linspace(3, 6, 7); sine and cosine coefficients U(−0.1, 0.1) N·m per axis (the MPC paper [Samal2023]; the code of [WangBarry2021]) |
| ``essential`` | 4-12 | 17 frequencies linspace(4, 12, 17); coefficients U(−0.1, 0.1) N·m (band of the consensus statement [Bhatia2018]; the generator mirrors the above) |
| ``jbme`` | 4-8 | 17 sines at 4, 4.25, …, 8 Hz, amplitude 0.2·U(0, 1) N·m, phase U(−π, π) (the code of [WangBarry2020]) |
| ``none`` | — | zero torque |
| ``recorded`` | — | a user's CSV (time s, FE N·m, RUD N·m) resampled to the control rate |
| ``narrowband-*`` | 3-6, 4-12 | narrow-band stochastic tremor (0.7 Hz wide, drifting centre; :class:`NarrowbandTremor`) |
| ``oscillator`` | 3-6 (4-12) | a Van der Pol neural oscillator driven by the limb's velocity (a limit cycle that reacts to the device; :class:`OscillatorTremor`) |

Every generator declares its content (:meth:`Tremor.content`): its ``band`` (Hz), the ``frequencies`` it drew
for the episode (multisine: its components; narrow-band: the drawn centre; oscillator: its frequency) and its
``diagnosis``, the class of :data:`DIAGNOSED_BANDS` a clinician would name (``jbme``'s 4-8 Hz lies in the
essential band). The benchmark scores the tremor band a generator declares, whatever its preset is called; a
device is configured with the declared band of the diagnosed class only.

Options beyond the papers (all presets): ``band`` (Hz, replaces the preset's and re-spaces its
frequencies), ``n_components``, ``rms`` (N·m; a number for both axes or an (FE, RUD) pair, rescaling the
drawn amplitudes), ``rud_ratio`` (RUD/FE RMS ratio, applied after ``rms``), ``am_depth`` and ``am_hz``
(slow amplitude modulation 1 + depth·sin(2π f t + φ)), ``drift_hz`` and ``drift_period`` (the modal
frequency wanders sinusoidally by ± drift_hz, about ±1.5 Hz in patients), ``spacing`` (``"random"``, the
default: the component frequencies are drawn in the band every episode, so no estimator's grid matches them;
``"grid"``: linspace(band, n) as in the papers and as before). ``n_components`` is at most
``MAX_COMPONENTS`` (200).

Sizing per hand (:data:`HAND_SIZING`, applied by :func:`make_tremor`'s ``hand``): the papers' torques above were
sized for the papers' hand (1 kg, 0.013 kg·m² about FE). On the human hand (0.45 kg, 0.003 kg·m²) the same torque
moves the wrist several times more: the essential multisine gave 7° peak-to-peak and 65 rad/s² FE acceleration,
against 0.5–5° and ≈ 13 rad/s² in patients (Rocon et al. 2004 as cited by [Kulkarni2024]). On the human hand the
generators whose torques the papers gave are therefore resized to the published kinematics (a preset is defined
by what a patient shows, not by a torque): ``essential`` and ``jbme`` coefficients a = 0.035 and 0.05 N·m,
``narrowband-essential`` RMS (0.09, 0.07) N·m (FE ≥ RUD, [Pigg2020]); the ``oscillator`` is normalised by the
human inertia, its RUD amplitude doubled (RUD is stiffer) and its frequency and amplitude drawn per episode
(sd 8 % and 20 %; a patient's tremor varies between recordings). ``parkinsonian`` and the severity ladder are
unchanged (the ladder is sized for the human hand). The paper's and TAWE hands keep the papers' values.
"""
from __future__ import annotations

import csv
import dataclasses
import pathlib
from typing import TYPE_CHECKING

import numpy as np

from . import checks
from .oscillator import PRESETS as OSCILLATOR_PRESETS, VanDerPolTremor
from .parameters import HAND_PRESETS

if TYPE_CHECKING:
    import os
    from collections.abc import Sequence
    from typing import Any

    import numpy.typing as npt

#: the clinical severity ladder of the narrow-band presets ``parkinsonian-mild`` … ``essential-severe``: ratings
#: 2, 3, 4 of the 0–4 scales, placed with [Elble2006], log10 T[cm] = 0.5 R − 2 (see :class:`NarrowbandTremor`)
SEVERITY_LEVELS = ("mild", "moderate", "severe")
SEVERITY_RATINGS = {"mild": 2.0, "moderate": 3.0, "severe": 4.0}
PRESETS = ("parkinsonian", "essential", "jbme", "none", "recorded", "oscillator", "narrowband-parkinsonian",
           "narrowband-essential", *(f"{kind}-{level}" for kind in ("parkinsonian", "essential")
                                     for level in SEVERITY_LEVELS))
#: component frequencies of the multisine presets: "random" in the band every episode (default: no estimator's
#: grid matches them), or "grid" = linspace(band, n) as in the papers
SPACINGS = ("random", "grid")
#: the tremor classes a clinician diagnoses, and the band (Hz) each is declared in: what a device may be
#: configured with (never the frequencies a generator drew)
#: per hand, the options a preset gets by default on it (module docstring, "Sizing per hand"); hands not named
#: keep the papers' values
HAND_SIZING = {"human": {
    "essential": {"scale": 0.035},
    "jbme": {"scale": 0.05},
    "narrowband-essential": {"rms": (0.09, 0.07)},
    "oscillator": {"inertia": (0.0029, 0.0021), "amplitude_gain": (1.0, 2.0), "frequency_spread": 0.08,
                   "amplitude_spread": 0.2},
}}
DIAGNOSED_BANDS = {"parkinsonian": (3.0, 6.0), "essential": (4.0, 12.0)}
#: the most sine components of a multisine tremor (a block evaluates blocks × components × 2 sines)
MAX_COMPONENTS = 200


@dataclasses.dataclass(frozen=True)
class MultisineSpec:
    """The generator of a multisine preset (``parkinsonian``, ``essential``, ``jbme``).

    :ivar band: (f_low, f_high), Hz.
    :ivar n_components: the number of sine components per axis.
    :ivar style: ``"coefficients"`` (sine and cosine coefficients U(−a, a)) or ``"amplitude-phase"``
        (amplitude a·U(0, 1), phase U(−π, π)).
    :ivar scale: a, N·m.
    :ivar diagnosis: the class of :data:`DIAGNOSED_BANDS` whose band holds the preset's.
    """
    band: tuple            # (f_low, f_high), Hz
    n_components: int
    style: str             # "coefficients": sin & cos coefficients U(-a, a); "amplitude-phase": a·U(0,1), U(-π, π)
    scale: float           # a, N·m
    diagnosis: str         # the class of DIAGNOSED_BANDS whose band holds the preset's


_MULTISINE_PRESETS = {
    "parkinsonian": MultisineSpec((3.0, 6.0), 7, "coefficients", 0.1, "parkinsonian"),
    "essential": MultisineSpec((4.0, 12.0), 17, "coefficients", 0.1, "essential"),
    "jbme": MultisineSpec((4.0, 8.0), 17, "amplitude-phase", 0.2, "essential"),
}


def _pair(value, name):
    try:
        pair = np.broadcast_to(np.asarray(value, dtype=float), (2,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be one or two non-negative finite numbers, got {value!r}") from None
    if not np.all(np.isfinite(pair)) or np.any(pair < 0):
        raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
    return pair


def _band(value, name="band"):
    try:
        band = tuple(float(f) for f in value)
    except (TypeError, ValueError):
        band = ()
    if not (len(band) == 2 and all(np.isfinite(band)) and 0.0 < band[0] < band[1]):
        raise ValueError(f"{name} must be (f_low, f_high) with 0 < f_low < f_high, finite (Hz), got {value!r}")
    return band


def diagnosed_band(diagnosis: str) -> tuple[float, float]:
    """The band (Hz) declared for a diagnosed tremor class (:data:`DIAGNOSED_BANDS`).

    :param diagnosis: ``"parkinsonian"`` or ``"essential"``.
    :returns: (f_low, f_high), Hz.
    :raises ValueError: for another class, naming the valid ones.
    """
    if diagnosis not in DIAGNOSED_BANDS:
        raise ValueError(f"unknown tremor class (diagnosis) {diagnosis!r}; valid: {', '.join(DIAGNOSED_BANDS)}")
    return DIAGNOSED_BANDS[diagnosis]


class Tremor:
    """Base class. ``start(rng, n_steps, dt)`` begins an episode, ``block(start, stop)`` gives torques (stop − start, 2)
    at t = k·dt; ``reset(rng, n_steps, dt)`` returns the whole episode (n_steps + 1, 2) as ``torque``.

    A subclass implements ``start`` and ``block`` (or, as before, only ``reset``: its array is then sliced).

    Every generator declares its content (:meth:`content`): ``band``, the band (Hz) its torque lies in (None:
    unknown); ``frequencies``, the frequencies (Hz) it drew for the episode (after ``start``/``reset``; None
    where it draws none); ``diagnosis``, the tremor class a clinician would diagnose (a key of
    :data:`DIAGNOSED_BANDS`, None: unknown). Metrics may read all of it; a device only the diagnosis."""

    name = "base"
    band = None
    frequencies = None
    diagnosis = None

    def content(self) -> dict[str, Any]:
        """What this generator's torque holds: ``name``, ``diagnosis``, ``band`` (Hz) and ``frequencies`` (Hz,
        those drawn for the current episode; None where the generator draws none), as plain values.

        :returns: a dict of ``name``, ``diagnosis``, ``band`` and ``frequencies``.
        """
        band = None if self.band is None else [float(f) for f in self.band]
        drawn = None if self.frequencies is None else [float(f) for f in np.atleast_1d(self.frequencies)]
        return {"name": self.name, "diagnosis": self.diagnosis, "band": band, "frequencies": drawn}

    def __init__(self) -> None:
        self.torque = np.zeros((1, 2))
        self._whole = None

    def start(self, rng: np.random.Generator, n_steps: int, dt: float) -> None:
        """Begin an episode: draw its random parts.

        The base class computes a whole-episode generator's :meth:`reset` array here, which :meth:`block`
        then slices.

        :param rng: the episode's random generator.
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s (sample k is at t = k·dt).
        """
        self.n_steps, self.dt = int(n_steps), float(dt)
        self._whole = None
        if type(self).reset is not Tremor.reset:           # a generator written against the whole-episode API
            self._whole = np.asarray(self.reset(rng, n_steps, dt), float)

    def block(self, start: int, stop: int) -> np.ndarray:
        """The torques at samples start..stop−1 of the episode begun by :meth:`start`.

        :param start: the first sample.
        :param stop: one past the last sample.
        :returns: (stop − start, 2) torques (FE, RUD), N·m (zeros in the base class).
        """
        if self._whole is not None:
            return self._whole[start:stop]
        return np.zeros((stop - start, 2))

    def reset(self, rng: np.random.Generator, n_steps: int, dt: float) -> np.ndarray:
        """:meth:`start` and :meth:`block` for the whole episode at once; also kept as :attr:`torque`.

        :param rng: the episode's random generator.
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s.
        :returns: (n_steps + 1, 2) torques (FE, RUD), N·m, at t = 0, dt, …, n_steps·dt.
        """
        self.start(rng, n_steps, dt)
        self.torque = self.block(0, n_steps + 1)
        return self.torque


class NoTremor(Tremor):
    """Zero torque (preset ``none``).

    :param kwargs: none accepted (the keyword exists so that a misplaced option is reported).
    :raises ValueError: for any option.
    """

    name = "none"

    def __init__(self, **kwargs: Any) -> None:
        if kwargs:
            raise ValueError(f"tremor 'none' takes no options, got {sorted(kwargs)}")
        super().__init__()


class MultisineTremor(Tremor):
    """Sum of sines on each axis, drawn anew at every reset from the episode's random generator.

    The presets' generators and the options beyond the papers are in the module docstring.

    :param preset: ``"parkinsonian"``, ``"essential"`` or ``"jbme"``.
    :param band: (f_low, f_high), Hz, replacing the preset's (None: the preset's).
    :param n_components: the number of sines per axis, at most :data:`MAX_COMPONENTS` (None: the preset's).
    :param rms: the stationary RMS torque, N·m, one number or an (FE, RUD) pair (None: as drawn).
    :param rud_ratio: the RUD/FE RMS ratio, applied after ``rms`` (None: as drawn).
    :param am_depth: depth of the slow amplitude modulation 1 + depth·sin(2π am_hz t + φ), in [0, 1).
    :param am_hz: its frequency, Hz.
    :param drift_hz: amplitude of the sinusoidal drift of every frequency, Hz, below the band's f_low.
    :param drift_period: period of that drift, s.
    :param spacing: ``"random"`` (frequencies drawn in the band every episode) or ``"grid"`` (linspace).
    :param scale: the coefficients' scale a, N·m, replacing the preset's (None: the preset's).
    :raises ValueError: for an invalid band, spacing or option value.
    """

    def __init__(self, preset: str, band: Sequence[float] | None = None, n_components: int | None = None,
                 rms: float | Sequence[float] | None = None, rud_ratio: float | None = None, am_depth: float = 0.0,
                 am_hz: float = 0.2, drift_hz: float = 0.0, drift_period: float = 10.0,
                 spacing: str = "random", scale: float | None = None) -> None:
        super().__init__()
        spec = _MULTISINE_PRESETS[preset]
        if spacing not in SPACINGS:
            raise ValueError(f"spacing must be one of {', '.join(SPACINGS)}, got {spacing!r}")
        self.spacing = spacing
        self.name = preset
        self.diagnosis = spec.diagnosis
        self.band = _band(band if band is not None else spec.band)
        self.n_components = checks.integer(
            "tremor option n_components", n_components if n_components is not None else spec.n_components, low=1,
            high=MAX_COMPONENTS)
        self.style = spec.style
        self.scale = spec.scale if scale is None else checks.number("scale", scale, low=0.0, low_open=True,
                                                                        unit="N·m")
        self.rms = None if rms is None else _pair(rms, "rms")
        self.rud_ratio = None if rud_ratio is None else checks.number("rud_ratio", rud_ratio, low=0.0)
        self.am_depth = checks.number("am_depth", am_depth, 0.0, 1.0, high_open=True)
        self.am_hz = checks.number("am_hz", am_hz, low=0.0, low_open=True, unit="Hz")
        self.drift_hz = checks.number("drift_hz", drift_hz, 0.0, self.band[0], high_open=True,
                                          unit="Hz, below the band's f_low")
        self.drift_period = checks.number("drift_period", drift_period, low=0.0, low_open=True, unit="s")
        self.frequencies = np.linspace(*self.band, self.n_components)

    def _draw(self, rng):
        """Amplitudes (n, 2) and phases (n, 2) of a·sin(2π f t + φ)."""
        shape = (self.n_components, 2)
        if self.style == "coefficients":
            sin_c = rng.uniform(-self.scale, self.scale, shape)
            cos_c = rng.uniform(-self.scale, self.scale, shape)
            return np.hypot(sin_c, cos_c), np.arctan2(cos_c, sin_c)
        return self.scale * rng.uniform(0.0, 1.0, shape), rng.uniform(-np.pi, np.pi, shape)

    def start(self, rng: np.random.Generator, n_steps: int, dt: float) -> None:
        """Draw the episode's amplitudes, phases and (``spacing="random"``) frequencies.

        :param rng: the episode's random generator.
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s.
        """
        self.n_steps, self.dt = int(n_steps), float(dt)
        amplitude, phase = self._draw(rng)
        stationary_rms = np.sqrt(0.5 * (amplitude**2).sum(axis=0))
        gain = np.ones(2)
        if self.rms is not None:
            gain = self.rms / np.maximum(stationary_rms, 1e-300)
        if self.rud_ratio is not None:
            gain[1] = self.rud_ratio * gain[0] * stationary_rms[0] / max(stationary_rms[1], 1e-300)
        self._amplitude, self._phase = amplitude * gain, phase
        self._psi = rng.uniform(-np.pi, np.pi)
        self._am_phase = rng.uniform(-np.pi, np.pi, 2) if self.am_depth > 0 else None
        if self.spacing == "random":        # off any estimator's grid: drawn in the band every episode
            self.frequencies = np.sort(rng.uniform(*self.band, self.n_components))

    def block(self, start: int, stop: int) -> np.ndarray:
        """The closed-form torques at samples start..stop−1 (any order, any block size).

        :param start: the first sample.
        :param stop: one past the last sample.
        :returns: (stop − start, 2) torques (FE, RUD), N·m.
        """
        t = np.arange(start, stop) * self.dt
        # instantaneous frequency f_k + δ(t), δ = drift_hz·sin(2π t / T + ψ): phase = 2π(f_k t + ∫δ)
        psi = self._psi
        drift_phase = np.zeros_like(t)
        if self.drift_hz > 0:
            omega = 2 * np.pi / self.drift_period
            drift_phase = (self.drift_hz / omega) * (np.cos(psi) - np.cos(omega * t + psi))
        arg = 2 * np.pi * (np.outer(t, self.frequencies) + drift_phase[:, None])      # (n, n_comp)
        torque = (np.sin(arg[:, :, None] + self._phase[None, :, :]) * self._amplitude[None, :, :]).sum(axis=1)
        if self._am_phase is not None:
            torque *= 1.0 + self.am_depth * np.sin(2 * np.pi * self.am_hz * t[:, None] + self._am_phase[None, :])
        return torque


class RecordedTremor(Tremor):
    """Replays a CSV of (time s, FE torque N·m, RUD torque N·m), linearly resampled to the control rate.

    Episodes longer than the recording wrap around to its start (a recording is a sample of a stationary
    tremor; the period is its duration plus one sample interval). ``rms`` rescales each axis as for the synthetic presets.

    :param path: the CSV file; ``#`` lines and a header line are skipped.
    :param rms: the RMS torque, N·m, one number or an (FE, RUD) pair (None: the recording's).
    :param band: the band (Hz) the recording's tremor lies in, as its metadata gives it (None: unknown).
    :param diagnosis: its diagnosed class, a key of :data:`DIAGNOSED_BANDS` (None: unknown).
    :raises ValueError: without a path, for an unknown diagnosis, an invalid band or ``rms``, or a file that is
        not at least two numeric rows of strictly increasing, finite times and torques.
    """

    name = "recorded"

    def __init__(self, path: str | os.PathLike[str] | None = None, rms: float | Sequence[float] | None = None,
                 band: Sequence[float] | None = None, diagnosis: str | None = None) -> None:
        super().__init__()
        if diagnosis is not None:
            diagnosed_band(diagnosis)                 # a ValueError naming the valid classes
        #: the recording's diagnosed class, as its file's metadata gives it (None: not known)
        self.diagnosis = diagnosis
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
        self.band = None if band is None else _band(band)
        # the recording repeats with period = its duration plus one sample interval
        self._period = self.times[-1] + float(np.median(np.diff(self.times)))

    def start(self, rng: np.random.Generator, n_steps: int, dt: float) -> None:
        """Begin an episode (nothing is drawn: the recording replays from its start).

        :param rng: the episode's random generator (unused).
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s.
        """
        self.n_steps, self.dt = int(n_steps), float(dt)

    def block(self, start: int, stop: int) -> np.ndarray:
        """The recording, linearly interpolated at samples start..stop−1 (wrapping around past its end).

        :param start: the first sample.
        :param stop: one past the last sample.
        :returns: (stop − start, 2) torques (FE, RUD), N·m.
        """
        t = np.arange(start, stop) * self.dt
        torque = np.stack([np.interp(t, self.times, self.values[:, j], period=self._period) for j in range(2)],
                          axis=1)
        if self.rms is not None:
            torque *= self.rms / np.maximum(np.sqrt((self.values**2).mean(axis=0)), 1e-300)
        return torque


class NarrowbandTremor(Tremor):
    """A narrow-band stochastic tremor: per axis x(t) = Re[z(t) e^{iφ(t)}], with z a complex envelope: white
    noise through two cascaded first-order low-passes of rate γ (power ∝ 1/(1 + (Δω/γ)²)², a line of full
    width at half power ``bandwidth`` Hz around the carrier, γ = π·bandwidth/0.6436) and φ̇ = 2π f(t), the carrier frequency f(t) = f_c + δ(t) drifting as
    an OU process (sd ``drift_hz``, correlation time ``drift_time``) and clipped to the band. The centre f_c is
    drawn uniformly in the ``centre_range`` every episode; ``rms`` (N·m, a number or (FE, RUD)) sets the
    stationary RMS. Equivalent to a lightly damped second-order resonance driven by white noise (ζ ≈
    bandwidth / (2 f_c)), with no fixed frequencies for an estimator to lock onto.

    Presets: ``narrowband-parkinsonian`` band 3–6 Hz, centre U(4, 5.5) Hz, ``narrowband-essential`` band
    4–12 Hz, centre U(6, 10) Hz; both bandwidth 0.7 Hz (0.5–1 Hz in recordings of patients' tremor), drift
    sd 0.3 Hz over 4 s, rms 0.15 / 0.24 N·m per axis (the multisine presets' scale). Generated in chunks
    of 4096 samples in order, so that values do not depend on how they are requested.

    The severity ladder ``parkinsonian-mild|moderate|severe`` (band 3–7 Hz, centre U(4, 6) Hz) and
    ``essential-mild|moderate|severe`` (band 4–12 Hz, centre U(5, 10) Hz) sets the command RMS so that the
    human-hand person (``WristSuppress-v1``) holding still shows the tremor of the clinical ratings 2, 3, 4
    ([Elble2006]: T = 10^(0.5 R − 2) cm, taken as the peak displacement 0.1 m from the wrist, so the FE
    angle RMS in 3–12 Hz is T/(√2 · 0.1 m): 0.41°, 1.3°, 4.1°), each axis with the same command; the person's
    stiffer RUD then moves 0.6–0.7 of FE (FE ≥ RUD, as in essential tremor).

    :param preset: a key of :attr:`PRESETS` (``narrowband-*`` or a severity level).
    :param band: the band (Hz) the carrier is clipped to (None: the preset's).
    :param centre_range: (low, high), Hz, inside the band, the range the centre is drawn in (None: the
        preset's).
    :param bandwidth: full width at half power of the line, Hz.
    :param drift_hz: standard deviation of the carrier's drift, Hz.
    :param drift_time: correlation time of the drift, s.
    :param rms: the stationary RMS torque, N·m, one number or an (FE, RUD) pair (None: the preset's).
    :raises ValueError: for an invalid band, a centre range outside it, or an invalid option value.
    """

    CHUNK = 4096
    PRESETS = {
        "narrowband-parkinsonian": {"band": (3.0, 6.0), "centre_range": (4.0, 5.5), "rms": 0.15},
        "narrowband-essential": {"band": (4.0, 12.0), "centre_range": (6.0, 10.0), "rms": 0.24},
        **{f"{kind}-{level}": {"band": band, "centre_range": centre, "rms": rms}
           for kind, band, centre, ladder in (("parkinsonian", (3.0, 7.0), (4.0, 6.0), (0.075, 0.24, 0.75)),
                                              ("essential", (4.0, 12.0), (5.0, 10.0), (0.11, 0.36, 1.1)))
           for level, rms in zip(SEVERITY_LEVELS, ladder)},
    }

    def __init__(self, preset: str = "narrowband-parkinsonian", band: Sequence[float] | None = None,
                 centre_range: Sequence[float] | None = None, bandwidth: float = 0.7, drift_hz: float = 0.3,
                 drift_time: float = 4.0, rms: float | Sequence[float] | None = None) -> None:
        super().__init__()
        spec = self.PRESETS[preset]
        self.name = preset
        self.diagnosis = preset.removeprefix("narrowband-")
        self.band = _band(band if band is not None else spec["band"])
        try:
            centre = tuple(float(v) for v in (centre_range if centre_range is not None else spec["centre_range"]))
        except (TypeError, ValueError):
            centre = ()
        if not (len(centre) == 2 and self.band[0] <= centre[0] <= centre[1] <= self.band[1]):
            given = (f"{centre_range!r}" if centre_range is not None
                     else f"the preset's {tuple(spec['centre_range'])} (give centre_range with the band)")
            raise ValueError(f"centre_range must be (low, high) Hz inside the band {self.band}, got {given}")
        self.centre_range = centre
        self.bandwidth = checks.number("bandwidth", bandwidth, low=0.0, low_open=True, unit="Hz")
        self.drift_hz = checks.number("drift_hz", drift_hz, low=0.0, unit="Hz")
        self.drift_time = checks.number("drift_time", drift_time, low=0.0, low_open=True, unit="s")
        self.rms = _pair(spec["rms"] if rms is None else rms, "rms")

    def start(self, rng: np.random.Generator, n_steps: int, dt: float) -> None:
        """Draw the episode's centre frequency and phases; the noise is drawn from ``rng`` chunk by chunk.

        :param rng: the episode's random generator, kept for the later chunks.
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s.
        """
        self.n_steps, self.dt = int(n_steps), float(dt)
        self._whole = None
        self.rng = rng
        self.centre = float(rng.uniform(*self.centre_range))
        self.frequencies = (self.centre,)          # the carrier's centre drawn for the episode (it drifts about it)
        self._z = np.zeros(2, complex)     # the envelope's two stages start at rest (fills in within ~1 s)
        self._w = np.zeros(2, complex)
        self._phase = rng.uniform(-np.pi, np.pi, 2)
        self._drift = self.drift_hz * rng.standard_normal()
        self._chunks, self._chunk_start = [], 0
        self._generated = 0

    def _generate_chunk(self):
        from scipy.signal import lfilter
        n, dt = self.CHUNK, self.dt
        rng = self.rng
        # two cascaded complex OU stages: power ∝ 1/(1 + (Δω/γ)²)², half power at Δω = 0.6436 γ
        gamma = 2 * np.pi * self.bandwidth / (2 * 0.6436)
        a = np.exp(-gamma * dt)
        scale = np.sqrt((1 - a * a) ** 3 / (1 + a * a))                     # unit stationary E|z|²
        noise = (rng.standard_normal((n, 2)) + 1j * rng.standard_normal((n, 2))) * scale / np.sqrt(2)
        w, _ = lfilter([1.0], [1.0, -a], noise, axis=0, zi=(a * self._w)[None, :])     # continues the last chunk
        z, _ = lfilter([1.0], [1.0, -a], w, axis=0, zi=(a * self._z)[None, :])
        self._w, self._z = w[-1], z[-1]
        if self.drift_hz > 0:
            ad = np.exp(-dt / self.drift_time)
            dn = rng.standard_normal(n) * self.drift_hz * np.sqrt(1 - ad * ad)
            drift, _ = lfilter([1.0], [1.0, -ad], dn, zi=[ad * self._drift])
            self._drift = drift[-1]
        else:
            drift = np.zeros(n)
        frequency = np.clip(self.centre + drift, self.band[0], self.band[1])
        phase = self._phase[None, :] + 2 * np.pi * np.cumsum(frequency)[:, None] * dt
        self._phase = phase[-1] % (2 * np.pi)
        torque = np.sqrt(2.0) * self.rms * np.real(z * np.exp(1j * phase))
        self._chunks.append(torque)
        self._generated += n

    def block(self, start: int, stop: int) -> np.ndarray:
        """The torques at samples start..stop−1, generating chunks up to ``stop``.

        :param start: the first sample, not before the start of the oldest chunk kept (blocks in order).
        :param stop: one past the last sample.
        :returns: (stop − start, 2) torques (FE, RUD), N·m.
        :raises ValueError: for a block that starts before what was dropped (requested out of order).
        """
        if start < self._chunk_start:
            raise ValueError(f"narrow-band tremor blocks must be requested in order (start {start} < "
                             f"{self._chunk_start}); reset the episode to start again")
        while self._generated < stop:
            self._generate_chunk()
        while len(self._chunks) > 1 and self._chunk_start + self.CHUNK <= start:   # drop what is behind
            self._chunks.pop(0)
            self._chunk_start += self.CHUNK
        data = np.concatenate(self._chunks) if len(self._chunks) > 1 else self._chunks[0]
        return data[start - self._chunk_start:stop - self._chunk_start]


class OscillatorTremor(Tremor):
    """A limit-cycle tremor (``tremor="oscillator"``): the Van der Pol neural oscillator of
    :mod:`wrist_gym.oscillator`, coupled to the limb's velocity, so that the device's action feeds back into
    it (it can be quenched, unlike an additive torque). Stateful: the env calls ``step(dt, q, q̇)`` every
    control step with the true limb state (the person's own proprioception), instead of reading blocks.

    ``tremor_kwargs``: ``preset`` (``parkinsonian`` 5 Hz, default; ``essential`` 8 Hz), the oscillator's
    options (``frequency``, ``amplitude``, ``mu``, ``feedback``, ``inertia``) and three of its own:
    ``amplitude_gain`` (a factor on the amplitude, a number or an (FE, RUD) pair), ``frequency_spread`` and
    ``amplitude_spread`` (the relative sd of a per-episode draw of the frequency, and of each axis' amplitude,
    from the episode's generator, around the nominal values; 0: the nominal oscillator every episode).

    :param preset: ``"parkinsonian"`` or ``"essential"`` (:data:`wrist_gym.oscillator.PRESETS`).
    :param amplitude_gain: a factor on the preset's (or given) amplitude, a number or an (FE, RUD) pair.
    :param frequency_spread: relative sd of the episode's frequency, in [0, 0.3].
    :param amplitude_spread: relative sd of the episode's amplitude per axis, in [0, 0.5].
    :param options: the oscillator's options, replacing the preset's.
    :raises ValueError: for an unknown preset or option, or an invalid option value.
    """

    name = "oscillator"
    stateful = True

    def __init__(self, preset: str = "parkinsonian", amplitude_gain: float | Sequence[float] = 1.0,
                 frequency_spread: float = 0.0, amplitude_spread: float = 0.0,
                 **options: dict[str, Any] | None) -> None:
        super().__init__()
        if preset not in OSCILLATOR_PRESETS:
            raise ValueError(f"unknown oscillator preset {preset!r}; valid: {', '.join(OSCILLATOR_PRESETS)}")
        import inspect
        valid = set(inspect.signature(VanDerPolTremor).parameters) - {"band"}
        unknown = sorted(set(options) - valid)
        if unknown:
            raise ValueError(f"unknown oscillator option(s) {unknown}; valid: preset, amplitude_gain, "
                             f"amplitude_spread, frequency_spread, {', '.join(sorted(valid))}")
        self.preset = preset
        self.frequency_spread = checks.number("frequency_spread", frequency_spread, 0.0, 0.3)
        self.amplitude_spread = checks.number("amplitude_spread", amplitude_spread, 0.0, 0.5)
        gain = _pair(amplitude_gain, "amplitude_gain")
        if np.any(gain <= 0):
            raise ValueError(f"amplitude_gain must be positive, a number or an (FE, RUD) pair, got {amplitude_gain!r}")
        nominal = dict(OSCILLATOR_PRESETS[preset], **options)
        nominal["amplitude"] = np.broadcast_to(np.asarray(nominal["amplitude"], float), (2,)) * gain
        self._nominal = nominal
        self.oscillator = VanDerPolTremor(**nominal)
        self.band = tuple(self.oscillator.band)
        self.diagnosis = preset
        self.frequencies = (self.oscillator.frequency,)     # its own frequency (the limit cycle's, near it)

    def start(self, rng: np.random.Generator, n_steps: int, dt: float) -> None:
        """Begin an episode: with a spread, the episode's frequency and amplitudes drawn from ``rng``; then the
        oscillator's initial state from ``rng``.

        :param rng: the episode's random generator.
        :param n_steps: the episode's length in control steps.
        :param dt: the control period, s.
        """
        self.n_steps, self.dt = int(n_steps), float(dt)
        self._whole = None
        if self.frequency_spread > 0 or self.amplitude_spread > 0:
            lo, hi = self.band
            f = float(np.clip(self._nominal["frequency"] * (1 + self.frequency_spread * rng.standard_normal()),
                              lo * 1.05, hi * 0.95))
            amplitude = self._nominal["amplitude"] * np.exp(self.amplitude_spread * rng.standard_normal(2)
                                                            - 0.5 * self.amplitude_spread ** 2)
            self.oscillator = VanDerPolTremor(**{**self._nominal, "frequency": f, "amplitude": amplitude,
                                                 "band": self.band})
            self.frequencies = (f,)
        self.oscillator.reset(rng)

    def step(self, dt: float, q: npt.ArrayLike, dq: npt.ArrayLike) -> np.ndarray:
        """Advance the oscillator by ``dt`` with the limb's true state held.

        :param dt: the step, s.
        :param q: the limb's angles (2,), rad.
        :param dq: its velocities (2,), rad/s.
        :returns: the tremor torque (2,), N·m, for the next step.
        :raises ValueError: for a non-positive ``dt`` or non-finite ``q``, ``dq``.
        """
        return self.oscillator.step(dt, q, dq)


def make_tremor(name: str = "parkinsonian", hand: str = "paper", **kwargs: Any) -> Tremor:
    """A tremor generator by preset name; kwargs as in the module docstring.

    :param name: a preset of :data:`PRESETS`.
    :param hand: the hand the tremor acts on, one of :data:`wrist_gym.parameters.HAND_PRESETS`: its sizing
        (:data:`HAND_SIZING`) gives the preset's defaults, which ``kwargs`` override.
    :param kwargs: the generator's options (``band``, ``rms``, ...; ``path`` for ``recorded``).
    :returns: a new generator; call its ``start`` (or ``reset``) for each episode.
    :raises ValueError: for an unknown preset, hand or option (naming the valid ones), or an invalid value.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown tremor {name!r}; valid tremors: {', '.join(PRESETS)}")
    if hand not in HAND_PRESETS:
        raise ValueError(f"unknown hand {hand!r} for the tremor's sizing; valid: {', '.join(HAND_PRESETS)}")
    kwargs = {**HAND_SIZING.get(hand, {}).get(name, {}), **kwargs}
    if name == "none":
        return NoTremor(**kwargs)
    if name == "oscillator":
        return OscillatorTremor(**kwargs)
    if name in NarrowbandTremor.PRESETS:
        import inspect
        valid = set(inspect.signature(NarrowbandTremor).parameters) - {"preset"}
        unknown = sorted(set(kwargs) - valid)
        if unknown:
            raise ValueError(f"unknown tremor option(s) {unknown}; valid: {', '.join(sorted(valid))}")
        return NarrowbandTremor(name, **kwargs)
    if name == "recorded":
        return RecordedTremor(**kwargs)
    import inspect
    valid = set(inspect.signature(MultisineTremor).parameters) - {"preset"}
    unknown = sorted(set(kwargs) - valid)
    if unknown:
        raise ValueError(f"unknown tremor option(s) {unknown}; valid: {', '.join(sorted(valid))}")
    return MultisineTremor(name, **kwargs)
