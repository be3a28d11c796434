"""Online tremor estimators: the field's adaptive Fourier models, behind one interface.

Each estimator tracks the tremor in a sampled multichannel signal (here the high-passed sensed velocity of
(FE, RUD), see :class:`controllers.suppress.EstimatorCanceller`):

* ``track(t, sample) -> estimate``: adapt on one sample (channels,) taken at time ``t`` (s) and return the
  estimated tremor part of it, a posteriori (after the update), in a buffer the estimator owns and overwrites
  at the next call (copy it to keep it);
* ``reset()``: back to the start of an episode;
* ``frequency``: the current estimate of the tremor's (dominant) frequency per channel, Hz.

The models:

* :class:`WFLC` [Riviere1998]: one sinusoid (and ``harmonics`` − 1 harmonics) of adaptive frequency,
  ŝ_k = Σ_r a_r sin(r θ_k) + b_r cos(r θ_k), θ_k = Σ_{j≤k} ω₀_j (rad/sample); LMS on the weights
  (w ← w + 2 μ₁ x ε) and on the frequency (ω₀ ← ω₀ + 2 μ₀ ε Σ_r r (a_r cos rθ − b_r sin rθ)), with a bias
  weight (μ_b) for what the prefilter left below the band.
* :class:`WFLCKF` [Gallego2010]: the WFLC's frequency; the Fourier coefficients at that frequency by a
  Kalman filter (:class:`KalmanWeights`) instead of the LMS (WFLC-KF).
* :class:`BMFLCKF` [Veluvolu2011]: the BMFLC's fixed frequency grid over the band
  (:class:`controllers.bmflc.BMFLC`), its weights by a Kalman filter (BMFLC-KF).
* :class:`EHWFLCKF` [Zhou2022]: a high-order WFLC (fundamental and harmonics), its coefficients by a Kalman
  filter, and the frequency adapted from the Kalman filter's own coefficients and innovation (one model for
  frequency and amplitude: what "enhanced" is taken to mean here; see docs/controllers.md).

**Units and the published gains.** The weight gain μ₁ (and the Kalman filters' q = Q/R, p₀ = P₀/R) are
amplitude-free: the references are unit sinusoids, so they carry over from the papers unchanged. The WFLC's
frequency gain μ₀ is not: its update scales with the signal's power, so a μ₀ given for one sensor's units
is meaningless in another's. Here the frequency step is normalised by a running estimate of the input's
power (``normalized=True``, the default), so that μ₀ is dimensionless (rad/sample per unit relative error)
and the same value works for a velocity in rad/s or a torque in N·m; ``normalized=False`` is the update
as published. ω₀ is kept inside the band (clipped) and starts at its centre.

**Real time.** Every buffer is allocated at construction; ``track`` runs numpy operations with ``out=`` on
them (no per-step array allocation) and no Python loop over the frequency bank or the states.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

#: WFLC defaults: the weight gain μ₁ and (normalised) frequency gain μ₀ per sample, the bias gain μ_b
WFLC_DEFAULTS = {"mu0": 2e-4, "mu1": 0.01, "mub": 0.0}
#: Kalman-filter defaults: q = Q/R (the coefficients' random walk per sample) and p₀ = P₀/R. q is chosen so
#: that each Kalman filter follows an amplitude step about as fast as its LMS counterpart at its published
#: step size (BMFLC μ = 0.01; WFLC μ₁ = 0.01: 1/e in about 0.13 s at 500 Hz), so that a comparison of the
#: two is one of noise rejection at equal speed, not of speed
KF_DEFAULTS = {"q": 1e-4, "p0": 1.0}
#: the WFLC-based Kalman filters' q (their coefficients also follow the WFLC's phase error)
WFLC_KF_Q = 3e-4
#: the running power estimate that normalises the WFLC's frequency step: its time constant, s
POWER_TIME_S = 0.5
#: every this many updates a Kalman filter's covariance is made exactly symmetric again
SYMMETRISE_EVERY = 256


def _gain(name: str, value: float, low_open: bool = False) -> float:
    """A non-negative finite gain (positive with ``low_open``), or a ValueError naming ``name``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or number < 0 or (low_open and number == 0):
        bound = "positive" if low_open else "non-negative"
        raise ValueError(f"{name} must be a {bound} finite number, got {value!r}")
    return number


