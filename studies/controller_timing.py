"""Compute time per control step of every controller on every current id, against the 2 ms control period.

    python -m studies.controller_timing [--seconds 10] [--seed 1] [--ids ...] [--controllers pd mpc ...]
                                        [--clock cpu|wall]

For each current id (``wrist_gym.CURRENT_IDS``, its registered defaults) and each controller of its task, as the
benchmark builds it (``controllers.make``: its tuning card for the id, the shipped policy where one was trained
for the id; the MPCs also on OSQP, ``[osqp]``), one episode of ``--seconds`` through the one rollout loop
(:func:`wrist_gym.controllers.rollout.rollout`), timed on ``--clock`` around every ``act()``:

* median, p99 and maximum of the loop's ``act()`` times, the first step included, each also ÷ the period;
* the controller's ``prepare()`` at reset (the MPC computes its first linearisation, factorisation and cold QP
  there, before the control loop's first period), on the same clock.

Targets: p99 <= 0.5 of the period and maximum <= one period for every controller. The study pins itself to one
core (the last this process may use) while it times; run it on an otherwise idle machine; ``--clock cpu`` (the
thread's CPU time, the default) leaves out the time the OS gives to other processes.
``python -m studies.env_speed --docs docs/performance.md`` puts this table on the performance page. The tremor reduction and the tracking error of each controller are the benchmark's
(``wrist-gym bench``), not this study's.
"""
from __future__ import annotations

import argparse
import contextlib
import gc
import os
import time
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

import wrist_gym
from wrist_gym import controllers
from wrist_gym.controllers.rollout import rollout
from wrist_gym.rl import shipped

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any

#: the QP backends beside the default one: label suffix -> kwargs
BACKENDS = {"[osqp]": {"backend": "osqp"}}
#: the controllers with a QP
QP_CONTROLLERS = ("mpc", "mpc-bmflc")
#: the targets, as fractions of the control period
P99_TARGET, MAX_TARGET = 0.5, 1.0


def cases(env_id: str, names: Sequence[str] | None = None) -> list[tuple[str, str, dict]]:
    """(label, controller name, kwargs) of every controller of the id's task, the MPCs also on OSQP.

    :param env_id: a registered id.
    :param names: only these controller names (None: all of the task's).
    :returns: the cases, in the registry's order.
    """
    env = gymnasium.make(env_id, episode_seconds=0.1)
    task = controllers.task_of(env)
    env.close()
    out = []
    for name in controllers.all_names():
        if task not in controllers.controller_tasks(name) or (names is not None and name not in names):
            continue
        if name in controllers.POLICY_ALGOS and shipped.find_for(name, env_id) is None:
            continue                     # no shipped policy was trained for this id
        out.append((name, name, {}))
        if name in QP_CONTROLLERS:
            out += [(name + suffix, name, dict(kwargs)) for suffix, kwargs in BACKENDS.items()]
    return out


def time_controller(env_id: str, name: str, kwargs: dict, seconds: float, seed: int,
                    clock=time.thread_time) -> dict[str, Any]:
    """One episode's timing of a controller.

    :param env_id: a registered id (its defaults).
    :param name: the controller's name.
    :param kwargs: its keyword arguments.
    :param seconds: the episode's length.
    :param seed: the episode's seed.
    :param clock: the clock around each ``act()`` and ``prepare()``.
    :returns: ``median_ms``, ``p99_ms``, ``max_ms``, ``first_ms`` (the loop's first ``act()``), ``prepare_ms``,
        ``steps``, ``ended_early`` and ``period_ms``.
    """
    env = gymnasium.make(env_id, episode_seconds=seconds)
    ctrl = controllers.make(name, env, **kwargs)
    gc.collect()
    episode = rollout(env, ctrl, seed=seed, name=name, clock=clock)
    times = 1e3 * episode.compute_s
    period = 1e3 * env.unwrapped.control_dt
    env.close()
    return {"median_ms": float(np.median(times)), "p99_ms": float(np.percentile(times, 99)),
            "max_ms": float(times.max()), "first_ms": float(times[0]), "prepare_ms": 1e3 * episode.prepare_s,
            "steps": int(episode.steps), "ended_early": bool(episode.ended_early), "period_ms": period}


def measure(env_ids: Sequence[str] = wrist_gym.CURRENT_IDS, seconds: float = 10.0, seed: int = 1,
            names: Sequence[str] | None = None, clock=time.thread_time, progress: bool = True) -> list[dict]:
    """:func:`time_controller` of every case of every id.

    :param env_ids: the ids.
    :param seconds: each episode's length.
    :param seed: each episode's seed.
    :param names: only these controllers (None: all).
    :param clock: the clock.
    :param progress: print a line per case.
    :returns: one dict per (id, case), with ``env_id`` and ``controller`` (the label).
    """
    rows = []
    with one_core():
        for env_id in env_ids:
            for label, name, kwargs in cases(env_id, names):
                result = time_controller(env_id, name, kwargs, seconds, seed, clock)
                rows.append({"env_id": env_id, "controller": label, **result})
                if progress:
                    print(f"  {env_id} {label}: p99 {result['p99_ms']:.3f} ms, max {result['max_ms']:.3f} ms",
                          flush=True)
    return rows


@contextlib.contextmanager
def one_core():
    """Pin this process to one core (the last it may use) while the block runs, as a worn device's controller
    runs; the affinity is restored afterwards (where the OS has no affinity, nothing changes)."""
    if not hasattr(os, "sched_setaffinity"):
        yield
        return
    cores = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {max(cores)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, cores)


def markdown(rows: Sequence[dict]) -> list[str]:
    """The table of :func:`measure`'s rows, with each target's verdict.

    :param rows: the rows.
    :returns: the markdown lines.
    """
    lines = ["| id | controller | median ms | p99 ms | p99 ÷ period | max ms | max ÷ period | first act() ms | "
             "prepare() at reset ms | within targets |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        period = r["period_ms"]
        ok = r["p99_ms"] <= P99_TARGET * period and r["max_ms"] <= MAX_TARGET * period
        lines.append(f"| `{r['env_id'].split('/')[1]}` | {r['controller']} | {r['median_ms']:.3f} | "
                     f"{r['p99_ms']:.3f} | "
                     f"{r['p99_ms'] / period:.2f} | {r['max_ms']:.3f} | {r['max_ms'] / period:.2f} | "
                     f"{r['first_ms']:.3f} | {r['prepare_ms']:.3f} | {'yes' if ok else '**no**'} |")
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="each episode's length (default: 10)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--ids", nargs="*", default=list(wrist_gym.CURRENT_IDS), choices=list(wrist_gym.ENV_IDS),
                        help="env ids (default: the current ones)")
    parser.add_argument("--controllers", nargs="*", default=None, help="controller names (default: all)")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="cpu",
                        help="cpu: the thread's CPU time (default); wall: perf_counter")
    args = parser.parse_args(argv)
    clock = time.thread_time if args.clock == "cpu" else time.perf_counter
    rows = measure(args.ids, args.seconds, args.seed, args.controllers, clock)
    print("\n".join(markdown(rows)))


if __name__ == "__main__":
    main()
