"""The controller interface shared by every controller, and its compute-time bookkeeping."""
from __future__ import annotations

import time

import numpy as np


class Controller:
    """``reset(seed)``, ``act(obs, info) -> action`` (env units and limits), ``stats()``.

    Subclasses implement ``_reset()`` and ``_act(obs, info)``; ``act`` times every call (perf_counter) and
    clips to the env's action box. Observation layout: (q1, q2, q̇1, q̇2, ρ1, ρ2, ρ̇1, ρ̇2).
    """

    name = "base"
    #: the tasks this controller can run (``make`` refuses other pairings): "assist" controllers need the
    #: voluntary reference in the observation, "suppress" controllers only what a worn device senses
    tasks = ("assist",)

    def __init__(self, env):
        task = task_of(env)
        if task not in self.tasks:
            raise ValueError(f"controller {self.name!r} supports task(s) {', '.join(self.tasks)}, not {task!r}")
        self.task = task
        # in suppress, a controller gets a view of the env with only what a device designer knows (the
        # plant's model and the action box): never the person's intent or the tremor
        self.env = env.unwrapped if task == "assist" else DeviceView(env)
        self.low = self.env.action_space.low.copy()
        self.high = self.env.action_space.high.copy()
        self.dt = self.env.control_dt
        self._times = []
        self.time = 0.0

    def reset(self, seed=None):
        self._times = []
        self.time = 0.0
        self._reset()

    def act(self, obs, info=None):
        start = time.perf_counter()
        action = np.clip(self._act(np.asarray(obs, float), info or {}), self.low, self.high)
        self._times.append(time.perf_counter() - start)
        self.time += self.dt
        return action

    def stats(self) -> dict:
        """Compute time per act() in seconds: mean, median, p99, max, and the number of calls."""
        t = np.asarray(self._times)
        if t.size == 0:
            return {"calls": 0}
        return {"calls": int(t.size), "mean_s": float(t.mean()), "median_s": float(np.median(t)),
                "p99_s": float(np.percentile(t, 99)), "max_s": float(t.max()), **self._extra_stats()}

    def _now(self, info) -> float:
        """The env's time (``info["time"]``, s) when it is given, else the controller's own clock."""
        return float(info["time"]) if "time" in info else self.time

    def _reset(self):
        pass

    def _act(self, obs, info):
        raise NotImplementedError

    def _extra_stats(self) -> dict:
        return {}


def task_of(env) -> str:
    return getattr(getattr(env.unwrapped, "task", None), "name", "assist")


class DeviceView:
    """What a suppress-task controller may know of the env: the plant model's kwargs, the exoskeleton, the
    control period, the spaces and the spec. Everything else (reference, tremor, person, wrist) raises."""

    _ALLOWED = ("plant_kwargs", "exo", "control_dt", "action_space", "observation_space", "spec",
                "neutral_input_jacobian")

    def __init__(self, env):
        object.__setattr__(self, "_env", env.unwrapped)
        object.__setattr__(self, "task_name", task_of(env))

    def __getattr__(self, name):
        if name in DeviceView._ALLOWED:
            return getattr(self._env, name)
        raise AttributeError(f"a {self.task_name}-task controller cannot read env.{name}: a worn device knows only "
                             f"{', '.join(DeviceView._ALLOWED)} (ground truth stays out of the controller's reach)")

    @property
    def unwrapped(self):
        return self


class NoControl(Controller):
    """Zero action: the baseline every metric is compared with."""

    name = "none"
    tasks = ("assist", "suppress")

    def _act(self, obs, info):
        return np.zeros(2)
