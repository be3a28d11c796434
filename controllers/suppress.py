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
  and voluntary parts) as a known disturbance (the MPC paper's stated future work).

On TAWE-v1 each adds a feed-forward for the exoskeleton's own weight (the holding torque of the nominal
model with the exo minus that of the bare wrist: the device knows its own links, not the person's hand) and
maps wrist torques to the motors through J_u⁻ᵀ of the nominal model, refreshed at ``relinearize_hz``.

Tuning (the same procedure and budget for all, ``python -m studies.tune_suppress``): one main
gain per controller over 6 values on a log grid, on tuning seeds that the benchmark does not use; the chosen
value maximises the tremor-power reduction on hold + Parkinsonian subject to a voluntary distortion of at most
2° on quasiperiodic + Parkinsonian (both Wrist-v1); the defaults below are its result.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from wrist_gym.filters import Butterworth2, HighPass1
from wrist_gym.wrist import Wrist

from .base import Controller
from .bmflc import TremorEstimator, make_bmflc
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
    """Shared parts: the nominal plant, the exo-weight feed-forward and the map to the motors."""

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
    """u = −B q̇ (N·m·s/rad per axis), plus the exo-weight feed-forward on TAWE-v1."""

    name = "damping"

    def __init__(self, env: gymnasium.Env, damping: float | Sequence[float] = 0.4959, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.damping = _positive(damping, "damping")

    def _act(self, obs, info):
        self._refresh(obs[:4])
        return self._to_action(-self.damping * obs[2:4])


class BMFLCCanceller(SuppressController):
    """BMFLC on the sensed motion, no position feedback (``estimate="motion"``, default): each sensed angular
    velocity, high-passed (first order, ``highpass_hz`` = 1.5 Hz) to keep the voluntary velocity out, is
    tracked by a BMFLC over the tremor band; the device damps the *tremor part* of the motion only,
    u = −B q̂̇_tr (``tremor_damping`` B, N·m·s/rad). Voluntary motion below the band meets little resistance.

    ``estimate="torque"``: cancel the tremor part of the nominal model's one-step residual instead (the
    assist task's ``pd-bmflc`` estimator), u = −gain · d̂_tr. Kept for studies: with a reflexive person it
    is unstable — the residual holds the person's reflex torque, and cancelling it with the LMS's lag
    removes the reflex loop's damping near its 2–3 Hz resonance (measured: the hand leaves the ROM within 1 s
    even without tremor). ``damping`` adds plain viscous damping u −= B_v q̇ in either mode.
    """

    name = "bmflc"
    ESTIMATES = ("motion", "torque")

    def __init__(self, env: gymnasium.Env, bmflc: str = "parkinsonian", bmflc_kwargs: Mapping[str, Any] | None = None,
                 gain: float = 1.0, tremor_damping: float = 0.7696, damping: float = 0.0, estimate: str = "motion",
                 highpass_hz: float = 1.5, tremor_torque_limit: float | None = None, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        if tremor_torque_limit is not None and not (math.isfinite(tremor_torque_limit) and tremor_torque_limit > 0):
            raise ValueError(f"tremor_torque_limit must be a positive torque in N·m (or None: none), "
                             f"got {tremor_torque_limit!r}")
        self.tremor_torque_limit = None if tremor_torque_limit is None else float(tremor_torque_limit)
        if not (math.isfinite(highpass_hz) and highpass_hz >= 0):
            raise ValueError(f"highpass_hz must be a non-negative frequency in Hz (0: off), got {highpass_hz!r}")
        # first-order causal high-pass of the velocity before the BMFLC (0 = off): keeps the voluntary
        # velocity (0.2-2 Hz) out of the tremor weights; its phase lead is 18° at 3 Hz, 11° at 5 Hz
        self._highpass = HighPass1(highpass_hz, self.dt, start="steady", alpha="omega", name="highpass_hz") \
            if highpass_hz > 0 else None
        if estimate not in self.ESTIMATES:
            raise ValueError(f"unknown estimate {estimate!r}; valid: {', '.join(self.ESTIMATES)}")
        self.estimate = estimate
        self.damping = _positive(damping, "damping")
        self.tremor_damping = _positive(tremor_damping, "tremor_damping")
        # slow components absorb the voluntary torque in the torque residual; on the high-passed velocity they
        # are not needed, and adapting them destabilised the loop on quasiperiodic motion (measured)
        slow = VOLUNTARY_FREQUENCIES if estimate == "torque" else ()
        options = dict({"voluntary_frequencies": slow}, **(bmflc_kwargs or {}))
        self.bmflc = make_bmflc(bmflc, **options)
        self.estimator = TremorEstimator(self.plant, self.bmflc)
        if not (math.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain must be a non-negative number, got {gain!r}")
        self.gain = float(gain)

    def _needs_model(self):
        return self.estimate == "torque" or self.plant.exo is not None

    def _reset(self):
        super()._reset()
        self.estimator.reset()
        if self._highpass is not None:
            self._highpass.reset()

    def _high_pass(self, x):
        return x if self._highpass is None else self._highpass.step(x)

    def tremor_estimate(self) -> np.ndarray | None:
        """The torque estimate with ``estimate="torque"``; None with ``estimate="motion"`` (whose BMFLC estimates
        the tremor's velocity, rad/s, not its torque)."""
        return super().tremor_estimate() if self.estimate == "torque" else None

    def _act(self, obs, info):
        state = obs[:4]
        t = self._now(info)
        self._refresh(state)
        if self.estimate == "motion":
            self.bmflc.update(t, self._high_pass(state[2:]))
            tau = -self.tremor_damping * self.bmflc.predict([t], "tremor")[0]
        else:
            self.estimator.observe(t, state)
            tau = -self.gain * self.estimator.predict([t], "tremor")[0]
        if self.tremor_torque_limit is not None:
            tau = np.clip(tau, -self.tremor_torque_limit, self.tremor_torque_limit)
        action = self._to_action(tau - self.damping * state[2:])
        if self.estimate == "torque":
            self.estimator.remember(state, action)
        return action


class LowpassPD(SuppressController):
    """u = −Kp (q − q̂_v) − Kd (q̇ − q̂̇_v), (q̂_v, q̂̇_v) the sensed (q, q̇) low-passed at ``cutoff_hz``."""

    name = "pd-lowpass"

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
