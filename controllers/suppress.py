"""Controllers for the suppress task: they see only what a worn device senses (wrist angles and velocities
from its encoders) and never the person's intent.

* ``damping``: viscous damping u = −B q̇ (Kulkarni et al. 2024's passive-device idea, actively rendered).
* ``bmflc``: tremor cancellation on sensed motion, no position feedback: the nominal model's one-step
  residual is the person's total muscle torque; a BMFLC with slow components (absorbing the voluntary torque)
  and tremor-band components estimates its tremor part, and the device applies minus that estimate.
* ``pd-lowpass``: the voluntary motion estimated by a causal low-pass of the sensed motion
  (2nd-order Butterworth), tracked by PD: u = −Kp (q − q̂_v) − Kd (q̇ − q̂̇_v); the device resists what is
  faster than the cut-off.
* ``mpc-bmflc`` in suppress mode (:class:`controllers.mpc.MPCController`): the MPC tracks the low-pass
  voluntary estimate extrapolated over its horizon, with the BMFLC's prediction of the muscle torque (tremor
  and voluntary parts) as a known disturbance (the stated future work of the MPC paper, [Samal2023]).
* ``wflc``, ``wflc-kf``, ``bmflc-kf``, ``ehwflc-kf``: the field's other tremor estimators
  (:mod:`controllers.estimators`) in ``bmflc``'s place, feeding the same suppression stage
  (:class:`EstimatorCanceller`: high-pass, estimate, u = −B q̂̇_tr), at their published or default gains.
* ``band-impedance``: no estimator, u = −B q̇ − G·BP(q̇), BP a causal band-pass over the diagnosed band.

Each declares its tunable parameters (``tunable``: constructor keyword -> (low, high, unit)), the ranges a
tuning harness searches; the estimator controllers are configured with the declared band of the diagnosed
tremor class (``tremor_class`` or ``bmflc``: a clinician's diagnosis, never the tremor signal).

On TAWE-v1 each adds a feed-forward for the exoskeleton's own weight (the holding torque of the nominal
model with the exo minus that of the bare wrist: the device knows its own links, not the person's hand) and
maps wrist torques to the motors through J_u⁻ᵀ of the nominal model, refreshed at ``relinearize_hz``.

Tuning: ``wrist-gym tune`` (:mod:`wrist_gym.benchmarks.tuning`) searches each controller's declared ``tunable``
ranges with one procedure and one budget in env steps, on tuning seeds that the benchmark does not use; the
shipped tuning cards hold its results. The defaults below came from an earlier grid search (one main gain per
controller over 6 values on a log grid; the value with the largest tremor-power reduction on hold +
Parkinsonian whose voluntary distortion stays at most 2° on quasiperiodic + Parkinsonian, both Wrist-v1).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from wrist_gym.filters import Butterworth2, HighPass1
from wrist_gym.tremor import diagnosed_band
from wrist_gym.wrist import Wrist

from .base import Controller
from .bmflc import PRESETS as BMFLC_PRESETS, TremorEstimator, make_bmflc
from .estimators import BMFLCKF, EHWFLCKF, KF_DEFAULTS, WFLC, WFLC_DEFAULTS, WFLC_KF_Q, WFLCKF, check_band
from .plant import NominalPlant, Refresh, holding_torque

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    import gymnasium

#: slow BMFLC components (Hz) that absorb the person's own voluntary torque in the one-step residual
VOLUNTARY_FREQUENCIES = (0.0, 0.5, 1.0, 1.5)


def _positive(value, name):
    gain = np.broadcast_to(np.asarray(value, float), (2,)).copy()
    if np.any(gain < 0) or not np.all(np.isfinite(gain)):
        raise ValueError(f"{name} must be non-negative and finite (a number or an (FE, RUD) pair), got {value!r}")
    return gain


class SuppressController(Controller):
    """Shared parts: the nominal plant, the exo-weight feed-forward and the map to the motors.

    :param env: a wrist-gym env of the suppress task (wrapped or not); the controller keeps only what the
        device senses.
    :param relinearize_hz: how often the nominal model is relinearised about the sensed state, Hz.
    :param exo_weight_compensation: add the exoskeleton's own holding torque (TAWE only).
    :param model_params: parameters of the controller's plant model replacing the env's (e.g. an identified
        hand).
    :param spread: spread the relinearisation's work over the control steps between refreshes.
    :raises ValueError: for an env that is not of the suppress task, or a ``relinearize_hz`` that is not a
        positive rate.
    """

    tasks = ("suppress",)

    def __init__(self, env: gymnasium.Env, relinearize_hz: float = 100.0, exo_weight_compensation: bool = True,
                 model_params: dict[str, Any] | None = None, spread: bool = True) -> None:
        super().__init__(env)
        self.plant = NominalPlant(self.env, model_params)
        if not (math.isfinite(relinearize_hz) and relinearize_hz > 0):
            raise ValueError(f"relinearize_hz must be a positive rate in Hz, got {relinearize_hz!r}")
        self.relinearize_every = max(1, int(round(1.0 / (relinearize_hz * self.dt))))
        self.exo_weight_compensation = bool(exo_weight_compensation) and self.plant.exo is not None
        self._bare = None
        if self.exo_weight_compensation:
            kwargs = dict(self.env.plant_kwargs, **(model_params or {}))
            self._bare = Wrist(exo=None, timestep=self.dt, integrator="implicitfast", **kwargs)
        self._spread = spread
        self.refresh = None

    def _make_refresh(self):
        """The relinearisation in phases (controllers.plant.Refresh); the bare wrist's holding torque is one."""
        level = "linear" if getattr(self, "estimate", "motion") == "torque" else "kinematics"
        extra = (lambda state: holding_torque(self._bare, state[:2])) if self.exo_weight_compensation else None
        return Refresh(self.plant, self.relinearize_every, level, on_commit=self._install, extra=extra,
                       spread=self._spread)

    def _install(self, bare_holding):
        if self.exo_weight_compensation:
            self._exo_weight = self.plant.gravity - bare_holding

    def _reset(self):
        self._steps = 0
        self._last_action = np.zeros(2)
        self._exo_weight = np.zeros(2)
        if self.refresh is None:
            self.refresh = self._make_refresh()
        self.refresh.reset()

    def _needs_model(self):
        return self.plant.exo is not None

    def _refresh(self, state):
        """At the relinearisation rate: the nominal model about the sensed state, and the exo's weight."""
        if self._needs_model() or self.exo_weight_compensation:
            self.refresh(self._steps, state, self._last_action)

    def _to_action(self, wrist_torque):
        action = np.clip(self.plant.to_action(wrist_torque + self._exo_weight), self.low, self.high)
        self._last_action = action
        self._steps += 1
        return action