def check_band(band: Sequence[float], dt: float | None = None) -> tuple[float, float]:
    """``band`` as (f_low, f_high) Hz with 0 < f_low < f_high (below Nyquist when ``dt`` is given).

    :param band: two frequencies, Hz.
    :param dt: the sampling period (s) whose Nyquist frequency bounds the band; None: no bound.
    :returns: (f_low, f_high) as floats.
    :raises ValueError: naming ``band`` and the valid values.
    """
    try:
        low, high = (float(f) for f in band)
    except (TypeError, ValueError):
        low = high = math.nan
    nyquist = math.inf if dt is None else 0.5 / dt
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high < nyquist):
        raise ValueError(f"band must be (f_low, f_high) Hz with 0 < f_low < f_high < {nyquist:g} (Nyquist), "
                         f"got {band!r}")
    return low, high


def _channels(channels: int) -> int:
    if isinstance(channels, bool) or not isinstance(channels, (int, np.integer)) or channels < 1:
        raise ValueError(f"channels must be a positive integer, got {channels!r}")
    return int(channels)


def _harmonics(harmonics: int) -> int:
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) or not 1 <= harmonics <= 10:
        raise ValueError(f"harmonics must be an integer in [1, 10] (1: the fundamental only), got {harmonics!r}")
    return int(harmonics)


