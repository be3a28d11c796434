"""Training throughput of ``wrist-gym train`` with its two ways of stepping the envs (``--vec``).

    python -m studies.train_speed [--configs assist-residual-sac suppress-residual-sac smoke]
                                  [--steps 1000] [--repeats 2] [--n-envs N]

For each named config: SAC as ``wrist_gym.rl.train`` builds it (its hyperparameters, ``learning_starts`` capped at a
third of ``--steps``, one torch thread), trained for ``--steps`` policy steps on
:class:`wrist_gym.rl.vec_env.BatchedTrainingEnv` (``batched``) and on SB3's ``SubprocVecEnv`` (``DummyVecEnv``
for one env: ``subproc``), the two alternating, best of ``--repeats``; prints training policy steps/s and the
env alone (random actions, no learning), and the load average.
Needs the ``rl`` extra (stable-baselines3).
"""
from __future__ import annotations

import argparse
import functools
import os
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any


def _vec(config: dict, mode: str, n_envs: int) -> Any:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from wrist_gym.rl.vec_env import make_batched_training_env, make_training_env
    if mode == "batched":
        return make_batched_training_env(config, n_envs)
    factories = [functools.partial(make_training_env, config, i) for i in range(n_envs)]
    return SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)


def rates(name: str, steps: int, n_envs: int | None = None, repeats: int = 2) -> tuple[int, dict[str, list[float]]]:
    """{mode: (training policy steps/s, env-alone policy steps/s)}, best of ``repeats``; the modes alternate."""
    import torch
    from stable_baselines3 import SAC

    from wrist_gym.rl.configs import get_config
    from wrist_gym.rl.vec_env import VEC_MODES
    torch.set_num_threads(1)
    config = get_config(name)
    n_envs = int(n_envs or config["n_envs"])
    hp = dict(config["hyperparameters"])
    net = hp.pop("net_arch")
    hp["learning_starts"] = min(hp["learning_starts"], steps // 3)
    vecs = {mode: _vec(config, mode, n_envs) for mode in VEC_MODES}
    best = {mode: [0.0, 0.0] for mode in VEC_MODES}
    rng = np.random.default_rng(0)
    for _ in range(repeats):
        for mode, vec in vecs.items():
            vec.seed(0)
            model = SAC("MlpPolicy", vec, seed=0, verbose=0, device="cpu", policy_kwargs={"net_arch": net}, **hp)
            start = time.perf_counter()
            model.learn(total_timesteps=steps)
            best[mode][0] = max(best[mode][0], steps / (time.perf_counter() - start))
            vec.reset()
            k = 300
            start = time.perf_counter()
            for _ in range(k):
                vec.step(rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32))
            best[mode][1] = max(best[mode][1], k * n_envs / (time.perf_counter() - start))
    for vec in vecs.values():
        vec.close()
    return n_envs, best


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="*", default=["assist-residual-sac", "suppress-residual-sac", "smoke"])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=2, help="best of this many runs per mode (alternating)")
    parser.add_argument("--n-envs", type=int, default=None, help="envs (default: the config's n_envs)")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print("| config | envs | vec | training policy steps/s | env alone policy steps/s |")
    print("|---|---|---|---|---|")
    for name in args.configs:
        n, best = rates(name, args.steps, args.n_envs, args.repeats)
        for mode, (training, env_alone) in best.items():
            print(f"| {name} | {n} | {mode} | {training:.0f} | {env_alone:.0f} |", flush=True)
    print(f"(after: load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
