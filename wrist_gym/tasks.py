"""Tasks of the wrist environments: what the person does, what the device observes, and what is rewarded.

The plant is :class:`wrist_gym.physics.WristPhysics` (model, streams, devices, state, divergence); the env
(:mod:`wrist_gym.envs.wrist`) owns the action rule and the seeding. A task is an object of its own
(dm_control's physics/task split) that computes the muscle torque, observation, reward and termination from the
physics' public API only:

* :class:`AssistTask` (``task="assist"``, the MPC paper's formulation): the person is passive; the tremor is a
  torque added at the joint; the exoskeleton is handed the voluntary reference ρ, ρ̇ in its observation and
  rewarded for tracking it (movement assistance). Bit-identical to the environments before tasks existed.
* :class:`SuppressTask` (``task="suppress"``): the person moves by their own muscles
  (:class:`wrist_gym.person.Person`) towards an intent ρ that the device does not see; the tremor is in the
  person's motor command. The observation holds what a worn device senses (encoder angles and velocities);
  the reward is minus the tremor-band motion, the effort and the resistance to the voluntary motion.

Each task has a batched form, ``task.batched(tasks)``, over N envs stepped together by a
:class:`wrist_gym.physics.PhysicsBatch` (arrays with a leading N axis; bitwise the N tasks' own results):
the vector env (:mod:`wrist_gym.vector`) is that batch plus these methods.

Ground truth (the tremor, the intent, the person's muscle torque) stays in ``info`` for metrics;
:func:`device_info` is the part of ``info`` a real device could know, which the benchmark hands to
controllers in ``suppress``.
"""
from __future__ import annotations

import itertools
import math
import operator
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from .filters import Butterworth2
from .person import Person, PersonBatch, make_person_parameters
from .physics import ROM_HIGH, ROM_LOW

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from typing import Any

    from wrist_gym.physics import PhysicsBatch, WristPhysics

TASKS = ("assist", "suppress")
#: info keys a device can know: its own clock and commands, and the simulation status
DEVICE_INFO_KEYS = ("time", "applied_torque", "unstable")
#: info keys that are ground truth (metrics only) in the suppress task
GROUND_TRUTH_KEYS = ("tremor_torque", "reference", "reference_velocity", "muscle_torque", "angles", "velocities")


def device_info(info: dict) -> dict:
    """The keys of ``info`` a worn device could know (``DEVICE_INFO_KEYS``); the rest is ground truth.

    The benchmark hands this part of ``info`` to controllers in the suppress task, so that they see only what a
    real device would.

    :param info: an env's ``info`` dict.
    :returns: the entries of ``info`` under ``DEVICE_INFO_KEYS`` that it has.
    """
    return {k: info[k] for k in DEVICE_INFO_KEYS if k in info}


def check_task(task: str) -> str:
    """Check that ``task`` names a task (``TASKS``).

    :param task: the task's name, ``"assist"`` or ``"suppress"``.
    :returns: ``task`` itself.
    :raises ValueError: for a name not in ``TASKS``.
    """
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


def _pow2(array):
    """``x ** 2`` elementwise exactly as Python floats do it (libm pow, which is not always x * x)."""
    return np.fromiter(map(operator.pow, array.ravel().tolist(), itertools.repeat(2)), float,
                       array.size).reshape(array.shape)


