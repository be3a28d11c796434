"""One episode of a controller on an env: the one rollout loop of wrist-gym.

    episode = rollout(env, controller, seed=0, fields={"angles": "angles", "action": "action"})
    episode.log["angles"]          # (steps, 2), one row per control step
    episode.compute_s              # the wall time of every act() call, measured around the call
    episode.prepare_s              # the controller's prepare() at reset (its first step), on the same clock

The benchmark runner, the training evaluation, the studies and the viewer all step an episode through
:func:`rollout`, so the rules hold everywhere:

* **what a controller sees**: in the suppress task only what a worn device knows (:func:`controller_info`:
  ``wrist_gym.tasks.device_info``), never the tremor or the intent; in assist the whole ``info``;
* **the action rule**: a non-finite or wrongly shaped action fails the episode with a ValueError naming the
  controller (:func:`wrist_gym.controllers.base.check_action`), whatever ``act`` the controller overrides;
* **timing**: the clock runs around the call to ``act``, so no controller can leave its own time out.
"""
from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING

import numpy as np

from wrist_gym.tasks import device_info

from .base import check_action, task_of

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping
    from typing import Any

    import gymnasium


def controller_info(env: gymnasium.Env, info: Mapping[str, Any]) -> Mapping[str, Any]:
    """What a controller may read from ``info``.

    :param env: the env of the episode.
    :param info: its ``reset``/``step`` info.
    :returns: in suppress only :func:`wrist_gym.tasks.device_info`, in assist ``info`` itself.
    """
    return device_info(info) if task_of(env) == "suppress" else info


@dataclasses.dataclass
class Episode:
    """What :func:`rollout` returns."""

    #: name -> (steps, ...) array of each requested field, one row per control step
    log: dict
    steps: int
    terminated: bool
    truncated: bool
    #: the last step's info
    info: dict
    total_reward: float
    #: the wall time of each act() call, s (measured by the rollout around the call)
    compute_s: np.ndarray
    #: the episode's wall time, s
    wall_s: float
    #: the time of the controller's ``prepare`` at reset (its first step computed before the loop), s (0.0: none)
    prepare_s: float = 0.0

    @property
    def ended_early(self) -> bool:
        """Terminated (out of the ROM), or diverged."""
        return bool(self.terminated or self.info.get("unstable", False))


def rollout(env: gymnasium.Env, controller: Any, seed: int | None = None,
            fields: Mapping[str, str] | None = None, name: str | None = None,
            clock: Callable[[], float] = time.perf_counter,
            on_step: Callable[[Any, dict], bool | None] | None = None) -> Episode:
    """Reset ``env`` and ``controller`` with ``seed`` and run one episode to its end.

    :param env: the env.
    :param controller: anything with ``reset(seed=...)`` and ``act(obs, info) -> action`` (a
        :class:`~wrist_gym.controllers.base.Controller`).
    :param seed: the seed of both resets.
    :param fields: log name -> info key to record each step (``"action"``: the controller's action).
    :param name: the controller's name in errors.
    :param clock: the clock around each ``act`` call (e.g. ``time.thread_time`` for CPU time).
    :param on_step: called as ``on_step(obs, info)`` after each step; returning False ends the episode early
        (``truncated``).
    :returns: the :class:`Episode`.
    :raises ValueError: if the controller returns a non-finite or wrongly shaped action.
    """
    fields = dict(fields or {})
    rows = {k: [] for k in fields}
    who = f"controller {name or getattr(controller, 'name', type(controller).__name__)!r}"
    obs, info = env.reset(seed=seed)
    controller.reset(seed=seed)
    prepare = getattr(controller, "prepare", None)
    prepare_s = 0.0
    if prepare is not None:                  # e.g. the MPC's first step, computed at reset
        before = clock()
        prepare(obs, controller_info(env, info))
        prepare_s = clock() - before
    compute = []
    total = 0.0
    terminated = truncated = False
    start = time.perf_counter()
    while not (terminated or truncated):
        seen = controller_info(env, info)
        before = clock()
        action = controller.act(obs, seen)
        compute.append(clock() - before)
        action = check_action(action, who)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        for key, source in fields.items():
            rows[key].append(action if source == "action" else info[source])
        if on_step is not None and on_step(obs, info) is False:
            truncated = True
    wall = time.perf_counter() - start
    log = {k: np.asarray(v, float) for k, v in rows.items()}
    return Episode(log, len(compute), bool(terminated), bool(truncated), info, total, np.asarray(compute), wall, prepare_s)
