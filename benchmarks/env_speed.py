"""Env steps/s of WristGym/Wrist-v0 and TAWE-v0 as ratios measured in one run.

    python -m wrist_gym.benchmarks.env_speed [--steps 5000] [--repeats 3] [--vector-envs 1 2 8 64] [--threads 2]

1. against raw mj_step of the same model and substeps (same MjModel/MjData): env/raw is the share of time
   left to physics (target >= 0.5: Python adds at most the physics' own cost), for the unwrapped env and
   for ``gymnasium.make``'s wrappers;
2. against Gymnasium's own MuJoCo envs ``InvertedDoublePendulum-v5`` and ``Reacher-v5`` (``gymnasium.make``,
   zero action) on the same machine;
3. the batched vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
   :mod:`wrist_gym.vector`) against ``SyncVectorEnv`` of the same env at each ``--vector-envs`` count:
   total env steps/s and their ratio (target at 64 envs on 2 cores: >= 1.8).

Prints the best of ``--repeats`` runs for each.
"""
from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np

import wrist_gym  # noqa: F401  (registers the environments)

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any


def _best_rate(loop, steps, repeats):
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        loop(steps)
        best = max(best, steps / (time.perf_counter() - start))
    return best


def measure(env_id: str = "WristGym/Wrist-v0", steps: int = 5000, repeats: int = 3, **kwargs: Any) -> dict[str, Any]:
    wrapped = gymnasium.make(env_id, episode_seconds=steps / 500.0 + 1.0, **kwargs)
    env = wrapped.unwrapped
    action = np.zeros(env.action_space.shape)

    def env_loop(env_like):
        def loop(n):
            env_like.reset(seed=0)
            for _ in range(n):
                env_like.step(action)
        return loop

    def raw_loop(n):
        env.reset(seed=0)
        model, data, substeps = env.unwrapped.wrist.model, env.unwrapped.wrist.data, env.substeps
        for _ in range(n):
            mujoco.mj_step(model, data, nstep=substeps)

    raw = _best_rate(raw_loop, steps, repeats)
    unwrapped = _best_rate(env_loop(env), steps, repeats)
    made = _best_rate(env_loop(wrapped), steps, repeats)
    return {"env_id": env_id, "substeps": env.substeps, "raw_steps_per_s": raw,
            "env_steps_per_s": unwrapped, "made_env_steps_per_s": made,
            "ratio": unwrapped / raw, "made_ratio": made / raw}


def gymnasium_rate(env_id: str, steps: int, repeats: int) -> float:
    """Steps/s of one of Gymnasium's MuJoCo envs (gymnasium.make, zero action, reset when it ends)."""
    env = gymnasium.make(env_id)
    action = np.zeros(env.action_space.shape)

    def loop(n):
        env.reset(seed=0)
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return _best_rate(loop, steps, repeats)


def vector_rates(env_id: str, num_envs: int, steps: int, repeats: int, threads: int | None = None,
                 **kwargs: Any) -> dict[str, float]:
    """Total env steps/s of the batched vector env and of SyncVectorEnv, same env, kwargs and zero actions."""
    kwargs = dict(kwargs, episode_seconds=2.0)
    batched = gymnasium.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point", threads=threads, **kwargs)
    sync = gymnasium.make_vec(env_id, num_envs, vectorization_mode="sync", **kwargs)
    actions = np.zeros((num_envs, 2))
    rates = {}
    for name, vec in (("vector", batched), ("sync", sync)):
        vec.reset(seed=0)

        def loop(n, vec=vec):
            for _ in range(n):
                vec.step(actions)
        rates[name] = num_envs * _best_rate(loop, max(20, steps // num_envs), repeats)
        vec.close()
    return rates


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--vector-envs", type=int, nargs="*", default=[1, 2, 8, 64])
    parser.add_argument("--threads", type=int, default=None, help="vector env threads (default: CPUs usable)")
    args = parser.parse_args(argv)
    # tremor on, zero action, gravity off and the passive wrist impedance: the wrist stays in the ROM
    results = [measure(env_id, steps=args.steps, repeats=args.repeats, gravity=False, **wrist_gym.PASSIVE_IMPEDANCE)
               for env_id in ("WristGym/Wrist-v0", "WristGym/TAWE-v0")]
    for r in results:
        print(f"{r['env_id']} ({r['substeps']} substeps/step): raw mj_step {r['raw_steps_per_s']:.0f} control "
              f"steps/s, env {r['env_steps_per_s']:.0f} (ratio {r['ratio']:.2f}), "
              f"gymnasium.make {r['made_env_steps_per_s']:.0f} (ratio {r['made_ratio']:.2f})")
    print(f"TAWE-v0 / Wrist-v0 env steps/s: {results[1]['env_steps_per_s'] / results[0]['env_steps_per_s']:.2f}")
    for other in ("InvertedDoublePendulum-v5", "Reacher-v5"):
        rate = gymnasium_rate(other, args.steps, args.repeats)
        print(f"{other} (gymnasium.make) {rate:.0f} steps/s; gymnasium.make of Wrist-v0 / it: "
              f"{results[0]['made_env_steps_per_s'] / rate:.2f}, TAWE-v0 / it: {results[1]['made_env_steps_per_s'] / rate:.2f}")
    print("| env | envs | vector env steps/s | SyncVectorEnv steps/s | ratio |")
    print("|---|---|---|---|---|")
    for env_id in ("WristGym/Wrist-v0", "WristGym/TAWE-v0"):
        for n in args.vector_envs:
            rates = vector_rates(env_id, n, args.steps, args.repeats, args.threads, gravity=False,
                                 **wrist_gym.PASSIVE_IMPEDANCE)
            print(f"| {env_id.split('/')[1]} | {n} | {rates['vector']:.0f} | {rates['sync']:.0f} | "
                  f"{rates['vector'] / rates['sync']:.2f} |")


if __name__ == "__main__":
    main()
