"""The controller interface shared by every controller, and its compute-time bookkeeping."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Mapping
    from typing import Any

    import gymnasium
    import numpy.typing as npt


class Controller:
    """``reset(seed)``, ``act(obs, info) -> action`` (env units and limits), ``stats()``.

    Subclasses implement ``_reset()`` and ``_act(obs, info)``; ``act`` times every call (perf_counter), refuses an
    ``_act`` output that is not a finite (2,) array (``ValueError`` naming the controller) and clips a finite one to the
    env's action box. Observation layout: (q1, q2, q̇1, q̇2, ρ1, ρ2, ρ̇1, ρ̇2).

    The clock is the env's: ``act(obs, info)`` needs the ``info`` of ``env.reset``/``env.step`` (its ``"time"``);
    without it ``act`` raises, unless the class sets ``needs_time = False`` (then its clock counts its own calls since
    ``reset()``, one control period each).

    :param env: a wrist-gym env (wrapped or not); in suppress the controller keeps only its :class:`DeviceView`.
    :raises ValueError: if ``env`` is not a wrist-gym env or its task is not one of the class's ``tasks``.
    """

    name = "base"
    #: the tasks this controller can run (``make`` refuses other pairings): "assist" controllers need the
    #: voluntary reference in the observation, "suppress" controllers only what a worn device senses
    tasks = ("assist",)
    #: whether act() needs the env's time (``info["time"]``); False: a controller that does not depend on time
    needs_time = True
    #: the parameters a tuning harness may search: constructor keyword -> (low, high, unit), the range of a
    #: number given for both axes (a class with none declares an empty dict)
    tunable: dict[str, tuple[float, float, str]] = {}
    #: whether :meth:`prepare` computes the first step at reset: every controller's first step is its slowest (the
    #: first linearisation of the nominal plant, J_u, the MPC's cold QP, a policy's first forward pass), so all
    #: do by default; the actions are the same either way
    prepares_first_step = True

    def __init__(self, env: gymnasium.Env) -> None:
        unwrapped = _check_env(env, type(self).__name__)
        task = task_of(unwrapped)
        if task not in self.tasks:
            raise ValueError(f"controller {self.name!r} supports task(s) {', '.join(self.tasks)}, not {task!r}")
        self.task = task
        # in suppress, a controller gets a view of the env with only what a device designer knows (the
        # plant's model and the action box): never the person's intent or the tremor
        self.env = unwrapped if task == "assist" else DeviceView(unwrapped)
        self.low = self.env.action_space.low.copy()
        self.high = self.env.action_space.high.copy()
        self.dt = self.env.control_dt
        self._times = []
        self.time = 0.0
        self.step_index = 0
        self._ready = False
        self._seed, self._first = None, None

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: clear the clock and the timings, reset the plant model (if any), then ``_reset()``.

        :param seed: the episode's seed (for controllers with randomness; unused by the deterministic ones).
        """
        self._times = []
        self.time = 0.0
        self.step_index = 0
        self._ready = True
        self._seed, self._first = seed, None
        plant = getattr(self, "plant", None)
        if plant is not None and hasattr(plant, "reset"):
            plant.reset()
        self._reset()

    def prepare(self, obs: npt.ArrayLike, info: Mapping[str, Any] | None = None) -> None:
        """After :meth:`reset`, before the first :meth:`act`: where the class sets ``prepares_first_step``, compute
        the first step now (the MPC: its first linearisation, the QP's factorisation and its cold first solve),
        so that the control loop's first period is not the slowest. The first ``act`` with this observation and
        info returns that action; with another it resets the controller and computes its own (the actions are
        the same with or without ``prepare``).

        :param obs: the episode's first observation (the one the first ``act`` gets).
        :param info: the info the first ``act`` gets (None: none).
        """
        if not self.prepares_first_step:
            return
        obs, info = np.array(obs, float), dict(info or {})
        action = self.act(obs, info)
        self._times = []                         # the first act()'s time is prepare's, not the loop's
        self._first = (obs, info, action)

    def _is_first(self, obs, info):
        """Whether (obs, info) are those :meth:`prepare` computed the first step for."""
        first_obs, first_info, _ = self._first
        obs = np.asarray(obs, float)
        if obs.shape != first_obs.shape or not np.array_equal(obs, first_obs) or info.keys() != first_info.keys():
            return False
        return all(np.array_equal(np.asarray(info[key]), np.asarray(first_info[key])) for key in info)

    def act(self, obs: npt.ArrayLike, info: Mapping[str, Any] | None = None) -> np.ndarray:
        """The action for ``obs`` given ``info``.

        Time is the env's (``info["time"]``), never a count of calls: a new episode (time going back) without reset()
        restarts the controller's episode state.

        :param obs: the env's observation.
        :param info: the dict of ``env.reset``/``env.step``, or its device part in suppress
            (:func:`wrist_gym.tasks.device_info`).
        :returns: the (2,) action, clipped to the env's action box.
        :raises RuntimeError: if called before :meth:`reset`.
        :raises ValueError: if ``info`` has no ``"time"`` and the controller needs it, or ``_act`` returns no finite
            (2,) array.
        """
        if not self._ready:
            raise RuntimeError(f"{type(self).__name__}.act() before reset(): call ctrl.reset(seed) after env.reset()")
        info = {} if info is None else info
        if self._first is not None:             # prepare() computed the first step
            start = time.perf_counter()
            if self._is_first(obs, info):
                action = self._first[2].copy()
                self._first = None
                self._times.append(time.perf_counter() - start)
                return action
            self.reset(self._seed)               # not the observation it was prepared for: start afresh
        now = info.get("time")
        if now is None:
            if self.needs_time:
                raise ValueError(f"{self._who()} needs the env's time: pass "
                                 f"the info dict from env.step/env.reset, act(obs, info) (it holds info['time']; in "
                                 f"suppress wrist_gym.tasks.device_info(info) keeps it), got "
                                 f"{'no info' if not info else 'info without time: keys ' + ', '.join(map(str, info))}")
            now = (self.step_index + 1) * self.dt if self._times else 0.0     # its own calls since reset()
        now = float(now)
        if now < self.time:                      # the env was reset but this controller was not
            self._reset()
        self.time, self.step_index = now, int(round(now / self.dt))
        start = time.perf_counter()
        action = check_action(self._act(np.asarray(obs, float), info), self._who())
        action = np.clip(action, self.low, self.high)
        self._times.append(time.perf_counter() - start)
        return action

    def _who(self) -> str:
        name = self.name if self.name != Controller.name else None
        return f"controller {name!r} ({type(self).__name__})" if name else f"controller {type(self).__name__}"

    def stats(self) -> dict:
        """Compute time per act() in seconds.

        :returns: ``calls`` (the number of act() calls) and, after at least one, ``mean_s``, ``median_s``, ``p99_s``,
            ``max_s`` and the controller's own extra statistics.
        """
        t = np.asarray(self._times)
        if t.size == 0:
            return {"calls": 0}
        return {"calls": int(t.size), "mean_s": float(t.mean()), "median_s": float(np.median(t)),
                "p99_s": float(np.percentile(t, 99)), "max_s": float(t.max()), **self._extra_stats()}

    def tremor_estimate(self) -> np.ndarray | None:
        """The tremor torque this controller estimated for its last act().

        The tremor-band part of its BMFLC estimator's d̂ at that time. Read by :class:`wrist_gym.RerunRecorder` to log
        it beside the true tremor.

        :returns: the estimate on (FE, RUD) in N·m, or None where it estimates none (no estimator, or no act() yet).
        """
        estimator = getattr(self, "estimator", None)
        if estimator is None or not self._times:
            return None
        return estimator.predict([self.time], "tremor")[0]

    def _now(self, info) -> float:
        """The env's time (``info["time"]``, s) when it is given, else the controller's own clock."""
        return float(info["time"]) if "time" in info else self.time

    def _reset(self):
        pass

    def _act(self, obs, info):
        raise NotImplementedError

    def _extra_stats(self) -> dict:
        return {}


