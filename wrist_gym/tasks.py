"""Tasks of the wrist environments: what the person does, what the device observes, and what is rewarded.

The environment (:mod:`wrist_gym.envs.wrist_v0`) is the physics loop: actions, stepping, termination and
divergence. A task is an object of its own (dm_control's physics/task split):

* :class:`AssistTask` (``task="assist"``, the MPC paper's formulation): the person is passive; the tremor is a
  torque added at the joint; the exoskeleton is handed the voluntary reference ρ, ρ̇ in its observation and
  rewarded for tracking it (movement assistance). Bit-identical to the environments before tasks existed.
* :class:`SuppressTask` (``task="suppress"``): the person moves by their own muscles
  (:class:`wrist_gym.person.Person`) towards an intent ρ that the device does not see; the tremor is in the
  person's motor command. The observation holds what a worn device senses (encoder angles and velocities);
  the reward is minus the tremor-band motion, the effort and the resistance to the voluntary motion.

Ground truth (the tremor, the intent, the person's muscle torque) stays in ``info`` for metrics;
:func:`device_info` is the part of ``info`` a real device could know, which the benchmark hands to
controllers in ``suppress``.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from .person import Person, make_person_parameters

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    from wrist_gym.envs.wrist_v0 import WristEnv

TASKS = ("assist", "suppress")
#: info keys a device can know: its own clock and commands, and the simulation status
DEVICE_INFO_KEYS = ("time", "applied_torque", "unstable")
#: info keys that are ground truth (metrics only) in the suppress task
GROUND_TRUTH_KEYS = ("tremor_torque", "reference", "reference_velocity", "muscle_torque", "angles", "velocities")


def device_info(info: dict) -> dict:
    """The keys of ``info`` a worn device could know (``DEVICE_INFO_KEYS``); the rest is ground truth."""
    return {k: info[k] for k in DEVICE_INFO_KEYS if k in info}


def check_task(task: str) -> str:
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
    return task


def _weights(value, name, n):
    try:
        w = np.broadcast_to(np.asarray(value, float), (n,)).astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} non-negative finite weights, got {value!r}") from None
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"{name} must be {n} non-negative finite weights, got {value!r}")
    return w


class AssistTask:
    """Movement assistance (the MPC paper): track ρ; observation (q, q̇, ρ, ρ̇); reward −eᵀQe − uᵀRu."""

    name = "assist"
    observation_size = 8

    def __init__(self, tracking_weights: Sequence[float] = (200.0, 1000.0, 0.1, 0.1),
                 effort_weights: Sequence[float] = (0.4, 0.4)) -> None:
        self.tracking_weights = np.asarray(tracking_weights, float)
        self.effort_weights = np.asarray(effort_weights, float)
        if self.tracking_weights.shape != (4,) or self.effort_weights.shape != (2,):
            raise ValueError("tracking_weights needs 4 values (q1, q2, q̇1, q̇2), effort_weights 2 (FE, RUD)")
        self._tracking_w, self._effort_w = self.tracking_weights.tolist(), self.effort_weights.tolist()

    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(self.observation_size,), dtype=np.float64)

    def reset(self, env: WristEnv) -> None:
        pass

    def muscle_torque(self, env: WristEnv, k: int) -> list[float]:
        return env._tremor_list[k - env._block_start]

    def after_step(self, env: WristEnv) -> None:
        pass

    def reward(self, env: WristEnv) -> tuple[float, dict[str, float]]:
        k = env._step_index - env._block_start
        q1, q2, v1, v2 = env._state.tolist()
        r1, r2 = env._rho_list[k]
        w1, w2 = env._drho_list[k]
        w = self._tracking_w
        tracking = -(w[0] * (q1 - r1) ** 2 + w[1] * (q2 - r2) ** 2 + w[2] * (v1 - w1) ** 2 + w[3] * (v2 - w2) ** 2)
        u1, u2 = env._applied.tolist()
        r = self._effort_w
        effort = -(r[0] * u1 * u1 + r[1] * u2 * u2)
        return tracking + effort, {"reward_tracking": tracking, "reward_effort": effort}

    def zero_reward_terms(self) -> dict[str, float]:
        return {"reward_tracking": 0.0, "reward_effort": 0.0}

    def observe(self, env: WristEnv) -> np.ndarray:
        k = env._step_index - env._block_start
        obs = env._observation
        obs[:4] = env.sensed_state() if env._device_models else env._state
        if env.obs_noise.any():
            obs[:4] += env.obs_noise * env.np_random.standard_normal(4)
        obs[4:6] = env._rho[k]
        obs[6:8] = env._drho[k]
        return obs.copy()

    def info(self, env: WristEnv) -> dict[str, Any]:
        return {}


class _Biquad:
    """Causal second-order Butterworth section per axis (bilinear transform), for the per-step reward."""

    def __init__(self, cutoff, fs, kind):
        from scipy.signal import butter
        b, a = butter(2, cutoff / (fs / 2), btype=kind)
        self.b, self.a = b.tolist(), a.tolist()
        self.reset()

    def reset(self):
        self.z = [[0.0, 0.0], [0.0, 0.0]]

    def __call__(self, i, x):
        b, a, z = self.b, self.a, self.z[i]
        y = b[0] * x + z[0]
        z[0] = b[1] * x - a[1] * y + z[1]
        z[1] = b[2] * x - a[2] * y
        return y


class SuppressTask:
    """Tremor suppression with the person in the loop; see the module docstring and the env tables.

    Reward per step (true state, after the step):
    ``reward_tremor = −Σ W_t,i hp(q_i)²`` with hp a causal 2nd-order Butterworth high-pass at 2 Hz (the
    tremor-band motion), ``reward_effort = −Σ R_i u_i²`` (device torque, the env's ``effort_weights``), and
    ``reward_resistance = −Σ W_r,i lp(τ_i)²`` with lp the matching 2 Hz low-pass of the device's torque on
    the wrist (its voluntary-band part: what the person has to push against or is pushed by).
    """

    name = "suppress"
    observation_size = 4

    def __init__(self, effort_weights: Sequence[float] = (0.4, 0.4), tremor_weights: Sequence[float] = (1000.0, 1000.0),
                 resistance_weights: Sequence[float] = (4.0, 4.0), person_kwargs: Mapping[str, Any] | None = None,
                 band_split_hz: float = 2.0) -> None:
        self.effort_weights = _weights(effort_weights, "effort_weights", 2)
        self.tremor_weights = _weights(tremor_weights, "tremor_weights", 2)
        self.resistance_weights = _weights(resistance_weights, "resistance_weights", 2)
        self.person_params = make_person_parameters(**(person_kwargs or {}))
        if isinstance(band_split_hz, bool) or not isinstance(band_split_hz, (int, float)) \
                or not (math.isfinite(band_split_hz) and band_split_hz > 0):
            raise ValueError(f"band_split_hz must be a positive frequency in Hz, got {band_split_hz!r}")
        self.band_split_hz = float(band_split_hz)
        self._effort_w = self.effort_weights.tolist()
        self._tremor_w = self.tremor_weights.tolist()
        self._resistance_w = self.resistance_weights.tolist()
        self.person = None

    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(self.observation_size,), dtype=np.float64)

    def bind(self, env: WristEnv) -> None:
        """Build the person for this env (their internal model is their own wrist, without any device)."""
        self.person = Person(env.wrist.reference_model(), env.control_dt, self.person_params)
        fs = 1.0 / env.control_dt
        if not self.band_split_hz < fs / 2:
            raise ValueError(f"band_split_hz must be below the control rate's Nyquist frequency {fs / 2:g} Hz, got "
                             f"{self.band_split_hz!r}")
        self._high = _Biquad(self.band_split_hz, fs, "high")
        self._low = _Biquad(self.band_split_hz, fs, "low")
        self._muscle = np.zeros(2)

    def reset(self, env: WristEnv) -> None:
        self._high.reset()
        self._low.reset()
        state = env._state
        intended = [*env._rho_list[0], *env._drho_list[0]]
        self.person.reset(state, intended, env.reference)
        self._muscle[:] = self.person.torque

    def muscle_torque(self, env: WristEnv, k: int) -> np.ndarray | list[float]:
        j = k - env._block_start
        rho, drho = env._rho_list[j], env._drho_list[j]
        torque = self.person.step(k, env._state, (rho[0], rho[1], drho[0], drho[1]), env._tremor_list[j])
        self._muscle[:] = torque
        return torque

    def after_step(self, env: WristEnv) -> None:
        pass

    def reward(self, env: WristEnv) -> tuple[float, dict[str, float]]:
        q1, q2 = float(env._state[0]), float(env._state[1])
        h1, h2 = self._high(0, q1), self._high(1, q2)
        tau = env._wrist_torque()
        l1, l2 = self._low(0, float(tau[0])), self._low(1, float(tau[1]))
        u1, u2 = env._applied.tolist()
        wt, wr, r = self._tremor_w, self._resistance_w, self._effort_w
        tremor = -(wt[0] * h1 * h1 + wt[1] * h2 * h2)
        resistance = -(wr[0] * l1 * l1 + wr[1] * l2 * l2)
        effort = -(r[0] * u1 * u1 + r[1] * u2 * u2)
        return tremor + effort + resistance, {"reward_tremor": tremor, "reward_effort": effort,
                                              "reward_resistance": resistance}

    def zero_reward_terms(self) -> dict[str, float]:
        return {"reward_tremor": 0.0, "reward_effort": 0.0, "reward_resistance": 0.0}

    def observe(self, env: WristEnv) -> np.ndarray:
        obs = np.array(env.sensed_state(), float) if env._device_models else env._state.copy()
        if env.obs_noise.any():
            obs += env.obs_noise * env.np_random.standard_normal(4)
        return obs

    def info(self, env: WristEnv) -> dict[str, Any]:
        # (the env's info["tremor_torque"] is the tremor signal of the step just taken: here in the command)
        return {"muscle_torque": self._muscle.copy()}


def make_task(task: str, *, tracking_weights: Sequence[float], effort_weights: Sequence[float],
              tremor_weights: Sequence[float], resistance_weights: Sequence[float],
              person_kwargs: Mapping[str, Any] | None) -> AssistTask | SuppressTask:
    check_task(task)
    if task == "assist":
        if person_kwargs:
            raise ValueError("person_kwargs needs task='suppress' (in 'assist' the person is passive)")
        return AssistTask(tracking_weights, effort_weights)
    return SuppressTask(effort_weights, tremor_weights, resistance_weights, person_kwargs)