class KalmanWeights:
    """Kalman filter on the weights w of a linear-in-the-weights model y_k = x_kᵀ w_k + v_k, channels at once.

    State model: a random walk, w_{k+1} = w_k + η_k, cov(η) = Q = q R I; measurement noise var(v) = R. Only
    the ratios matter (the estimate is that of R = 1), so ``q`` = Q/R and ``p0`` = P₀/R (P₀ = p0 R I) are
    amplitude-free. Per update: P⁻ = P + Q, K = P⁻x / (xᵀP⁻x + R), w ← w + K (y − xᵀw), P = P⁻ − K xᵀP⁻.

    :param channels: independent signals filtered together.
    :param states: weights per channel (the model's regressor length).
    :param q: Q/R, ≥ 0: how fast the weights may wander per sample.
    :param p0: P₀/R, > 0: the initial uncertainty.
    :param shared: True when every channel has the same regressor (a fixed frequency grid): one covariance
        serves all of them (it does not depend on the measurements), ``x`` is (states,); False: a
        regressor and covariance per channel, ``x`` is (channels, states).

    The caller writes the regressor into :attr:`x` (a buffer of the filter) and calls :meth:`update`.
    """

    def __init__(self, channels: int, states: int, q: float = KF_DEFAULTS["q"], p0: float = KF_DEFAULTS["p0"],
                 shared: bool = True) -> None:
        c, m = _channels(channels), _channels(states)
        self.q, self.p0 = _gain("q", q), _gain("p0", p0, low_open=True)
        self.shared = bool(shared)
        self.channels, self.states = c, m
        self.w = np.zeros((c, m))
        self.innovation = np.zeros(c)
        self._tmp_w = np.zeros((c, m))
        self._ones = np.ones(m)                   # row sums as dot products (faster than np.sum(axis=1))
        if self.shared:
            self.x = np.zeros(m)
            self.P = np.zeros((m, m))
            self._px = np.zeros(m)
            self._k = np.zeros(m)
            self._tmp_p = np.zeros((m, m))
            self._e_col, self._k_row = self.innovation[:, None], self._k[None, :]
            self._k_col, self._px_row = self._k[:, None], self._px[None, :]
            self._diag = self.P.reshape(-1)[::m + 1]
        else:
            self.x = np.zeros((c, m))
            self.P = np.zeros((c, m, m))
            self._px3 = np.zeros((c, m, 1))
            self._px = self._px3[:, :, 0]
            self._k = np.zeros((c, m))
            self._s = np.zeros(c)
            self._tmp_p = np.zeros((c, m, m))
            self._x3 = self.x[:, :, None]
            self._s_col, self._e_col = self._s[:, None], self.innovation[:, None]
            self._k3, self._px_row3 = self._k[:, :, None], self._px[:, None, :]
            self._diag = self.P.reshape(c, -1)[:, ::m + 1]
        self.reset()

    def reset(self) -> None:
        """Weights to zero, covariance to P₀."""
        self.w[:] = 0.0
        self.P[...] = 0.0
        self._diag[...] = self.p0
        self._updates = 0

    def update(self, y: np.ndarray) -> None:
        """One measurement with the regressor in :attr:`x`; :attr:`innovation` keeps y − xᵀw⁻.

        :param y: the measurement of every channel, (channels,).
        """
        self._diag += self.q                                        # P⁻ = P + Q
        if self.shared:
            np.dot(self.P, self.x, out=self._px)
            s = float(np.dot(self.x, self._px)) + 1.0
            np.divide(self._px, s, out=self._k)
            np.dot(self.w, self.x, out=self.innovation)
            np.subtract(y, self.innovation, out=self.innovation)
            np.multiply(self._e_col, self._k_row, out=self._tmp_w)
            np.multiply(self._k_col, self._px_row, out=self._tmp_p)
        else:
            np.matmul(self.P, self._x3, out=self._px3)
            np.multiply(self.x, self._px, out=self._tmp_w)
            np.dot(self._tmp_w, self._ones, out=self._s)
            self._s += 1.0
            np.divide(self._px, self._s_col, out=self._k)
            np.multiply(self.w, self.x, out=self._tmp_w)
            np.dot(self._tmp_w, self._ones, out=self.innovation)
            np.subtract(y, self.innovation, out=self.innovation)
            np.multiply(self._k, self._e_col, out=self._tmp_w)
            np.matmul(self._k3, self._px_row3, out=self._tmp_p)
        self.w += self._tmp_w                                       # w += K e
        self.P -= self._tmp_p                                       # P = P⁻ − K (P⁻x)ᵀ
        self._updates += 1
        if self._updates % SYMMETRISE_EVERY == 0:                   # rounding makes P drift from symmetric
            axes = (1, 0) if self.shared else (0, 2, 1)
            np.add(self.P, self.P.transpose(axes), out=self._tmp_p)
            np.multiply(self._tmp_p, 0.5, out=self.P)

    def estimate(self, out: np.ndarray) -> np.ndarray:
        """xᵀw per channel: the a-posteriori fit of the current regressor.

        :param out: a (channels,) buffer to write into.
        :returns: ``out``.
        """
        if self.shared:
            return np.dot(self.w, self.x, out=out)
        np.multiply(self.w, self.x, out=self._tmp_w)
        return np.dot(self._tmp_w, self._ones, out=out)