def check_action(action: Any, who: str) -> np.ndarray:
    """``action`` as a float (2,) array of FE, RUD torques in N·m; NaN and ±inf are refused, not clipped to the limits.

    :param action: what a controller returned.
    :param who: the controller, as the error message names it.
    :returns: the action as a float array.
    :raises ValueError: if ``action`` is not a finite numeric (2,) array.
    """
    try:
        array = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{who} returned an action that is not a numeric array: {action!r}; expected a finite "
                         f"(2,) array (FE, RUD torques in N·m)") from None
    if array.shape != (2,):
        raise ValueError(f"{who} returned an action of shape {array.shape}; expected shape (2,) (FE, RUD torques "
                         f"in N·m), got {action!r}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{who} returned a non-finite action {array}; expected finite FE, RUD torques in N·m "
                         f"(NaN and ±inf are refused, not clipped)")
    return array


def task_of(env: gymnasium.Env) -> str:
    """The task of a wrist-gym env.

    :param env: the env, wrapped or not.
    :returns: its task's name (``"assist"`` for an env without a task).
    """
    unwrapped = env.unwrapped
    viewed = getattr(unwrapped, "task_name", None)            # a DeviceView (or a plant-model view of one)
    if isinstance(viewed, str):
        return viewed
    return getattr(getattr(unwrapped, "task", None), "name", "assist")


