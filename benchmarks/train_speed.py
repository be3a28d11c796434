"""Training throughput of ``wrist-gym train`` with its two ways of stepping the envs (``--vec``).

    python -m wrist_gym.benchmarks.train_speed [--configs assist-residual-sac suppress-residual-sac smoke]
                                               [--steps 1500] [--n-envs N]

For each named config: SAC as ``train_config`` builds it (its hyperparameters, ``learning_starts`` capped at a
third of ``--steps``, one torch thread), trained for ``--steps`` policy steps on
:class:`wrist_gym.learning.BatchedTrainingEnv` (``batched``) and on SB3's ``SubprocVecEnv`` (``DummyVecEnv``
for one env: ``subproc``); prints training policy steps/s and the env alone (random actions, no learning).
Needs the ``rl`` extra (stable-baselines3).
"""
from __future__ import annotations

import argparse
import functools
import os
import time

import numpy as np


def rates(name, mode, steps, n_envs=None):
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from wrist_gym.learning import get_config, make_batched_training_env, make_training_env
    torch.set_num_threads(1)
    config = get_config(name)
    n_envs = int(n_envs or config["n_envs"])
    hp = dict(config["hyperparameters"])
    net = hp.pop("net_arch")
    hp["learning_starts"] = min(hp["learning_starts"], steps // 3)
    if mode == "batched":
        vec = make_batched_training_env(config, n_envs)
    else:
        factories = [functools.partial(make_training_env, config, i) for i in range(n_envs)]
        vec = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    vec.seed(0)
    model = SAC("MlpPolicy", vec, seed=0, verbose=0, device="cpu", policy_kwargs={"net_arch": net}, **hp)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    training = steps / (time.perf_counter() - start)
    vec.reset()
    rng = np.random.default_rng(0)
    k = 300
    start = time.perf_counter()
    for _ in range(k):
        vec.step(rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32))
    env_alone = k * n_envs / (time.perf_counter() - start)
    vec.close()
    return n_envs, training, env_alone


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="*", default=["assist-residual-sac", "suppress-residual-sac", "smoke"])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--n-envs", type=int, default=None, help="envs (default: the config's n_envs)")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print("| config | envs | vec | training policy steps/s | env alone policy steps/s |")
    print("|---|---|---|---|---|")
    for name in args.configs:
        for mode in ("batched", "subproc"):
            n, training, env_alone = rates(name, mode, args.steps, args.n_envs)
            print(f"| {name} | {n} | {mode} | {training:.0f} | {env_alone:.0f} |", flush=True)
    print(f"(after: load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