class WFLC:
    """Weighted-frequency Fourier linear combiner [Riviere1998], per channel (module docstring).

    :param band: (f_low, f_high) Hz: the diagnosed tremor band; ω₀ starts at its centre and stays inside.
    :param dt: sampling period, s.
    :param harmonics: M, the sinusoids r = 1..M at r ω₀ (1: the fundamental only, as in the paper's tests).
    :param mu0: frequency gain μ₀ (normalised: per unit relative error, see ``normalized``), ≥ 0.
    :param mu1: weight gain μ₁, > 0.
    :param mub: bias-weight gain μ_b, ≥ 0 (0: no bias weight, the input being high-passed already).
    :param channels: independent signals, each with its own frequency.
    :param normalized: divide the frequency step by the running power of the input (amplitude-free μ₀);
        False: the update as published (μ₀ then depends on the signal's units).
    :param sensitivity_normalized: divide it instead by the model's own frequency sensitivity (a
        Gauss-Newton step, :meth:`adapt_frequency`; needs ``normalized``).
    :param frequency_harmonics: the harmonics r ≤ this that drive the frequency (None: all M).
    """

    def __init__(self, band: Sequence[float], dt: float, harmonics: int = 1, mu0: float = WFLC_DEFAULTS["mu0"],
                 mu1: float = WFLC_DEFAULTS["mu1"], mub: float = WFLC_DEFAULTS["mub"], channels: int = 2,
                 normalized: bool = True, sensitivity_normalized: bool = False,
                 frequency_harmonics: int | None = None) -> None:
        self.dt = _gain("dt", dt, low_open=True)
        self.band = check_band(band, self.dt)
        self.harmonics = _harmonics(harmonics)
        self.mu0, self.mu1 = _gain("mu0", mu0), _gain("mu1", mu1, low_open=True)
        self.mub = _gain("mub", mub)
        self.normalized = bool(normalized)
        self.sensitivity_normalized = self.normalized and bool(sensitivity_normalized)
        c, m = _channels(channels), self.harmonics
        self.channels = c
        self._omega_low, self._omega_high = (2 * math.pi * f * self.dt for f in self.band)
        self._power_alpha = min(1.0, self.dt / POWER_TIME_S)
        self._r = np.arange(1.0, m + 1.0)
        self._ones_m, self._ones_2m = np.ones(m), np.ones(2 * m)     # row sums as dot products (faster)
        self.omega0 = np.zeros(c)                  # rad/sample
        self.theta = np.zeros(c)                   # Σ ω₀, rad, wrapped
        self.weights = np.zeros((c, 2 * m))        # [a_1..a_M, b_1..b_M] per channel
        self.bias = np.zeros(c)
        self.power = np.zeros(c)                   # running mean of the input², for the normalisation
        self.x = np.zeros((c, 2 * m))              # [sin rθ, cos rθ]
        self.error = np.zeros(c)
        self._x_sin, self._x_cos = self.x[:, :m], self.x[:, m:]
        self._arg = np.zeros((c, m))
        self._theta_col = self.theta[:, None]
        self._error_col = self.error[:, None]
        self._z, self._norm, self._sens = np.zeros(c), np.zeros(c), np.zeros(c)
        # the harmonics that drive the frequency (r ≤ frequency_harmonics; the others get weight 0)
        fh = self.harmonics if frequency_harmonics is None else min(_harmonics(frequency_harmonics), m)
        self.frequency_harmonics = fh
        self._r_frequency = np.where(self._r <= fh, self._r, 0.0)
        self._r2_frequency = self._r_frequency ** 2
        self._t1, self._t2 = np.zeros((c, m)), np.zeros((c, m))
        self._tmp = np.zeros((c, 2 * m))
        self._out = np.zeros(c)
        self.reset()

    def reset(self) -> None:
        """ω₀ to the band's centre, phase, weights and power estimate to zero."""
        self.omega0[:] = 0.5 * (self._omega_low + self._omega_high)
        self.theta[:] = 0.0
        self.weights[:] = 0.0
        self.bias[:] = 0.0
        self.power[:] = 0.0
        self._decay = 1.0                        # (1 − α)^k, for the power EMA's bias correction
        self.x[:] = 0.0

    @property
    def frequency(self) -> np.ndarray:
        """ω₀ per channel, Hz."""
        return self.omega0 / (2 * math.pi * self.dt)

    def advance(self) -> None:
        """θ ← θ + ω₀ and the references x = [sin rθ, cos rθ] for this sample."""
        self.theta += self.omega0
        np.remainder(self.theta, 2 * math.pi, out=self.theta)
        np.multiply(self._theta_col, self._r, out=self._arg)
        np.sin(self._arg, out=self._x_sin)
        np.cos(self._arg, out=self._x_cos)

    def adapt_frequency(self, error: np.ndarray, weights: np.ndarray, sample: np.ndarray) -> None:
        """ω₀ ← ω₀ + 2 μ₀ ε Σ_r r (a_r cos rθ − b_r sin rθ) / N, clipped to the band; ``weights`` (channels, 2M)
        are the model's coefficients (this WFLC's, or a Kalman filter's). N: 1 (``normalized=False``), the
        input's mean power (an EMA, bias-corrected at the start), or with ``sensitivity_normalized`` the
        model's own frequency sensitivity Σ r² (a_r² + b_r²) (a Gauss-Newton step; at least 1 % of the
        input's power).

        :param error: the model's error ε on this sample, (channels,).
        :param weights: the coefficients (channels, 2M) whose phase error drives the frequency.
        :param sample: this input sample (channels,), for the power estimate.
        """
        m = self.harmonics
        np.multiply(weights[:, :m], self._x_cos, out=self._t1)
        np.multiply(weights[:, m:], self._x_sin, out=self._t2)
        self._t1 -= self._t2
        self._t1 *= self._r_frequency
        np.dot(self._t1, self._ones_m, out=self._z)
        self._z *= error
        self._z *= 2.0 * self.mu0
        if self.normalized:
            np.multiply(sample, sample, out=self._norm)
            self._norm -= self.power
            self._norm *= self._power_alpha
            self.power += self._norm
            self._decay *= 1.0 - self._power_alpha
            np.divide(self.power, 1.0 - self._decay, out=self._norm)
            if self.sensitivity_normalized:
                self._norm *= 0.01
                np.multiply(weights, weights, out=self._tmp)
                self._t1[:] = self._tmp[:, :m]
                self._t1 += self._tmp[:, m:]
                self._t1 *= self._r2_frequency
                np.dot(self._t1, self._ones_m, out=self._sens)
                np.maximum(self._norm, self._sens, out=self._norm)
            np.maximum(self._norm, 1e-300, out=self._norm)
            self._z /= self._norm
        self.omega0 += self._z
        np.maximum(self.omega0, self._omega_low, out=self.omega0)       # inside the band
        np.minimum(self.omega0, self._omega_high, out=self.omega0)

    def track(self, t: float, sample: np.ndarray) -> np.ndarray:
        """Adapt on one sample.

        :param t: the sample's time, s (unused: the WFLC's phase is the running sum of its frequency, one step
            a sample).
        :param sample: the input (channels,).
        :returns: the a-posteriori estimate Σ a_r sin rθ + b_r cos rθ (without the bias), (channels,), in a
            buffer overwritten at the next call.
        """
        self.advance()
        np.multiply(self.weights, self.x, out=self._tmp)
        np.dot(self._tmp, self._ones_2m, out=self.error)
        self.error += self.bias
        np.subtract(sample, self.error, out=self.error)              # ε = s − wᵀx − w_b
        self.adapt_frequency(self.error, self.weights, sample)
        np.multiply(self.x, self._error_col, out=self._tmp)
        self._tmp *= 2.0 * self.mu1
        self.weights += self._tmp
        if self.mub:
            self.bias += 2.0 * self.mub * self.error
        np.multiply(self.weights, self.x, out=self._tmp)
        return np.dot(self._tmp, self._ones_2m, out=self._out)