class DeviceView:
    """What a suppress-task controller may know of the env.

    The plant model's kwargs, the exoskeleton, the control period, the spaces and the spec; everything else (reference,
    tremor, person, wrist) raises ``AttributeError``.

    :param env: the env, wrapped or not.
    """

    _ALLOWED = ("plant_kwargs", "exo", "control_dt", "action_space", "observation_space", "spec",
                "neutral_input_jacobian")

    def __init__(self, env: gymnasium.Env) -> None:
        object.__setattr__(self, "_env", env.unwrapped)
        object.__setattr__(self, "task_name", task_of(env))

    def __getattr__(self, name):
        if name in DeviceView._ALLOWED:
            return getattr(self._env, name)
        raise AttributeError(f"a {self.task_name}-task controller cannot read env.{name}: a worn device knows only "
                             f"{', '.join(DeviceView._ALLOWED)} (ground truth stays out of the controller's reach)")

    @property
    def unwrapped(self) -> DeviceView:
        """The view itself (a controller's ``env.unwrapped`` stays the view)."""
        return self


def _check_env(env, who):
    """The unwrapped wrist-gym env, or a ValueError saying what a controller needs."""
    unwrapped = getattr(env, "unwrapped", env)
    assist = task_of(unwrapped) == "assist"
    needs = ("control_dt", "plant_kwargs", "action_space", "observation_space") + (("reference",) if assist else ())
    missing = [name for name in needs if not hasattr(unwrapped, name)]
    size = 8 if assist else 4
    shapes_ok = not missing and getattr(unwrapped.action_space, "shape", None) == (2,) \
        and getattr(unwrapped.observation_space, "shape", None) == (size,)
    if missing or not shapes_ok:
        raise ValueError(
            f"{who} needs a wrist-gym environment (WristGym/Wrist-v1, TAWE-v1 or their Suppress ids, wrapped or "
            f"not): one with control_dt, plant_kwargs (and reference in assist), 2 actions and 8 observations "
            f"(4 in suppress); got {env!r}"
            + (f" (it has no {', '.join(missing)})" if missing else ""))
    return unwrapped


class NoControl(Controller):
    """Zero action: the baseline every metric is compared with."""

    name = "none"
    tasks = ("assist", "suppress")
    needs_time = False

    def _act(self, obs, info):
        return np.zeros(2)
