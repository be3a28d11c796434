"""Per-step compute time and basic performance of every controller on Wrist-v0 and TAWE-v0 (one core).

    python -m wrist_gym.benchmarks.controller_timing [--seconds 4] [--seed 1]

For each environment and controller: compute time per act() (median, p99; linearisation included), the
tremor-band (3-6 Hz) power of the angle error while holding (0, 0) under Parkinsonian tremor and its
reduction in dB against the baseline, and the max tracking error of Eq. 33 after the first second (no tremor).
The wrist has the Charles-lab passive impedance in every run (a person's wrist is not a free hinge).
Baseline ("none+gravity"): the exoskeleton only carries the hand's weight (constant gravity feed-forward, no
feedback); zero torque is no baseline here, because the hand then falls out of the ROM.
Targets for MPC: median <= 0.3 ms and p99 <= 2 ms per 500 Hz step.
"""
from __future__ import annotations

import argparse

import gymnasium
import numpy as np
from scipy.signal import welch

import wrist_gym  # noqa: F401
from wrist_gym import controllers

CASES = [("none+gravity", "pd", {"kp": 0.0, "kd": 0.0}), ("pd", "pd", {}), ("pd-bmflc", "pd-bmflc", {}),
         ("computed-torque", "computed-torque", {}), ("mpc", "mpc", {}), ("mpc-bmflc", "mpc-bmflc", {}),
         ("mpc[daqp]", "mpc", {"backend": "daqp"}), ("mpc-bmflc[daqp]", "mpc-bmflc", {"backend": "daqp"})]


def episode(env_id, name, kwargs, seconds, seed, **env_kwargs):
    env = gymnasium.make(env_id, episode_seconds=seconds, **env_kwargs)
    ctrl = controllers.make(name, env, **kwargs)
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    errors = []
    while True:
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs, info))
        errors.append(info["angles"] - info["reference"])
        if terminated or truncated:
            break
    return np.array(errors), ctrl.stats(), terminated


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    print("| env | controller | median ms | p99 ms | tremor-band power (rad²) | reduction dB | Eq. 33 max err (rad) |")
    print("|---|---|---|---|---|---|---|")
    for env_id in ("WristGym/Wrist-v0", "WristGym/TAWE-v0"):
        baseline = None
        for label, name, kwargs in CASES:
            errors, stats, _ = episode(env_id, name, kwargs, args.seconds, args.seed, tremor="parkinsonian",
                                       **wrist_gym.PASSIVE_IMPEDANCE)
            f, p = welch(errors[500:], fs=500.0, nperseg=512, axis=0)
            power = p[(f >= 3.0) & (f <= 6.0)].sum()
            baseline = power if baseline is None else baseline
            track, _, terminated = episode(env_id, name, kwargs, args.seconds, args.seed, tremor="none",
                                           reference="eq33", **wrist_gym.PASSIVE_IMPEDANCE)
            tracking = np.abs(track[500:]).max() if not terminated else float("nan")
            print(f"| {env_id.split('/')[1]} | {label} | {stats['median_s'] * 1e3:.3f} | {stats['p99_s'] * 1e3:.3f} | "
                  f"{power:.2e} | {10 * np.log10(baseline / power):.1f} | {tracking:.3f} |")


if __name__ == "__main__":
    main()
