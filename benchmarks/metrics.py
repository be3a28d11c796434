"""Per-episode metrics, computed from the logged trajectory (definitions also in the README).

* tremor-band power: each wrist angle after the first second, high-passed above 2 Hz (4th-order Butterworth,
  zero phase: the voluntary motion's leakage would otherwise dominate a tracking task), Welch PSD (Hann, 2 s
  segments), integrated over the scenario's tremor band (3-6 Hz Parkinsonian, 4-12 Hz essential; 3-12 Hz without tremor), summed
  over FE and RUD (rad²). Its reduction against the no-control run of the same scenario and seed is
  10·log10(P_none / P) dB and 100·(1 − P / P_none) %.
* voluntary tracking: the error q − ρ low-passed below 2 Hz (4th-order Butterworth, zero phase), RMSE and max
  over both axes after the first second, in degrees.
* control: RMS of the applied action over both axes and its total variation Σ|Δu| (N·m).
* violations: steps where the controller's action fell outside the input box (the env clipped it), and the
  fraction of steps with the state outside the ROM or the velocity limit.
* compute: controller time per step, mean and p99 (s); real-time factor = simulated time / wall time.

The statistics every table reports live here too, one function each: :func:`sample_sd` (ddof = 1),
:func:`t_interval` (Student's t), :func:`paired_difference` (two methods on the same scenario and seed) and
:func:`capped_reduction_db` (an episode's part of the suite score, within the caps :data:`SUITE_CAPS`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import butter, filtfilt, welch
from scipy.stats import t as student_t
from scipy.stats import wilcoxon

from wrist_gym.tremor import Tremor, make_tremor

if TYPE_CHECKING:
    from collections.abc import Hashable, Iterable, Mapping, Sequence

FS_DEFAULT = 500.0
VOLUNTARY_HZ = 2.0


#: the band (Hz) scored where a generator declares none (no tremor)
NO_TREMOR_BAND = (3.0, 12.0)


def tremor_band(tremor: str | Tremor, band: Sequence[float] | None = None) -> tuple[float, float]:
    """The band (Hz) the tremor-band power integrates: what the generator declares it holds.

    :param tremor: the episode's generator (:class:`wrist_gym.tremor.Tremor`, e.g. ``env.unwrapped.tremor``),
        whose ``band`` is read; or a preset name, read from the generator that name builds with its defaults.
    :param band: a band (Hz) to use instead (a scenario's declared content), ignored without tremor.
    :returns: (f_low, f_high); :data:`NO_TREMOR_BAND` for a generator that declares none.
    """
    if isinstance(tremor, str):
        tremor = make_tremor(tremor) if tremor != "none" else None
    if tremor is None or tremor.name == "none":
        return NO_TREMOR_BAND
    chosen = tremor.band if band is None else band
    return NO_TREMOR_BAND if chosen is None else (float(chosen[0]), float(chosen[1]))


def tremor_signal(angles: np.ndarray, fs: float) -> np.ndarray:
    """Exactly the signal the tremor-band power is measured on: the angles after the first second (half of an
    episode shorter than 2 s), high-passed above 2 Hz. Its Welch PSD (:func:`psd`) is what the figures show.

    :param angles: the logged wrist angles (steps, 2), rad.
    :param fs: the sampling (control) rate, Hz.
    :returns: the high-passed angles after the skipped start, rad.
    """
    skip = min(int(fs), len(angles) // 2)
    return high_pass(np.asarray(angles)[skip:], fs)


def high_pass(signal: np.ndarray, fs: float, cutoff: float = VOLUNTARY_HZ) -> np.ndarray:
    """4th-order Butterworth high-pass, zero phase (what is above the voluntary band).

    A signal of 30 samples or fewer is only made zero-mean (too short for ``filtfilt``).

    :param signal: samples along axis 0.
    :param fs: the sampling rate, Hz.
    :param cutoff: the cut-off, Hz.
    :returns: the filtered signal, the same shape.
    """
    b, a = butter(4, cutoff / (fs / 2), btype="high")
    return filtfilt(b, a, signal, axis=0) if len(signal) > 30 else signal - signal.mean(axis=0)


def psd(signal: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD (Hann, 2 s segments) of each column.

    :param signal: samples along axis 0 (segments shorten to the signal where it is under 2 s).
    :param fs: the sampling rate, Hz.
    :returns: (frequencies Hz, PSD per column, signal units²/Hz).
    """
    return welch(signal, fs=fs, nperseg=min(len(signal), int(2 * fs)), axis=0)


def band_power(signal: np.ndarray, fs: float, band: Sequence[float]) -> float:
    """Power of the high-passed signal inside the band, summed over columns (signal units²).

    :param signal: samples along axis 0 (high-passed here, above 2 Hz).
    :param fs: the sampling rate, Hz.
    :param band: (f_low, f_high), Hz, both edges included.
    :returns: the PSD integrated over the band (rectangle rule).
    """
    f, p = psd(high_pass(signal, fs), fs)
    inside = (f >= band[0]) & (f <= band[1])
    return float(p[inside].sum() * (f[1] - f[0]))           # rectangle rule: also right for one bin


def episode_metrics(log: dict, fs: float, tremor: str | Tremor, band: Sequence[float] | None = None) -> dict:
    """Metrics of one episode; an episode that ended early is measured on what it has (after half of it if
    it is shorter than 2 s).

    Definitions in the module docstring.

    :param log: the episode's log: ``angles``, ``reference`` (the voluntary motion ρ), ``action`` (what the
        controller asked), ``applied`` (what the env applied) and ``limit_violation`` (per step).
    :param fs: the control rate, Hz.
    :param tremor: the episode's tremor generator, or its preset name (:func:`tremor_band`).
    :param band: the tremor band (Hz) to score instead of the generator's declared one.
    :returns: a dict of ``tremor_band_power`` (rad²), ``tracking_rmse_deg``, ``tracking_max_deg``,
        ``control_rms`` and ``control_total_variation`` (N·m), ``input_violations`` (steps) and
        ``state_violation_fraction``.
    """
    skip = min(int(fs), len(log["angles"]) // 2)
    q, rho = log["angles"][skip:], log["reference"][skip:]
    action, applied = log["action"], log["applied"]
    error = q - rho
    b, a = butter(4, VOLUNTARY_HZ / (fs / 2))
    voluntary = filtfilt(b, a, error, axis=0) if len(error) > 30 else error
    du = np.diff(applied, axis=0)
    return {
        "tremor_band_power": band_power(q, fs, tremor_band(tremor, band)),
        "tracking_rmse_deg": float(np.degrees(np.sqrt((voluntary**2).mean()))),
        "tracking_max_deg": float(np.degrees(np.abs(voluntary).max())),
        "control_rms": float(np.sqrt((applied**2).mean())),
        "control_total_variation": float(np.abs(du).sum()),
        "input_violations": int(np.any(np.abs(action - applied) > 1e-12, axis=1).sum()),
        "state_violation_fraction": float(np.mean(log["limit_violation"])),
    }


# --- the suppress task: the cost to the person -------------------------------------------------------------
LAG_WINDOW_S = 0.3          # lags searched in ±0.3 s
MIN_VOLUNTARY_DEG = 0.5     # below this much intended motion (std, deg) a lag is undefined (hold)


def low_pass(signal: np.ndarray, fs: float, cutoff: float = VOLUNTARY_HZ) -> np.ndarray:
    """4th-order Butterworth low-pass, zero phase (the voluntary band).

    A signal of 30 samples or fewer is returned unfiltered (too short for ``filtfilt``).

    :param signal: samples along axis 0.
    :param fs: the sampling rate, Hz.
    :param cutoff: the cut-off, Hz.
    :returns: the filtered signal, the same shape.
    """
    b, a = butter(4, cutoff / (fs / 2))
    return filtfilt(b, a, signal, axis=0) if len(signal) > 30 else signal


def voluntary_lag_ms(motion: np.ndarray, intended: np.ndarray, fs: float,
                     window_s: float = LAG_WINDOW_S) -> float | None:
    """Lag (ms, > 0: the motion is late) maximising the cross-correlation of two low-passed motions, summed
    over axes; None when the intended motion is too small to define one (a hold).

    :param motion: the (low-passed) motion, (steps, axes), rad.
    :param intended: the (low-passed) intended motion, the same shape, rad.
    :param fs: the sampling rate, Hz.
    :param window_s: the largest lag searched either way, s (at most a quarter of the signal).
    :returns: the lag in ms, or None when no axis of ``intended`` varies by :data:`MIN_VOLUNTARY_DEG` (std).
    """
    x = motion - motion.mean(axis=0)
    y = intended - intended.mean(axis=0)
    if np.degrees(y.std(axis=0)).max() < MIN_VOLUNTARY_DEG:
        return None
    n = len(x)
    max_lag = min(int(window_s * fs), n // 4)
    lags = np.arange(-max_lag, max_lag + 1)
    def score(lag):                      # correlation coefficient over the overlapping part
        a, b = x[max(lag, 0):n + min(lag, 0)], y[max(-lag, 0):n - max(lag, 0)]
        a, b = a - a.mean(axis=0), b - b.mean(axis=0)
        return float((a * b).sum() / max(np.sqrt((a * a).sum() * (b * b).sum()), 1e-300))

    scores = [score(lag) for lag in lags]
    return float(1e3 * lags[int(np.argmax(scores))] / fs)


def suppress_metrics(log: dict, fs: float, tremor: str | Tremor, no_device: dict | None = None,
                     intent: dict | None = None, band: Sequence[float] | None = None) -> dict:
    """The cost to the person of one suppress-task episode (definitions in the README).

    ``log`` holds angles, velocities, the device's wrist-equivalent torque (``wrist_torque``) and the person's
    muscle torque (``muscle``); ``no_device`` is the same person and seed without the device, ``intent`` the
    same person without tremor and without the device (their own voluntary motion). All after the first second.

    :param log: the episode's log: ``angles``, ``velocities``, ``wrist_torque`` and ``muscle``.
    :param fs: the control rate, Hz.
    :param tremor: the episode's tremor generator, or its preset name (:func:`tremor_band`).
    :param no_device: the log of the same person and seed without the device (None: no ``extra_effort_nm``).
    :param intent: the log of the same person without tremor and without the device (None: no distortion
        metrics).
    :param band: the tremor band (Hz) to score instead of the generator's declared one.
    :returns: a dict of ``tremor_band_power`` (rad²), ``resistance_nm``, ``muscle_rms_nm``, ``extra_effort_nm``
        (N·m), ``distortion_rmse_deg``, ``distortion_lag_ms`` and ``velocity_error_dps``; a metric whose
        comparison run is missing is None.
    """
    skip = min(int(fs), len(log["angles"]) // 2)
    q = log["angles"][skip:]
    metrics = {"tremor_band_power": band_power(q, fs, tremor_band(tremor, band))}
    torque = log["wrist_torque"][skip:]
    metrics["resistance_nm"] = float(np.sqrt((low_pass(torque, fs) ** 2).mean()))
    muscle_rms = float(np.sqrt((log["muscle"][skip:] ** 2).mean()))
    metrics["muscle_rms_nm"] = muscle_rms
    metrics["extra_effort_nm"] = None
    metrics["distortion_rmse_deg"] = metrics["distortion_lag_ms"] = metrics["velocity_error_dps"] = None
    if no_device is not None:
        n = min(len(log["muscle"]), len(no_device["muscle"]))
        metrics["extra_effort_nm"] = muscle_rms - float(np.sqrt((no_device["muscle"][skip:n] ** 2).mean()))
    if intent is not None:
        n = min(len(log["angles"]), len(intent["angles"]))
        mine, theirs = low_pass(log["angles"][skip:n], fs), low_pass(intent["angles"][skip:n], fs)
        metrics["distortion_rmse_deg"] = float(np.degrees(np.sqrt(((mine - theirs) ** 2).mean())))
        metrics["distortion_lag_ms"] = voluntary_lag_ms(mine, theirs, fs)
        rate = low_pass(log["velocities"][skip:n], fs) - low_pass(intent["velocities"][skip:n], fs)
        metrics["velocity_error_dps"] = float(np.degrees(np.sqrt((rate ** 2).mean())))
    return metrics


# --- the caps on the cost to the person: the tuning objective's and the suite score's ----------------------
@dataclasses.dataclass(frozen=True)
class Caps:
    """The caps on the cost to the person: the tuning objective loses ``penalty_db`` per cap exceeded by 100 %
    (linear in the excess; the mean over the tuning episodes counts), and the suite score counts an episode's
    reduction only within both caps (:func:`capped_reduction_db`).

    :ivar distortion_deg: the voluntary distortion allowed, deg (RMS of the low-passed angle against the same
        person's motion without tremor and device).
    :ivar resistance_nm: the resistance allowed, N·m (RMS of the device's torque on the wrist below 2 Hz).
    :ivar penalty_db: the penalty per cap-multiple of excess, dB.
    """

    distortion_deg: float = 3.0
    resistance_nm: float = 0.4
    penalty_db: float = 20.0

    def __post_init__(self) -> None:
        for key, value in dataclasses.asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"caps: {key} must be a finite number > 0, got {value!r}")

    def penalty(self, distortion_deg: float, resistance_nm: float) -> float:
        """The penalty of a trial, dB.

        :param distortion_deg: the mean distortion over the tuning episodes, deg.
        :param resistance_nm: the mean resistance over the tuning episodes, N·m.
        :returns: ``penalty_db × (max(0, d / cap_d − 1) + max(0, r / cap_r − 1))`` (0 within the caps).
        """
        excess = max(0.0, distortion_deg / self.distortion_deg - 1.0) + max(0.0, resistance_nm / self.resistance_nm - 1.0)
        return self.penalty_db * excess

    def within(self, distortion_deg: float | None, resistance_nm: float | None) -> bool:
        """Whether an episode's cost to the person is within both caps (a cost not measured counts as within).

        :param distortion_deg: its voluntary distortion, deg (None: not measured).
        :param resistance_nm: its resistance, N·m (None: not measured).
        :returns: True where neither exceeds its cap.
        """
        return ((distortion_deg is None or distortion_deg <= self.distortion_deg)
                and (resistance_nm is None or resistance_nm <= self.resistance_nm))


#: the caps of ``wrist-gym tune``'s objective and of the reports' suite score: 3° distortion, 0.4 N·m resistance
SUITE_CAPS = Caps()


def capped_reduction_db(reduction_db: float | None, distortion_deg: float | None, resistance_nm: float | None,
                        ended_early: bool, caps: Caps = SUITE_CAPS) -> float:
    """An episode's part of the suite score: its tremor-power reduction where its cost to the person is within the
    caps; an episode over a cap keeps only a loss (min(reduction, 0): no credit for a reduction bought with
    distortion or resistance), and an episode that ended early (no reduction) counts 0 dB.

    :param reduction_db: the episode's reduction, dB (None: undefined).
    :param distortion_deg: its voluntary distortion, deg (None: not measured; the assist task's tracking error
        stands in for it there).
    :param resistance_nm: its resistance, N·m (None: not measured).
    :param ended_early: whether it ended early.
    :param caps: the caps.
    :returns: the dB it adds to the suite score.
    """
    if ended_early or reduction_db is None or not math.isfinite(reduction_db):
        return 0.0
    return float(reduction_db) if caps.within(distortion_deg, resistance_nm) else min(float(reduction_db), 0.0)


# --- statistics ---------------------------------------------------------------------------------------------
def _finite(values: Iterable[float | None]) -> np.ndarray:
    return np.asarray([v for v in values if v is not None and math.isfinite(v)], float)


def sample_sd(values: Iterable[float | None]) -> float:
    """The sample standard deviation (ddof = 1) of the finite values; None is skipped.

    :param values: the samples.
    :returns: the sd; nan for fewer than 2 values.
    """
    values = _finite(values)
    return float(values.std(ddof=1)) if values.size >= 2 else math.nan


def t_interval(values: Iterable[float | None], confidence: float = 0.95) -> tuple[float, float]:
    """Mean and confidence half-width (Student's t, sample sd) of the finite values; None is skipped.

    :param values: the samples.
    :param confidence: the interval's coverage.
    :returns: (mean, half-width): the half-width 0 for one value, (nan, 0) for none.
    """
    values = _finite(values)
    if values.size == 0:
        return math.nan, 0.0
    if values.size == 1:
        return float(values[0]), 0.0
    half = student_t.ppf(0.5 + confidence / 2, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size)
    return float(values.mean()), float(half)


@dataclasses.dataclass(frozen=True)
class PairedDifference:
    """Method A minus method B over the episodes both ran (the same scenario and seed).

    :ivar n: the number of pairs.
    :ivar mean: the mean difference (nan without pairs).
    :ivar low: the 95 % confidence interval's lower end (Student's t on the differences; None under 2 pairs).
    :ivar high: its upper end (None under 2 pairs).
    :ivar p_value: the two-sided Wilcoxon signed-rank test's p-value (None under 2 pairs; 1 where every
        difference is 0).
    """

    n: int
    mean: float
    low: float | None
    high: float | None
    p_value: float | None

    @property
    def excludes_zero(self) -> bool:
        """Whether the interval lies wholly above or below 0 (False under 2 pairs)."""
        return self.low is not None and self.high is not None and (self.low > 0 or self.high < 0)

    def interval(self, digits: int = 1) -> str:
        """The difference and its interval in words.

        :param digits: decimals shown.
        :returns: e.g. ``"+1.2 [0.3, 2.1]"``; ``"n/a"`` under 2 pairs.
        """
        if self.low is None or self.high is None:
            return "n/a"
        return f"{self.mean:+.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def paired_difference(a: Mapping[Hashable, float | None], b: Mapping[Hashable, float | None],
                      confidence: float = 0.95) -> PairedDifference:
    """The paired difference a − b over the keys both hold with a finite value (a key: one episode's scenario
    and seed), its Student's t confidence interval (sample sd of the differences, n − 1 degrees of freedom) and
    the Wilcoxon signed-rank test's p-value.

    :param a: key -> value of the first method.
    :param b: key -> value of the second.
    :param confidence: the interval's coverage.
    :returns: the :class:`PairedDifference`; under 2 pairs no interval and no p-value.
    """
    keys = [k for k in a if k in b and a[k] is not None and b[k] is not None
            and math.isfinite(a[k]) and math.isfinite(b[k])]
    d = np.asarray([float(a[k]) - float(b[k]) for k in keys], float)
    if d.size < 2:
        return PairedDifference(int(d.size), float(d[0]) if d.size else math.nan, None, None, None)
    mean, half = t_interval(d, confidence)
    if not np.any(d != 0):
        p = 1.0
    else:
        try:
            p = float(wilcoxon(d).pvalue)
        except ValueError:
            p = None
    return PairedDifference(int(d.size), mean, mean - half, mean + half, p)