class DampingController(SuppressController):
    """u = −B q̇ (N·m·s/rad per axis), plus the exo-weight feed-forward on TAWE-v1.

    :param env: a wrist-gym env of the suppress task.
    :param damping: B, N·m·s/rad, a number or an (FE, RUD) pair.
    :param kwargs: :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``, ``model_params``,
        ``spread``).
    :raises ValueError: for a negative or non-finite ``damping``, or as :class:`SuppressController`.
    """

    name = "damping"
    tunable = {"damping": (0.0, 2.0, "N·m·s/rad")}

    def __init__(self, env: gymnasium.Env, damping: float | Sequence[float] = 0.4959, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.damping = _positive(damping, "damping")

    def _act(self, obs, info):
        self._refresh(obs[:4])
        return self._to_action(-self.damping * obs[2:4])


#: the shared suppression stage's defaults: the velocity high-pass (Hz) and the tremor damping B (N·m·s/rad,
#: tuned for ``bmflc``, see the module docstring), the same for every estimator
HIGHPASS_HZ = 1.5
TREMOR_DAMPING = 0.7696


class EstimatorCanceller(SuppressController):
    """The shared suppression stage of the estimator controllers: each sensed angular velocity, high-passed
    (first order, ``highpass_hz``, 0: off) to keep the voluntary velocity out, feeds a tremor estimator
    (:attr:`tracker`: ``reset()``, ``track(t, sample) -> estimate``, :mod:`controllers.estimators`); the device
    damps the estimated *tremor part* of the motion only, u = −B q̂̇_tr (``tremor_damping`` B, N·m·s/rad),
    clipped to ±``tremor_torque_limit`` (N·m, None: no limit), minus plain damping ``damping`` q̇. Voluntary
    motion below the band meets little resistance.

    A subclass builds its estimator in :meth:`_make_tracker` (called once, from the constructor, after the
    stage's own checks) from the estimator's keyword arguments.

    :param env: a wrist-gym env of the suppress task.
    :param tremor_damping: B on the estimated tremor velocity, N·m·s/rad, a number or an (FE, RUD) pair.
    :param damping: plain viscous damping on the sensed velocity, N·m·s/rad, a number or a pair.
    :param highpass_hz: cut-off of the velocity's first-order high-pass, Hz (0: off).
    :param tremor_torque_limit: bound on the cancelling torque, N·m (None: no limit).
    :param kwargs: :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``, ``model_params``,
        ``spread``).
    :raises ValueError: for a ``tremor_torque_limit`` that is not a positive torque, a negative or non-finite
        ``highpass_hz``, damping or tremor damping, or as :class:`SuppressController`.
    """

    tunable = {"tremor_damping": (0.0, 3.0, "N·m·s/rad"), "highpass_hz": (0.0, 3.0, "Hz")}

    def __init__(self, env: gymnasium.Env, tremor_damping: float = TREMOR_DAMPING, damping: float = 0.0,
                 highpass_hz: float = HIGHPASS_HZ, tremor_torque_limit: float | None = None, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        if tremor_torque_limit is not None and not (math.isfinite(tremor_torque_limit) and tremor_torque_limit > 0):
            raise ValueError(f"tremor_torque_limit must be a positive torque in N·m (or None: none), "
                             f"got {tremor_torque_limit!r}")
        self.tremor_torque_limit = None if tremor_torque_limit is None else float(tremor_torque_limit)
        if not (math.isfinite(highpass_hz) and highpass_hz >= 0):
            raise ValueError(f"highpass_hz must be a non-negative frequency in Hz (0: off), got {highpass_hz!r}")
        # first-order causal high-pass of the velocity before the estimator (0 = off): keeps the voluntary
        # velocity (0.2-2 Hz) out of the tremor weights; its phase lead is 18° at 3 Hz, 11° at 5 Hz
        self._highpass = HighPass1(highpass_hz, self.dt, start="steady", alpha="omega", name="highpass_hz") \
            if highpass_hz > 0 else None
        self.damping = _positive(damping, "damping")
        self.tremor_damping = _positive(tremor_damping, "tremor_damping")
        self._tau = np.zeros(2)

    def _reset(self):
        super()._reset()
        self.tracker.reset()
        if self._highpass is not None:
            self._highpass.reset()

    def _high_pass(self, x):
        return x if self._highpass is None else self._highpass.step(x)

    def _suppress(self, t, velocity):
        """u = −B q̂̇_tr from the estimator's a-posteriori tremor estimate of this sample (clipped)."""
        estimate = self.tracker.track(t, self._high_pass(velocity))
        np.multiply(estimate, -self.tremor_damping, out=self._tau)
        if self.tremor_torque_limit is not None:
            np.clip(self._tau, -self.tremor_torque_limit, self.tremor_torque_limit, out=self._tau)
        return self._tau

    def tremor_frequency(self) -> np.ndarray:
        """The estimator's current estimate of the tremor frequency per axis (FE, RUD), Hz.

        :returns: (FE, RUD) frequencies, Hz.
        """
        return np.array(self.tracker.frequency, float)

    def _act(self, obs, info):
        state = obs[:4]
        self._refresh(state)
        tau = self._suppress(self._now(info), state[2:])
        return self._to_action(tau - self.damping * state[2:])


def _diagnosed(tremor_class, band, dt):
    """The estimator's band: ``band`` (Hz) if given, else the declared band of the diagnosed ``tremor_class``."""
    return check_band(diagnosed_band(tremor_class) if band is None else band, dt)


class BMFLCCanceller(EstimatorCanceller):
    """BMFLC on the sensed motion, no position feedback (``estimate="motion"``, default): the shared stage
    (:class:`EstimatorCanceller`) with a BMFLC [Veluvolu2011] over the tremor band of the ``bmflc`` preset
    (the diagnosed class: ``parkinsonian`` 3–6 Hz, Δf 0.25, μ 0.01; ``essential`` 4–12 Hz, Δf 0.5, μ 0.008;
    ``mu`` overrides the preset's step).

    ``estimate="torque"``: cancel the tremor part of the nominal model's one-step residual instead (the
    assist task's ``pd-bmflc`` estimator), u = −gain · d̂_tr. Kept for studies: with a reflexive person it
    is unstable — the residual holds the person's reflex torque, and cancelling it with the LMS's lag
    removes the reflex loop's damping near its 2–3 Hz resonance (measured: the hand leaves the ROM within 1 s
    even without tremor). ``damping`` adds plain viscous damping u −= B_v q̇ in either mode.

    :param env: a wrist-gym env of the suppress task.
    :param bmflc: the BMFLC preset, the diagnosed class (``"parkinsonian"`` or ``"essential"``).
    :param bmflc_kwargs: options of :class:`controllers.bmflc.BMFLC` replacing the preset's.
    :param gain: ``estimate="torque"``: the gain on the cancelled torque estimate.
    :param tremor_damping: ``estimate="motion"``: B on the estimated tremor velocity, N·m·s/rad.
    :param damping: plain viscous damping B_v, N·m·s/rad.
    :param estimate: ``"motion"`` (the sensed velocity) or ``"torque"`` (the one-step residual).
    :param highpass_hz: cut-off of the velocity's high-pass, Hz (0: off).
    :param tremor_torque_limit: bound on the cancelling torque, N·m (None: no limit).
    :param mu: the LMS step, replacing the preset's (None: the preset's).
    :param kwargs: :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``, ``model_params``,
        ``spread``).
    :raises ValueError: for an unknown ``estimate`` or BMFLC preset, a negative or non-finite ``gain``, invalid
        BMFLC options, or as :class:`EstimatorCanceller`.
    """

    name = "bmflc"
    ESTIMATES = ("motion", "torque")
    tunable = dict(EstimatorCanceller.tunable, mu=(1e-4, 0.05, "per sample"))

    def __init__(self, env: gymnasium.Env, bmflc: str = "parkinsonian", bmflc_kwargs: Mapping[str, Any] | None = None,
                 gain: float = 1.0, tremor_damping: float = TREMOR_DAMPING, damping: float = 0.0,
                 estimate: str = "motion", highpass_hz: float = HIGHPASS_HZ, tremor_torque_limit: float | None = None,
                 mu: float | None = None, **kwargs: Any) -> None:
        if estimate not in self.ESTIMATES:
            raise ValueError(f"unknown estimate {estimate!r}; valid: {', '.join(self.ESTIMATES)}")
        self.estimate = estimate
        super().__init__(env, tremor_damping=tremor_damping, damping=damping, highpass_hz=highpass_hz,
                         tremor_torque_limit=tremor_torque_limit, **kwargs)
        # slow components absorb the voluntary torque in the torque residual; on the high-passed velocity they
        # are not needed, and adapting them destabilised the loop on quasiperiodic motion (measured)
        slow = VOLUNTARY_FREQUENCIES if estimate == "torque" else ()
        options = dict({"voluntary_frequencies": slow}, **(bmflc_kwargs or {}))
        if mu is not None:
            options["mu"] = mu
        self.bmflc = self.tracker = make_bmflc(bmflc, **options)
        self.estimator = TremorEstimator(self.plant, self.bmflc)
        if not (math.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain must be a non-negative number, got {gain!r}")
        self.gain = float(gain)

    def _needs_model(self):
        return self.estimate == "torque" or self.plant.exo is not None

    def _reset(self):
        super()._reset()
        self.estimator.reset()

    def tremor_estimate(self) -> np.ndarray | None:
        """The torque estimate with ``estimate="torque"``; None with ``estimate="motion"`` (whose BMFLC estimates
        the tremor's velocity, rad/s, not its torque).

        :returns: the tremor-band torque estimate (FE, RUD), N·m, of the last act(), or None.
        """
        return super().tremor_estimate() if self.estimate == "torque" else None

    def _act(self, obs, info):
        if self.estimate == "motion":
            return super()._act(obs, info)
        state = obs[:4]
        t = self._now(info)
        self._refresh(state)
        self.estimator.observe(t, state)
        tau = -self.gain * self.estimator.predict([t], "tremor")[0]
        if self.tremor_torque_limit is not None:
            tau = np.clip(tau, -self.tremor_torque_limit, self.tremor_torque_limit)
        action = self._to_action(tau - self.damping * state[2:])
        self.estimator.remember(state, action)
        return action


#: the tunable ranges of the WFLC family's gains (per sample; μ₀ normalised, see controllers.estimators)
_WFLC_TUNABLE = {"mu0": (1e-5, 2e-3, "rad/sample (normalised)"), "mu1": (1e-3, 0.05, "per sample")}
_KF_TUNABLE = {"q": (1e-7, 1e-2, "Q/R per sample")}


class WFLCCanceller(EstimatorCanceller):
    """The shared stage with a WFLC [Riviere1998] (``harmonics`` M, gains μ₀, μ₁, μ_b; ω₀ inside the diagnosed
    band of ``tremor_class``, or ``band`` Hz given explicitly).

    :param env: a wrist-gym env of the suppress task.
    :param tremor_class: the diagnosed class whose declared band the WFLC searches.
    :param band: (f_low, f_high), Hz, replacing the diagnosed band (None: the diagnosed one).
    :param harmonics: M, the number of harmonics of the fundamental modelled (1: the fundamental alone).
    :param mu0: the frequency update's gain μ₀ (normalised where ``normalized``).
    :param mu1: the amplitude update's gain μ₁.
    :param mub: the bias weight's gain μ_b.
    :param normalized: divide the frequency step by the input's running power (an amplitude-free μ₀).
    :param kwargs: :class:`EstimatorCanceller`'s (``tremor_damping``, ``damping``, ``highpass_hz``,
        ``tremor_torque_limit``) and :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``,
        ``model_params``, ``spread``).
    :raises ValueError: for an unknown tremor class, an invalid band or gain, or as :class:`EstimatorCanceller`.
    """

    name = "wflc"
    tunable = dict(EstimatorCanceller.tunable, **_WFLC_TUNABLE)

    def __init__(self, env: gymnasium.Env, tremor_class: str = "parkinsonian", band: Sequence[float] | None = None,
                 harmonics: int = 1, mu0: float = WFLC_DEFAULTS["mu0"], mu1: float = WFLC_DEFAULTS["mu1"],
                 mub: float = WFLC_DEFAULTS["mub"], normalized: bool = True, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.tracker = WFLC(_diagnosed(tremor_class, band, self.dt), self.dt, harmonics, mu0, mu1, mub,
                            normalized=normalized)


class WFLCKFCanceller(EstimatorCanceller):
    """The shared stage with a WFLC-KF [Gallego2010]: the WFLC's frequency, a Kalman filter's amplitudes.

    :param env: a wrist-gym env of the suppress task.
    :param tremor_class: the diagnosed class whose declared band the WFLC searches.
    :param band: (f_low, f_high), Hz, replacing the diagnosed band (None: the diagnosed one).
    :param harmonics: the number of harmonics of the fundamental modelled (1: the fundamental alone).
    :param mu0: the WFLC's frequency gain μ₀ (normalised where ``normalized``).
    :param mu1: the WFLC's amplitude gain μ₁.
    :param mub: the WFLC's bias gain μ_b.
    :param q: the Kalman filter's process-to-measurement noise ratio Q/R, per sample.
    :param p0: its initial covariance.
    :param normalized: divide the WFLC's frequency step by the input's running power.
    :param kwargs: :class:`EstimatorCanceller`'s (``tremor_damping``, ``damping``, ``highpass_hz``,
        ``tremor_torque_limit``) and :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``,
        ``model_params``, ``spread``).
    :raises ValueError: for an unknown tremor class, an invalid band or gain, or as :class:`EstimatorCanceller`.
    """

    name = "wflc-kf"
    tunable = dict(EstimatorCanceller.tunable, **_WFLC_TUNABLE, **_KF_TUNABLE)

    def __init__(self, env: gymnasium.Env, tremor_class: str = "parkinsonian", band: Sequence[float] | None = None,
                 harmonics: int = 1, mu0: float = WFLC_DEFAULTS["mu0"], mu1: float = WFLC_DEFAULTS["mu1"],
                 mub: float = WFLC_DEFAULTS["mub"], q: float = WFLC_KF_Q, p0: float = KF_DEFAULTS["p0"],
                 normalized: bool = True, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.tracker = WFLCKF(_diagnosed(tremor_class, band, self.dt), self.dt, harmonics, None, mu0, mu1, mub,
                              q, p0, normalized=normalized)


class EHWFLCKFCanceller(EstimatorCanceller):
    """The shared stage with an eHWFLC-KF after [Zhou2022] (``harmonics`` = 3: fundamental and two harmonics;
    what is assumed: :class:`controllers.estimators.EHWFLCKF`).

    :param env: a wrist-gym env of the suppress task.
    :param tremor_class: the diagnosed class whose declared band the fundamental is kept in.
    :param band: (f_low, f_high), Hz, replacing the diagnosed band (None: the diagnosed one).
    :param harmonics: the number of components, the fundamental and ``harmonics`` − 1 harmonics.
    :param mu0: the frequency update's gain μ₀ (normalised where ``normalized``).
    :param q: the Kalman filter's Q/R, per sample.
    :param p0: its initial covariance.
    :param normalized: divide the frequency step by the input's running power.
    :param kwargs: :class:`EstimatorCanceller`'s (``tremor_damping``, ``damping``, ``highpass_hz``,
        ``tremor_torque_limit``) and :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``,
        ``model_params``, ``spread``).
    :raises ValueError: for an unknown tremor class, an invalid band or gain, or as :class:`EstimatorCanceller`.
    """

    name = "ehwflc-kf"
    tunable = dict(EstimatorCanceller.tunable, mu0=_WFLC_TUNABLE["mu0"], **_KF_TUNABLE)

    def __init__(self, env: gymnasium.Env, tremor_class: str = "parkinsonian", band: Sequence[float] | None = None,
                 harmonics: int = 3, mu0: float = WFLC_DEFAULTS["mu0"], q: float = WFLC_KF_Q,
                 p0: float = KF_DEFAULTS["p0"], normalized: bool = True, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.tracker = EHWFLCKF(_diagnosed(tremor_class, band, self.dt), self.dt, harmonics, mu0, q, p0,
                                normalized=normalized)


class BMFLCKFCanceller(EstimatorCanceller):
    """The shared stage with a BMFLC-KF [Veluvolu2011]: the ``bmflc`` preset's grid over the diagnosed band of
    ``tremor_class`` (Δf 0.25 Hz Parkinsonian, 0.5 Hz essential; ``df`` overrides), a Kalman filter's weights.

    :param env: a wrist-gym env of the suppress task.
    :param tremor_class: the diagnosed class whose declared band the grid covers.
    :param band: (f_low, f_high), Hz, replacing the diagnosed band (None: the diagnosed one).
    :param df: the grid's spacing Δf, Hz (None: the class's BMFLC preset's).
    :param q: the Kalman filter's Q/R, per sample.
    :param p0: its initial covariance.
    :param kwargs: :class:`EstimatorCanceller`'s (``tremor_damping``, ``damping``, ``highpass_hz``,
        ``tremor_torque_limit``) and :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``,
        ``model_params``, ``spread``).
    :raises ValueError: for an unknown tremor class, an invalid band, spacing or gain, or as
        :class:`EstimatorCanceller`.
    """

    name = "bmflc-kf"
    tunable = dict(EstimatorCanceller.tunable, **_KF_TUNABLE)

    def __init__(self, env: gymnasium.Env, tremor_class: str = "parkinsonian", band: Sequence[float] | None = None,
                 df: float | None = None, q: float = KF_DEFAULTS["q"], p0: float = KF_DEFAULTS["p0"],
                 **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        band = _diagnosed(tremor_class, band, self.dt)
        df = BMFLC_PRESETS.get(tremor_class, (None, 0.25))[1] if df is None else df
        self.tracker = BMFLCKF(band, df, q, p0)


class BandImpedance(SuppressController):
    """A tremor-band impedance, no estimator: u = −B q̇ − G·BP(q̇), BP a causal band-pass of the sensed
    velocity over (``low_hz``, ``high_hz``): a 2nd-order Butterworth high-pass at ``low_hz`` then a 2nd-order
    Butterworth low-pass at ``high_hz`` (``highpass_only=True``: the high-pass alone). Both default (None) to
    the edges of the declared band of the diagnosed ``tremor_class``. ``damping`` B and ``gain`` G are N·m·s/rad; G's default is the
    estimator stage's tremor damping, so that the law is that stage with a fixed filter for an estimator.

    :param env: a wrist-gym env of the suppress task.
    :param damping: B, N·m·s/rad, a number or an (FE, RUD) pair.
    :param gain: G, N·m·s/rad, a number or an (FE, RUD) pair.
    :param tremor_class: the diagnosed class whose declared band gives the default edges.
    :param low_hz: the high-pass's cut-off, Hz (None: the band's low edge).
    :param high_hz: the low-pass's cut-off, Hz (None: the band's high edge).
    :param highpass_only: apply the high-pass alone.
    :param kwargs: :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``, ``model_params``,
        ``spread``).
    :raises ValueError: for an unknown tremor class, a negative or non-finite damping or gain, or edges that do
        not satisfy 0 < ``low_hz`` < ``high_hz`` < Nyquist.
    """

    name = "band-impedance"
    tunable = {"damping": (0.0, 2.0, "N·m·s/rad"), "gain": (0.0, 3.0, "N·m·s/rad"), "low_hz": (0.5, 8.0, "Hz"),
               "high_hz": (3.0, 20.0, "Hz")}

    def __init__(self, env: gymnasium.Env, damping: float | Sequence[float] = 0.1,
                 gain: float | Sequence[float] = TREMOR_DAMPING, tremor_class: str = "parkinsonian",
                 low_hz: float | None = None, high_hz: float | None = None, highpass_only: bool = False,
                 **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        band = diagnosed_band(tremor_class)
        self.damping = _positive(damping, "damping")
        self.gain = _positive(gain, "gain")
        self.low_hz = band[0] if low_hz is None else low_hz
        self.high_hz = None if highpass_only else (band[1] if high_hz is None else high_hz)
        if self.high_hz is not None:
            try:
                check_band((self.low_hz, self.high_hz), self.dt)
            except ValueError:
                raise ValueError(f"low_hz, high_hz must satisfy 0 < low_hz < high_hz < {0.5 / self.dt:g} Hz "
                                 f"(Nyquist), got low_hz={low_hz!r}, high_hz={high_hz!r}") from None
        fs = 1.0 / self.dt
        self._hp = Butterworth2(self.low_hz, fs, "highpass", channels=2, name="low_hz")
        self._lp = None if self.high_hz is None else Butterworth2(self.high_hz, fs, "lowpass", channels=2,
                                                                   name="high_hz")

    def _reset(self):
        super()._reset()
        self._hp.reset()
        if self._lp is not None:
            self._lp.reset()

    def _act(self, obs, info):
        state = obs[:4]
        self._refresh(state)
        velocity = state[2:]
        band = self._hp.step(velocity)
        if self._lp is not None:
            band = self._lp.step(band)
        return self._to_action(-self.damping * velocity - self.gain * band)


class LowpassPD(SuppressController):
    """u = −Kp (q − q̂_v) − Kd (q̇ − q̂̇_v), (q̂_v, q̂̇_v) the sensed (q, q̇) low-passed at ``cutoff_hz``.

    The low-pass is a causal 2nd-order Butterworth, started in its steady state.

    :param env: a wrist-gym env of the suppress task.
    :param kp: Kp, N·m/rad, a number or an (FE, RUD) pair.
    :param kd: Kd, N·m·s/rad, a number or a pair (None: 0.05·Kp).
    :param cutoff_hz: the low-pass's cut-off, Hz.
    :param kwargs: :class:`SuppressController`'s (``relinearize_hz``, ``exo_weight_compensation``, ``model_params``,
        ``spread``).
    :raises ValueError: for a negative or non-finite gain, an invalid cut-off, or as :class:`SuppressController`.
    """

    name = "pd-lowpass"
    tunable = {"kp": (0.0, 10.0, "N·m/rad"), "cutoff_hz": (0.5, 3.0, "Hz")}

    def __init__(self, env: gymnasium.Env, kp: float | Sequence[float] = 2.4595,
                 kd: float | Sequence[float] | None = None, cutoff_hz: float = 1.5, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.kp = _positive(kp, "kp")
        self.kd = _positive(0.05 * self.kp if kd is None else kd, "kd")
        self.filter = Butterworth2(cutoff_hz, 1.0 / self.dt, "lowpass", channels=4, start="steady", name="cutoff_hz")

    def _reset(self):
        super()._reset()
        self.filter.reset()

    def _act(self, obs, info):
        state = obs[:4]
        self._refresh(state)
        voluntary = self.filter.step(state)
        return self._to_action(-self.kp * (state[:2] - voluntary[:2]) - self.kd * (state[2:] - voluntary[2:]))