class _WFLCDriven:
    """What the estimators driven by a WFLC's frequency share: a ``wflc`` and a Kalman filter ``kf``."""

    wflc: WFLC
    kf: KalmanWeights

    def reset(self) -> None:
        """The WFLC (frequency, phase) and the Kalman filter back to their start."""
        self.wflc.reset()
        self.kf.reset()

    @property
    def frequency(self) -> np.ndarray:
        """The WFLC's frequency ω₀ per channel, Hz."""
        return self.wflc.frequency


class WFLCKF(_WFLCDriven):
    """WFLC-KF [Gallego2010]: a WFLC (``harmonics`` of the fundamental in its frequency update) estimates the
    frequency; a Kalman filter estimates the Fourier coefficients of ``kf_harmonics`` sinusoids at multiples of
    it (the amplitude and phase), and is the estimate.

    :param band: the diagnosed tremor band (Hz).
    :param dt: sampling period (s).
    :param harmonics: the WFLC's M (:class:`WFLC`).
    :param kf_harmonics: the sinusoids the Kalman filter fits (None: ``harmonics``).
    :param mu0: the WFLC's frequency gain.
    :param mu1: the WFLC's weight gain.
    :param mub: the WFLC's bias gain.
    :param q: the Kalman filter's Q/R (:class:`KalmanWeights`).
    :param p0: the Kalman filter's P₀/R.
    :param channels: independent signals.
    :param normalized: the WFLC's frequency-step normalisation.
    """

    def __init__(self, band: Sequence[float], dt: float, harmonics: int = 1, kf_harmonics: int | None = None,
                 mu0: float = WFLC_DEFAULTS["mu0"], mu1: float = WFLC_DEFAULTS["mu1"], mub: float = WFLC_DEFAULTS["mub"],
                 q: float = WFLC_KF_Q, p0: float = KF_DEFAULTS["p0"], channels: int = 2,
                 normalized: bool = True) -> None:
        self.wflc = WFLC(band, dt, harmonics, mu0, mu1, mub, channels, normalized)
        self.channels, self.band = self.wflc.channels, self.wflc.band
        self.kf_harmonics = _harmonics(harmonics if kf_harmonics is None else kf_harmonics)
        self.kf = KalmanWeights(self.channels, 2 * self.kf_harmonics, q, p0, shared=False)
        n = self.kf_harmonics
        self._r = np.arange(1.0, n + 1.0)
        self._arg = np.zeros((self.channels, n))
        self._kx_sin, self._kx_cos = self.kf.x[:, :n], self.kf.x[:, n:]
        self._out = np.zeros(self.channels)

    def track(self, t: float, sample: np.ndarray) -> np.ndarray:
        """Adapt on one sample.

        :param t: the sample's time, s.
        :param sample: the input (channels,).
        :returns: the Kalman filter's a-posteriori estimate (channels,), overwritten at the next call.
        """
        self.wflc.track(t, sample)                    # its frequency (and its own LMS fit) on this sample
        np.multiply(self.wflc._theta_col, self._r, out=self._arg)
        np.sin(self._arg, out=self._kx_sin)
        np.cos(self._arg, out=self._kx_cos)
        self.kf.update(sample)
        return self.kf.estimate(self._out)


