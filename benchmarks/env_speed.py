"""Env steps/s of WristGym/Wrist-v0 and TAWE-v0 against raw mj_step of the same model and substeps, in one run.

    python -m wrist_gym.benchmarks.env_speed [--steps 5000] [--repeats 3]

Both loops run on the same MjModel/MjData with the same substeps per control step; the ratio
env/raw is the share of time left to physics (target >= 0.5: Python adds at most the physics' own cost).
Prints the best of ``--repeats`` runs for each, for the unwrapped env and for ``gymnasium.make``'s wrappers.
"""
from __future__ import annotations

import argparse
import time

import gymnasium
import mujoco
import numpy as np

import wrist_gym  # noqa: F401  (registers the environments)


def _best_rate(loop, steps, repeats):
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        loop(steps)
        best = max(best, steps / (time.perf_counter() - start))
    return best


def measure(env_id="WristGym/Wrist-v0", steps=5000, repeats=3, **kwargs):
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    # tremor on, zero action, gravity off and the passive wrist impedance: the wrist stays in the ROM
    results = [measure(env_id, steps=args.steps, repeats=args.repeats, gravity=False, **wrist_gym.PASSIVE_IMPEDANCE)
               for env_id in ("WristGym/Wrist-v0", "WristGym/TAWE-v0")]
    for r in results:
        print(f"{r['env_id']} ({r['substeps']} substeps/step): raw mj_step {r['raw_steps_per_s']:.0f} control "
              f"steps/s, env {r['env_steps_per_s']:.0f} (ratio {r['ratio']:.2f}), "
              f"gymnasium.make {r['made_env_steps_per_s']:.0f} (ratio {r['made_ratio']:.2f})")
    print(f"TAWE-v0 / Wrist-v0 env steps/s: {results[1]['env_steps_per_s'] / results[0]['env_steps_per_s']:.2f}")


if __name__ == "__main__":
    main()
