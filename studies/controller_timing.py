"""Per-step compute time and basic performance of every controller on Wrist-v1 and TAWE-v1 (one core).

    python -m studies.controller_timing [--seconds 10] [--seed 1] [--controllers pd mpc ...]

For each environment and controller: compute time per act() (median, p99, p99.9, max; the relinearisation
included), the tremor-band power of the wrist angles while holding (0, 0) under Parkinsonian tremor and its
reduction in dB against the baseline, and the max tracking error of Eq. 33 after the first second (no tremor).
The tremor-band power is ``wrist_gym.benchmarks.metrics.band_power`` over ``metrics.tremor_band`` after the
first second: the definition of ``wrist-gym bench`` (high-passed above 2 Hz, Welch with 2 s segments, 3-6 Hz),
so both README tables agree. The wrist has the Charles-lab passive impedance in every run.
Baseline ("none+gravity"): the exoskeleton only carries the hand's weight (constant gravity feed-forward, no
feedback); zero torque is no baseline here, because the hand then falls out of the ROM.
Target: p99 < 1 ms and p99.9 < 2 ms per 500 Hz step for every controller, OSQP and DAQP.
Run it pinned to one core (``taskset -c 0``) on an otherwise idle machine.
"""
from __future__ import annotations

import argparse
import gc
import time
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

import wrist_gym  # noqa: F401
from wrist_gym import controllers
from wrist_gym.controllers.rollout import rollout

from wrist_gym.benchmarks.metrics import FS_DEFAULT, band_power, tremor_band

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    import numpy.typing as npt

CASES = [("none+gravity", "pd", {"kp": 0.0, "kd": 0.0}), ("pd", "pd", {}), ("pd-bmflc", "pd-bmflc", {}),
         ("computed-torque", "computed-torque", {}), ("smc", "smc", {}), ("mpc", "mpc", {}),
         ("mpc-bmflc", "mpc-bmflc", {}), ("mpc[daqp]", "mpc", {"backend": "daqp"}),
         ("mpc-bmflc[daqp]", "mpc-bmflc", {"backend": "daqp"})]
TREMOR = "parkinsonian"
#: "wall": perf_counter per act() (the controller's own stats); "cpu": the thread's CPU time per act(), which
#: leaves out the time the OS gave to other processes (on a shared machine the wall tail is theirs)
CLOCK = "wall"


def episode(env_id: str, name: str, kwargs: Mapping[str, Any], seconds: float, seed: int,
            **env_kwargs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    env = gymnasium.make(env_id, episode_seconds=seconds, **env_kwargs)
    ctrl = controllers.make(name, env, **kwargs)
    gc.collect()
    # the CPU time of each act() (the rollout's clock), and the controller's own wall-clock stats beside it
    run = rollout(env, ctrl, seed=seed, fields={"angles": "angles", "reference": "reference"}, name=name,
                  clock=time.thread_time)
    angles, errors, cpu, terminated = run.log["angles"], run.log["angles"] - run.log["reference"], run.compute_s, \
        run.terminated
    wall, cpu = np.asarray(ctrl._times), np.asarray(cpu)
    times, other = (wall, cpu) if CLOCK == "wall" else (cpu, wall)
    return angles, errors, times, other, terminated


def timing(times: npt.ArrayLike) -> tuple[float, float, float, float]:
    """(median, p99, p99.9, max) in ms."""
    t = 1e3 * np.asarray(times)
    return float(np.median(t)), float(np.percentile(t, 99)), float(np.percentile(t, 99.9)), float(t.max())


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--controllers", nargs="*", default=None, help="labels of CASES (default: all)")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="the main columns' clock (the other clock's tail is printed too): wall: perf_counter; "
                             "cpu: thread CPU time (excludes preemption by other processes)")
    args = parser.parse_args(argv)
    global CLOCK
    CLOCK = args.clock
    cases = [c for c in CASES if args.controllers is None or c[0] in args.controllers or c[0] == "none+gravity"]
    other = "wall" if CLOCK == "cpu" else "CPU"
    print(f"| env | controller | median ms | p99 ms | p99.9 ms | max ms | {other} p99 / p99.9 / max ms "
          "| tremor-band power (rad²) | reduction dB | Eq. 33 max err (rad) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    skip = int(FS_DEFAULT)
    for env_id in ("WristGym/Wrist-v1", "WristGym/TAWE-v1"):
        baseline = None
        for label, name, kwargs in cases:
            angles, _, times, other_times, _ = episode(env_id, name, kwargs, args.seconds, args.seed, tremor=TREMOR)
            _, other_p99, other_p999, other_max = timing(other_times)
            power = band_power(angles[skip:], FS_DEFAULT, tremor_band(TREMOR))
            baseline = power if baseline is None else baseline
            _, track, _, _, terminated = episode(env_id, name, kwargs, args.seconds, args.seed, tremor="none",
                                                        reference="eq33")
            tracking = np.abs(track[skip:]).max() if not terminated else float("nan")
            median, p99, p999, worst = timing(times)
            print(f"| {env_id.split('/')[1]} | {label} | {median:.3f} | {p99:.3f} | {p999:.3f} | {worst:.3f} | "
                  f"{other_p99:.3f} / {other_p999:.3f} / {other_max:.3f} | "
                  f"{power:.2e} | {10 * np.log10(baseline / power):.1f} | {tracking:.3f} |", flush=True)


if __name__ == "__main__":
    main()
