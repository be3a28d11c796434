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

    def __init__(self, env):
        self.env = env.unwrapped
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

    def _reset(self):
        pass

    def _act(self, obs, info):
        raise NotImplementedError

    def _extra_stats(self) -> dict:
        return {}


class NoControl(Controller):
    """Zero action: the baseline every metric is compared with."""

    name = "none"

    def _act(self, obs, info):
        return np.zeros(2)