class EHWFLCKF(_WFLCDriven):
    """eHWFLC-KF after [Zhou2022]: one high-order Fourier model, the fundamental and ``harmonics`` − 1
    harmonics at multiples of an adaptive frequency ω₀; its coefficients by a Kalman filter, and ω₀ by the
    WFLC rule driven by the Kalman filter's innovation and coefficients (no separate LMS fit), normalised.

    What is assumed (the paper's details were not at hand): the structure its title and abstract describe
    (a high-order WFLC with Kalman-filter amplitude estimation), 3 harmonics as in the high-order estimators'
    Parkinsonian studies, and the "enhancement" taken to be the coupling of one model's frequency and amplitude
    estimation (the frequency adapted on the Kalman filter's better-conditioned coefficients).

    :param band: the diagnosed tremor band (Hz).
    :param dt: sampling period (s).
    :param harmonics: the fundamental and its harmonics the model holds.
    :param mu0: the frequency gain (Gauss-Newton normalised).
    :param q: the Kalman filter's Q/R (:class:`KalmanWeights`).
    :param p0: the Kalman filter's P₀/R.
    :param channels: independent signals.
    :param normalized: normalise the frequency step (False: as the WFLC publishes it).
    :param frequency_harmonics: the harmonics that drive the frequency (1: the fundamental only).
    """

    def __init__(self, band: Sequence[float], dt: float, harmonics: int = 3, mu0: float = WFLC_DEFAULTS["mu0"],
                 q: float = WFLC_KF_Q, p0: float = KF_DEFAULTS["p0"], channels: int = 2,
                 normalized: bool = True, frequency_harmonics: int | None = 1) -> None:
        # the WFLC supplies the phase, the references and the frequency rule; its LMS weights stay unused
        self.wflc = WFLC(band, dt, harmonics, mu0, WFLC_DEFAULTS["mu1"], 0.0, channels, normalized,
                         sensitivity_normalized=True, frequency_harmonics=frequency_harmonics)
        self.channels, self.band, self.harmonics = self.wflc.channels, self.wflc.band, self.wflc.harmonics
        self.kf = KalmanWeights(self.channels, 2 * self.harmonics, q, p0, shared=False)
        self._out = np.zeros(self.channels)

    def track(self, t: float, sample: np.ndarray) -> np.ndarray:
        """Adapt on one sample.

        :param t: the sample's time, s (unused: the phase is the running sum of the frequency).
        :param sample: the input (channels,).
        :returns: the Kalman filter's a-posteriori estimate (channels,), overwritten at the next call.
        """
        self.wflc.advance()
        np.copyto(self.kf.x, self.wflc.x)
        # the innovation with the prior coefficients drives the frequency, as the WFLC's error does
        self.kf.estimate(self.wflc.error)
        np.subtract(sample, self.wflc.error, out=self.wflc.error)
        self.wflc.adapt_frequency(self.wflc.error, self.kf.w, sample)
        self.kf.update(sample)
        return self.kf.estimate(self._out)