class _Task:
    """What both tasks share: the observation noise and the termination rule (q outside the ROM by more than
    ``termination_margin`` rad, on a step that did not diverge)."""

    name = ""
    observation_size = 0

    def __init__(self, obs_noise: Sequence[float] | float = 0.0, termination_margin: float = 0.2) -> None:
        self.obs_noise = np.broadcast_to(np.asarray(obs_noise, float), (4,)).copy()
        self.termination_margin = float(termination_margin)
        low, high, margin = ROM_LOW.tolist(), ROM_HIGH.tolist(), self.termination_margin
        self._end_low = [low[0] - margin, low[1] - margin]
        self._end_high = [high[0] + margin, high[1] + margin]

    @property
    def termination_bounds(self) -> tuple[list[float], list[float]]:
        """(low, high) of (q1, q2) beyond which an episode terminates: the ROM widened by the margin, rad."""
        return self._end_low, self._end_high

    @property
    def obs_noise(self) -> np.ndarray:
        """Observation noise std of (q1, q2, q̇1, q̇2), rad and rad/s (read-only: assign a new value to change it)."""
        return self._obs_noise

    @obs_noise.setter
    def obs_noise(self, value: np.ndarray) -> None:
        noise = np.broadcast_to(np.asarray(value, float), (4,)).copy()
        noise.flags.writeable = False        # set through this setter only (it keeps the flag of the hot path)
        self._obs_noise, self._noise_on = noise, bool(noise.any())

    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(self.observation_size,), dtype=np.float64)

    def bind(self, physics: WristPhysics) -> None:
        """Prepare for this plant (called at construction and when the plant's model changes)."""

    def terminated(self, physics: WristPhysics) -> bool:
        if physics.unstable:
            return False
        state = physics.state
        q1, q2 = float(state[0]), float(state[1])
        low, high = self._end_low, self._end_high
        return not (low[0] <= q1 <= high[0] and low[1] <= q2 <= high[1])

    def _noisy(self, obs, rng):
        noise = self._obs_noise
        if self._noise_on:
            obs[:4] += noise * rng.standard_normal(4)

    @classmethod
    def batched(cls, tasks: Sequence[_Task]) -> TaskBatch:
        """The batched form of these tasks (one per env, of this class)."""
        return TaskBatch(tasks)


class TaskBatch:
    """N tasks over a :class:`wrist_gym.physics.PhysicsBatch`: each method acts on the batch's rows stepped
    (``batch.rows``) and returns arrays with a leading axis over them. This generic form calls each task's own
    method; :class:`AssistTaskBatch` and :class:`SuppressTaskBatch` vectorise. ``rng(i)`` is env i's generator
    (its observation noise).

    :param tasks: the tasks, one per env of the batch, in the batch's order (all of one class).
    """

    def __init__(self, tasks: Sequence[_Task]) -> None:
        self.tasks = list(tasks)
        n = len(self.tasks)
        self._end_low = np.array([t.termination_bounds[0] for t in self.tasks]).reshape(n, 2)
        self._end_high = np.array([t.termination_bounds[1] for t in self.tasks]).reshape(n, 2)

    def refresh(self, i: int) -> None:
        """Take task i's settings after its env's reset (e.g. a randomised observation noise).

        The generic batch reads each task's settings when it calls it, so there is nothing to take here.

        :param i: the env's index in the batch.
        """

    def store(self, i: int) -> None:
        """Write the batch's state of env i back into its task (before the env's own reset reads it).

        The generic batch steps the tasks themselves, so there is nothing to write.

        :param i: the env's index in the batch.
        """

    def _noisy_sensed(self, batch: PhysicsBatch, rng: Callable[[int], np.random.Generator]) -> np.ndarray:
        """The sensed state of each stepped row plus the task's observation noise (``self._noise``, the (N, 4)
        standard deviations a subclass keeps; each env's draws from its own generator, as the scalar task's).

        :param batch: the physics of the N envs.
        :param rng: ``rng(i)`` is env i's generator, for its observation noise.
        :returns: an (n, 4) array over the rows stepped.
        """
        rows = batch.rows
        observations = batch.sensed_state()
        noise = self._noise[batch.sel]
        noisy = noise.any(axis=1)
        if noisy.any():
            draws = np.zeros((len(rows), 4))
            for row in np.flatnonzero(noisy).tolist():
                draws[row] = rng(rows[row]).standard_normal(4)
            observations[noisy] += noise[noisy] * draws[noisy]
        return observations

    def muscle_torque(self, batch: PhysicsBatch) -> np.ndarray:
        """Each stepped row's muscle torque for the step about to be taken (the task's own method, per env).

        :param batch: the physics of the N envs.
        :returns: an (n, 2) array over the rows stepped, (FE, RUD) N·m.
        """
        tasks, physics = self.tasks, batch.physics
        return np.array([tasks[i].muscle_torque(physics[i]) for i in batch.rows], float).reshape(-1, 2)

    def reward(self, batch: PhysicsBatch) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Each stepped row's reward and reward terms after the step (the task's own method, per env).

        :param batch: the physics of the N envs.
        :returns: the rewards, an (n,) array over the rows stepped, and each reward term's (n,) array by name.
        """
        tasks, physics = self.tasks, batch.physics
        results = [tasks[i].reward(physics[i]) for i in batch.rows]
        terms = {key: np.array([r[1][key] for r in results], float) for key in self.tasks[0].zero_reward_terms()}
        return np.array([r[0] for r in results], float), terms

    def terminated(self, batch: PhysicsBatch) -> np.ndarray:
        """The termination rule of the tasks (q outside the ROM by more than the margin, on a step that did not
        diverge), for the rows stepped.

        :param batch: the physics of the N envs.
        :returns: an (n,) bool array over the rows stepped.
        """
        sel = batch.sel
        q = batch.state[sel, :2]
        inside = ((self._end_low[sel] <= q) & (q <= self._end_high[sel])).all(axis=1)
        return ~batch.unstable[sel] & ~inside

    def observe(self, batch: PhysicsBatch, rng: Callable[[int], np.random.Generator]) -> np.ndarray:
        """Each stepped row's observation (the task's own method, per env).

        :param batch: the physics of the N envs.
        :param rng: ``rng(i)`` is env i's generator, for its observation noise.
        :returns: an (n, observation_size) array over the rows stepped.
        """
        tasks, physics = self.tasks, batch.physics
        size = self.tasks[0].observation_size
        return np.array([tasks[i].observe(physics[i], rng(i)) for i in batch.rows], float).reshape(-1, size)

    def info(self, batch: PhysicsBatch) -> dict[str, np.ndarray]:
        """The tasks' own ``info`` entries for the rows stepped, stacked by key.

        :param batch: the physics of the N envs.
        :returns: each key's values stacked over the rows stepped (empty where the tasks add none).
        """
        tasks, physics = self.tasks, batch.physics
        infos = [tasks[i].info(physics[i]) for i in batch.rows]
        if not infos or not infos[0]:
            return {}
        return {key: np.array([info[key] for info in infos]) for key in infos[0]}


class AssistTask(_Task):
    """Movement assistance (the MPC paper): track ρ; observation (q, q̇, ρ, ρ̇); reward −eᵀQe − uᵀRu.

    The person is passive: the tremor is a torque added at the joint, and the device is handed the voluntary
    reference in its observation. The reward is the MPC paper's stage cost [Samal2023], negated, on the true state.

    :param tracking_weights: Q, the weights of the tracking errors of (q1, q2, q̇1, q̇2).
    :param effort_weights: R, the weights of the squared device torques on (FE, RUD).
    :param obs_noise: the observation noise std of (q1, q2, q̇1, q̇2), rad and rad/s (a number: all four).
    :param termination_margin: how far q may leave the ROM before the episode terminates, rad.
    :raises ValueError: for ``tracking_weights`` not of 4 values or ``effort_weights`` not of 2.
    """

    name = "assist"
    observation_size = 8

    def __init__(self, tracking_weights: Sequence[float] = (200.0, 1000.0, 0.1, 0.1),
                 effort_weights: Sequence[float] = (0.4, 0.4), obs_noise: Sequence[float] | float = 0.0,
                 termination_margin: float = 0.2) -> None:
        super().__init__(obs_noise, termination_margin)
        self.tracking_weights = np.asarray(tracking_weights, float)
        self.effort_weights = np.asarray(effort_weights, float)
        if self.tracking_weights.shape != (4,) or self.effort_weights.shape != (2,):
            raise ValueError("tracking_weights needs 4 values (q1, q2, q̇1, q̇2), effort_weights 2 (FE, RUD)")
        self._tracking_w, self._effort_w = self.tracking_weights.tolist(), self.effort_weights.tolist()
        self._observation = np.zeros(8)

    def reset(self, physics: WristPhysics) -> None:
        """Start an episode: nothing to reset (the assist task keeps no state between steps).

        :param physics: the plant, just reset.
        """
        pass

    def muscle_torque(self, physics: WristPhysics) -> list[float]:
        """The person is passive: the tremor torque of the step about to be taken.

        :param physics: the plant.
        :returns: the tremor torque (FE, RUD), N·m.
        """
        return physics.tremor_at(physics.step_index)

    def reward(self, physics: WristPhysics) -> tuple[float, dict[str, float]]:
        """The reward of the step just taken: ``reward_tracking + reward_effort`` on the true state.

        :param physics: the plant, after the step.
        :returns: the reward and its terms (``reward_tracking``, ``reward_effort``).
        """
        q1, q2, v1, v2 = physics.state.tolist()
        (r1, r2), (w1, w2) = physics.reference_sample()
        w = self._tracking_w
        tracking = -(w[0] * (q1 - r1) ** 2 + w[1] * (q2 - r2) ** 2 + w[2] * (v1 - w1) ** 2 + w[3] * (v2 - w2) ** 2)
        u1, u2 = physics.applied_torque.tolist()
        r = self._effort_w
        effort = -(r[0] * u1 * u1 + r[1] * u2 * u2)
        return tracking + effort, {"reward_tracking": tracking, "reward_effort": effort}

    def zero_reward_terms(self) -> dict[str, float]:
        """The reward terms at zero (the ``info`` of ``reset``).

        :returns: ``reward_tracking`` and ``reward_effort``, both 0.
        """
        return {"reward_tracking": 0.0, "reward_effort": 0.0}

    def observe(self, physics: WristPhysics, rng: np.random.Generator) -> np.ndarray:
        """The observation (q1, q2, q̇1, q̇2, ρ1, ρ2, ρ̇1, ρ̇2): the sensed state with the observation noise, and the
        voluntary reference.

        :param physics: the plant.
        :param rng: the generator of the observation noise.
        :returns: the (8,) observation, a new array.
        """
        rho, drho = physics.reference_sample()
        if physics.sensors.ideal and not self._noise_on:      # the state as it is: one new array
            return np.array(physics.state.tolist() + rho + drho)
        obs = self._observation
        obs[:4] = physics.sensed_state()
        self._noisy(obs, rng)
        obs[4:6] = rho
        obs[6:8] = drho
        return obs.copy()

    def info(self, physics: WristPhysics) -> dict[str, Any]:
        """The task's own ``info`` entries: none (the env's info has everything of the assist task).

        :param physics: the plant.
        :returns: an empty dict.
        """
        return {}

    @classmethod
    def batched(cls, tasks: Sequence[AssistTask]) -> AssistTaskBatch:
        """The vectorised batch of these tasks.

        :param tasks: the assist tasks, one per env.
        :returns: their :class:`AssistTaskBatch`.
        """
        return AssistTaskBatch(tasks)


class AssistTaskBatch(TaskBatch):
    """:class:`AssistTask` over N envs, vectorised: the same IEEE operations in the same order as the scalar
    methods (``x ** 2`` through ``operator.pow``, libm's ``pow``), so the same bits.

    :param tasks: the assist tasks, one per env of the batch, in the batch's order.
    """

    def __init__(self, tasks: Sequence[AssistTask]) -> None:
        super().__init__(tasks)
        n = len(self.tasks)
        self._tracking = np.array([t.tracking_weights for t in self.tasks], float).reshape(n, 4)
        self._effort = np.array([t.effort_weights for t in self.tasks], float).reshape(n, 2)
        self._noise = np.zeros((n, 4))
        for i in range(n):
            self.refresh(i)

    def refresh(self, i: int) -> None:
        """Take task i's observation noise after its env's reset (it may have been randomised).

        :param i: the env's index in the batch.
        """
        self._noise[i] = self.tasks[i].obs_noise

    def muscle_torque(self, batch: PhysicsBatch) -> np.ndarray:
        """The tremor torque of each stepped row (the person is passive).

        :param batch: the physics of the N envs.
        :returns: an (n, 2) array over the rows stepped, (FE, RUD) N·m.
        """
        return batch.tremor[batch.sel]

    def reward(self, batch: PhysicsBatch) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """:meth:`AssistTask.reward` of each stepped row, vectorised (the same bits).

        :param batch: the physics of the N envs.
        :returns: the rewards, an (n,) array over the rows stepped, and ``reward_tracking``, ``reward_effort``.
        """
        sel = batch.sel
        # term by term in AssistTask.reward's order: w_i (e_i ** 2) summed left to right, r_i u_i u_i
        e = _pow2(batch.state[sel] - batch.reference[sel]) * self._tracking[sel]
        tracking = -(e[:, 0] + e[:, 1] + e[:, 2] + e[:, 3])
        u = batch.applied[sel]
        uu = self._effort[sel] * u * u
        effort = -(uu[:, 0] + uu[:, 1])
        return tracking + effort, {"reward_tracking": tracking, "reward_effort": effort}

    def observe(self, batch: PhysicsBatch, rng: Callable[[int], np.random.Generator]) -> np.ndarray:
        """:meth:`AssistTask.observe` of each stepped row, vectorised (each env's noise from its own generator).

        :param batch: the physics of the N envs.
        :param rng: ``rng(i)`` is env i's generator, for its observation noise.
        :returns: an (n, 8) array over the rows stepped.
        """
        observations = np.empty((len(batch.rows), 8))
        observations[:, :4] = self._noisy_sensed(batch, rng)
        observations[:, 4:] = batch.reference[batch.sel]
        return observations

    def info(self, batch: PhysicsBatch) -> dict[str, np.ndarray]:
        """The tasks' own ``info`` entries: none.

        :param batch: the physics of the N envs.
        :returns: an empty dict.
        """
        return {}


class SuppressTask(_Task):
    """Tremor suppression with the person in the loop; see the module docstring and the env tables.

    Reward per step (true state, after the step):
    ``reward_tremor = −Σ W_t,i hp(q_i)²`` with hp a causal 2nd-order Butterworth high-pass at 2 Hz (the
    tremor-band motion), ``reward_effort = −Σ R_i u_i²`` (device torque, the env's ``effort_weights``), and
    ``reward_resistance = −Σ W_r,i lp(τ_i)²`` with lp the matching 2 Hz low-pass of the device's torque on
    the wrist (its voluntary-band part: what the person has to push against or is pushed by).
    Its batched form (:class:`SuppressTaskBatch`) repeats these methods over arrays (the persons as one
    :class:`wrist_gym.person.PersonBatch`).

    :param effort_weights: R, the weights of the squared device torques on (FE, RUD).
    :param tremor_weights: W_t, the weights of the squared tremor-band motion of (q1, q2).
    :param resistance_weights: W_r, the weights of the squared voluntary-band device torque on (FE, RUD).
    :param person_kwargs: overrides of the person's constants (:func:`wrist_gym.person.make_person_parameters`).
    :param band_split_hz: the cutoff between the voluntary and the tremor band, Hz.
    :param obs_noise: the observation noise std of (q1, q2, q̇1, q̇2), rad and rad/s (a number: all four).
    :param termination_margin: how far q may leave the ROM before the episode terminates, rad.
    :raises ValueError: for weights that are not 2 non-negative finite numbers, an unknown or out-of-range person
        parameter, or a ``band_split_hz`` that is not a positive frequency.
    """

    name = "suppress"
    observation_size = 4

    def __init__(self, effort_weights: Sequence[float] = (0.4, 0.4), tremor_weights: Sequence[float] = (1000.0, 1000.0),
                 resistance_weights: Sequence[float] = (4.0, 4.0), person_kwargs: Mapping[str, Any] | None = None,
                 band_split_hz: float = 2.0, obs_noise: Sequence[float] | float = 0.0,
                 termination_margin: float = 0.2) -> None:
        super().__init__(obs_noise, termination_margin)
        self.effort_weights = _weights(effort_weights, "effort_weights", 2)
        self.tremor_weights = _weights(tremor_weights, "tremor_weights", 2)
        self.resistance_weights = _weights(resistance_weights, "resistance_weights", 2)
        self.person_kwargs = dict(person_kwargs or {})
        self.person_params = make_person_parameters(**self.person_kwargs)      # checked now, re-made in bind
        if isinstance(band_split_hz, bool) or not isinstance(band_split_hz, (int, float)) \
                or not (math.isfinite(band_split_hz) and band_split_hz > 0):
            raise ValueError(f"band_split_hz must be a positive frequency in Hz, got {band_split_hz!r}")
        self.band_split_hz = float(band_split_hz)
        self._effort_w = self.effort_weights.tolist()
        self._tremor_w = self.tremor_weights.tolist()
        self._resistance_w = self.resistance_weights.tolist()
        self.person = None

    def bind(self, physics: WristPhysics) -> None:
        """Build the person for this plant (their internal model is their own wrist, without any device).

        :param physics: the plant.
        :raises ValueError: for a ``band_split_hz`` not below the control rate's Nyquist frequency.
        """
        kwargs = dict(self.person_kwargs)
        kwargs.setdefault("preset", "human" if physics.wrist.hand == "human" else "paper")   # tuned for the hand
        self.person_params = make_person_parameters(**kwargs)
        self.person = Person(physics.wrist.reference_model(), physics.control_dt, self.person_params)
        fs = 1.0 / physics.control_dt
        if not self.band_split_hz < fs / 2:
            raise ValueError(f"band_split_hz must be below the control rate's Nyquist frequency {fs / 2:g} Hz, got "
                             f"{self.band_split_hz!r}")
        self._high = Butterworth2(self.band_split_hz, fs, "highpass", channels=2, name="band_split_hz")
        self._low = Butterworth2(self.band_split_hz, fs, "lowpass", channels=2, name="band_split_hz")
        self._muscle = np.zeros(2)

    def reset(self, physics: WristPhysics) -> None:
        """Start an episode: the band filters from rest, the person's muscles holding the initial posture.

        :param physics: the plant, just reset.
        """
        self._high.reset()
        self._low.reset()
        rho, drho = physics.reference_sample(0)
        self.person.reset(physics.state, [*rho, *drho], physics.reference, getattr(physics, "person_rng", None))
        self._muscle[:] = self.person.torque

    def muscle_torque(self, physics: WristPhysics) -> np.ndarray | list[float]:
        """The person's command (intent tracking plus the tremor in it) for the step about to be taken.

        :param physics: the plant.
        :returns: the net muscle torque (FE, RUD), N·m.
        """
        k = physics.step_index
        rho, drho = physics.reference_sample(k)
        torque = self.person.step(k, physics.state, (rho[0], rho[1], drho[0], drho[1]), physics.tremor_at(k))
        self._muscle[:] = torque
        return torque

    def reward(self, physics: WristPhysics) -> tuple[float, dict[str, float]]:
        """The reward of the step just taken (see the class docstring); steps the band filters, so once per step.

        :param physics: the plant, after the step.
        :returns: the reward and its terms (``reward_tremor``, ``reward_effort``, ``reward_resistance``).
        """
        state = physics.state
        q1, q2 = float(state[0]), float(state[1])
        h1, h2 = self._high.step_channel(0, q1), self._high.step_channel(1, q2)
        tau = physics.wrist_torque()
        l1, l2 = self._low.step_channel(0, float(tau[0])), self._low.step_channel(1, float(tau[1]))
        u1, u2 = physics.applied_torque.tolist()
        wt, wr, r = self._tremor_w, self._resistance_w, self._effort_w
        tremor = -(wt[0] * h1 * h1 + wt[1] * h2 * h2)
        resistance = -(wr[0] * l1 * l1 + wr[1] * l2 * l2)
        effort = -(r[0] * u1 * u1 + r[1] * u2 * u2)
        return tremor + effort + resistance, {"reward_tremor": tremor, "reward_effort": effort,
                                              "reward_resistance": resistance}

    def zero_reward_terms(self) -> dict[str, float]:
        """The reward terms at zero (the ``info`` of ``reset``).

        :returns: ``reward_tremor``, ``reward_effort`` and ``reward_resistance``, all 0.
        """
        return {"reward_tremor": 0.0, "reward_effort": 0.0, "reward_resistance": 0.0}

    def observe(self, physics: WristPhysics, rng: np.random.Generator) -> np.ndarray:
        """The observation (q1, q2, q̇1, q̇2) as the worn device senses it, with the observation noise.

        :param physics: the plant.
        :param rng: the generator of the observation noise.
        :returns: the (4,) observation.
        """
        obs = np.array(physics.sensed_state(), float)
        if self._noise_on:
            self._noisy(obs, rng)
        return obs

    def info(self, physics: WristPhysics) -> dict[str, Any]:
        """The task's own ``info`` entries: ``muscle_torque``, the person's command of the step just taken
        (ground truth, for metrics).

        :param physics: the plant.
        :returns: ``{"muscle_torque": (FE, RUD) N·m}``.
        """
        # (the env's info["tremor_torque"] is the tremor signal of the step just taken: here in the command)
        if self.person.extended:        # the human preset: also the muscles' effort (Σ a², co-contraction's cost)
            return {"muscle_torque": self._muscle.copy(), "muscle_effort": self.person.effort}
        return {"muscle_torque": self._muscle.copy()}

    @classmethod
    def batched(cls, tasks: Sequence[SuppressTask]) -> SuppressTaskBatch:
        """The vectorised batch of these tasks.

        :param tasks: the suppress tasks, one per env.
        :returns: their :class:`SuppressTaskBatch`.
        """
        return SuppressTaskBatch(tasks)


class SuppressTaskBatch(TaskBatch):
    """:class:`SuppressTask` over N envs, vectorised: the persons stepped as one :class:`wrist_gym.person.PersonBatch`,
    the band filters and the reward over arrays, the same IEEE operations in the same order as the scalar methods
    (so the same bits). While the batch steps them, it holds the persons' reflex state and the filters' state
    (:meth:`refresh` takes them after an env's reset). Persons whose steps differ in structure (delays,
    mechanisms) are stepped one by one, as the generic :class:`TaskBatch` does.

    :param tasks: the suppress tasks, one per env of the batch, in the batch's order.
    """

    def __init__(self, tasks: Sequence[SuppressTask]) -> None:
        super().__init__(tasks)
        n = len(self.tasks)
        persons = [t.person for t in self.tasks]
        self.persons = PersonBatch(persons) if PersonBatch.batchable(persons) else None
        self.extended = bool(persons[0].extended)
        self._weights = np.zeros((n, 6))               # W_t, W_r, R
        self._filters = np.zeros((n, 2, 5))            # (b0, b1, b2, a1, a2) of the high- and the low-pass
        self._z_high, self._z_low = np.zeros((n, 2, 2)), np.zeros((n, 2, 2))      # (env, channel, state)
        self._noise = np.zeros((n, 4))
        self.muscle = np.zeros((n, 2))
        for i in range(n):
            self.refresh(i)

    def refresh(self, i: int) -> None:
        """Take task i's settings and state after its env's reset (its person, filters and noise).

        :param i: the env's index in the batch.
        """
        task = self.tasks[i]
        self._weights[i] = task._tremor_w + task._resistance_w + task._effort_w
        for row, (filt, z) in enumerate(((task._high, self._z_high), (task._low, self._z_low))):
            self._filters[i, row] = filt.b + filt.a[1:]
            z[i] = filt._z                             # (the task's filters start from zero)
        self._noise[i] = task.obs_noise
        self.muscle[i] = task._muscle
        if self.persons is not None:
            persons = self.persons.persons
            if PersonBatch.batchable(persons[:i] + [task.person] + persons[i + 1:]):
                self.persons.load(i, task.person)
            else:                            # a person of another structure: from now on each steps alone
                for j in range(len(persons)):
                    if j != i:
                        self.persons.store(j)
                self.persons = None

    def store(self, i: int) -> None:
        """Write env i's person and filter state back into its task (before the env's own reset reads them: the
        reset's info has the person's last effort).

        :param i: the env's index in the batch.
        """
        task = self.tasks[i]
        task._high._z, task._low._z = self._z_high[i].tolist(), self._z_low[i].tolist()
        task._muscle[:] = self.muscle[i]
        if self.persons is not None:
            self.persons.store(i)

    @property
    def num_envs(self) -> int:
        """The number of envs (tasks) in the batch."""
        return len(self.tasks)

    def muscle_torque(self, batch: PhysicsBatch) -> np.ndarray:
        """:meth:`SuppressTask.muscle_torque` of each stepped row (the persons as one batch).

        :param batch: the physics of the N envs.
        :returns: an (n, 2) array over the rows stepped, (FE, RUD) N·m.
        """
        sel, rows = batch.sel, batch.rows
        if self.persons is None:
            torque = super().muscle_torque(batch)
        else:
            torque = self.persons.step(rows, sel, batch.steps[sel], batch.state[sel], batch.intended[sel],
                                       batch.tremor[sel])
        self.muscle[sel] = torque
        return torque

    def _band(self, z, coefficients, x):
        """Butterworth2.step_channel of both channels of each row: y = b0 x + z0, z0 = b1 x − a1 y + z1,
        z1 = b2 x − a2 y."""
        b0, b1, b2, a1, a2 = (coefficients[:, i, None] for i in range(5))
        y = b0 * x + z[:, :, 0]
        z[:, :, 0] = b1 * x - a1 * y + z[:, :, 1]
        z[:, :, 1] = b2 * x - a2 * y
        return y

    def reward(self, batch: PhysicsBatch) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """:meth:`SuppressTask.reward` of each stepped row, vectorised (the same bits); steps the band filters.

        :param batch: the physics of the N envs.
        :returns: the rewards, an (n,) array over the rows stepped, and ``reward_tremor``, ``reward_effort``,
            ``reward_resistance``.
        """
        sel = batch.sel
        filters = self._filters[sel]
        z_high, z_low = self._z_high[sel], self._z_low[sel]
        h = self._band(z_high, filters[:, 0], batch.state[sel, :2])
        low = self._band(z_low, filters[:, 1], batch.wrist_torque())
        self._z_high[sel], self._z_low[sel] = z_high, z_low
        u = batch.applied[sel]
        w = self._weights[sel]
        tremor = -(w[:, 0] * h[:, 0] * h[:, 0] + w[:, 1] * h[:, 1] * h[:, 1])
        resistance = -(w[:, 2] * low[:, 0] * low[:, 0] + w[:, 3] * low[:, 1] * low[:, 1])
        effort = -(w[:, 4] * u[:, 0] * u[:, 0] + w[:, 5] * u[:, 1] * u[:, 1])
        return tremor + effort + resistance, {"reward_tremor": tremor, "reward_effort": effort,
                                              "reward_resistance": resistance}

    def observe(self, batch: PhysicsBatch, rng: Callable[[int], np.random.Generator]) -> np.ndarray:
        """:meth:`SuppressTask.observe` of each stepped row (each env's noise from its own generator).

        :param batch: the physics of the N envs.
        :param rng: ``rng(i)`` is env i's generator, for its observation noise.
        :returns: an (n, 4) array over the rows stepped.
        """
        return self._noisy_sensed(batch, rng)

    def info(self, batch: PhysicsBatch) -> dict[str, np.ndarray]:
        """:meth:`SuppressTask.info` of each stepped row: ``muscle_torque`` (and ``muscle_effort`` for the human
        preset's persons).

        :param batch: the physics of the N envs.
        :returns: each key's values over the rows stepped.
        """
        sel = batch.sel
        if self.persons is None:
            return super().info(batch)
        info = {"muscle_torque": self.muscle[sel].copy()}
        if self.extended:
            info["muscle_effort"] = self.persons.effort[sel].copy()
        return info


def make_task(task: str, *, tracking_weights: Sequence[float], effort_weights: Sequence[float],
              tremor_weights: Sequence[float], resistance_weights: Sequence[float],
              person_kwargs: Mapping[str, Any] | None, obs_noise: Sequence[float] | float = 0.0,
              termination_margin: float = 0.2) -> AssistTask | SuppressTask:
    """The task named ``task``, from the env's task settings (each task takes the weights it uses).

    :param task: ``"assist"`` or ``"suppress"``.
    :param tracking_weights: the assist task's Q of (q1, q2, q̇1, q̇2).
    :param effort_weights: R of the device torques on (FE, RUD).
    :param tremor_weights: the suppress task's weights of the tremor-band motion.
    :param resistance_weights: the suppress task's weights of the voluntary-band device torque.
    :param person_kwargs: the suppress task's overrides of the person's constants (None in the assist task).
    :param obs_noise: the observation noise std of (q1, q2, q̇1, q̇2), rad and rad/s.
    :param termination_margin: how far q may leave the ROM before the episode terminates, rad.
    :returns: an :class:`AssistTask` or a :class:`SuppressTask`.
    :raises ValueError: for an unknown task, ``person_kwargs`` with the assist task, or bad weights.
    """
    check_task(task)
    if task == "assist":
        if person_kwargs:
            raise ValueError("person_kwargs needs task='suppress' (in 'assist' the person is passive)")
        return AssistTask(tracking_weights, effort_weights, obs_noise, termination_margin)
    return SuppressTask(effort_weights, tremor_weights, resistance_weights, person_kwargs, obs_noise=obs_noise,
                        termination_margin=termination_margin)