class BMFLCKF:
    """BMFLC-KF [Veluvolu2011]: the BMFLC's fixed grid of sinusoids over the band, f_i = f_low + i Δf, every
    channel's weights by a Kalman filter (one covariance for all channels: their regressor is the same).

    :param band: the diagnosed tremor band (Hz).
    :param df: the grid's spacing Δf (Hz).
    :param q: the Kalman filter's Q/R (:class:`KalmanWeights`).
    :param p0: the Kalman filter's P₀/R.
    :param channels: independent signals.
    """

    def __init__(self, band: Sequence[float] = (3.0, 6.0), df: float = 0.25, q: float = KF_DEFAULTS["q"],
                 p0: float = KF_DEFAULTS["p0"], channels: int = 2) -> None:
        low, high = check_band(band)
        self.band = (low, high)
        self.df = _gain("df", df, low_open=True)
        self.frequencies = np.arange(low, high + 0.5 * self.df, self.df)
        self.omega = 2 * math.pi * self.frequencies
        n = self.frequencies.size
        self.channels = _channels(channels)
        self.kf = KalmanWeights(self.channels, 2 * n, q, p0, shared=True)
        self._arg = np.zeros(n)
        self._x_sin, self._x_cos = self.kf.x[:n], self.kf.x[n:]
        self._out = np.zeros(self.channels)
        self._amp = np.zeros((self.channels, n))
        self._tmp = np.zeros((self.channels, n))

    def reset(self) -> None:
        """The Kalman filter back to its start."""
        self.kf.reset()

    @property
    def frequency(self) -> np.ndarray:
        """The weights' power-weighted mean frequency per channel, Hz (the band's centre before any fit)."""
        n = self.frequencies.size
        w = self.kf.w
        np.multiply(w[:, :n], w[:, :n], out=self._amp)
        np.multiply(w[:, n:], w[:, n:], out=self._tmp)
        self._amp += self._tmp
        total = self._amp.sum(axis=1)
        centre = 0.5 * (self.band[0] + self.band[1])
        return np.where(total > 0, (self._amp @ self.frequencies) / np.maximum(total, 1e-300), centre)

    def track(self, t: float, sample: np.ndarray) -> np.ndarray:
        """Adapt on one sample.

        :param t: the sample's time, s (the grid's sinusoids are functions of time).
        :param sample: the input (channels,).
        :returns: the Kalman filter's a-posteriori estimate (channels,), overwritten at the next call.
        """
        np.multiply(self.omega, t, out=self._arg)
        np.sin(self._arg, out=self._x_sin)
        np.cos(self._arg, out=self._x_cos)
        self.kf.update(sample)
        return self.kf.estimate(self._out)
