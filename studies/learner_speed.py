"""Training throughput of the learners against their own env's rate, and sbx's SAC against SB3's, in one run.

    python -m studies.learner_speed [--parts ars ppo sac] [--env-id WristGym/WristSuppress-v1] [--repeats 2]
                                    [--env-steps 300] [--ppo-rollouts 2] [--sac-steps 1500]

Every rate is in policy steps/s; every ratio is of two rates measured in this process, alternating, best of
``--repeats`` (so the ratios travel between machines and the absolute rates do not):

* ``ars``: the ``suppress-v1-residual-ars`` config's iterations (its ``2 · directions`` rollouts of one episode, as
  :func:`wrist_gym.rl.ars.train_ars` runs them, one worker process and its configured ``workers``) against
  :class:`wrist_gym.rl.vec_env.BatchedTrainingEnv` of the same ``2 · directions`` envs under random actions;
* ``ppo``: ``suppress-recurrent-ppo`` (RecurrentPPO, ``--ppo-rollouts`` rollouts of ``n_steps`` and their
  updates), and the same config with an MLP ``ppo``, against the batched env of its ``n_envs``; then both on
  :data:`PPO_MORE_ENVS` envs, the rollout's size kept (SB3's forward passes batch over the envs);
* ``sac``: ``suppress-v1-residual-sac`` with SB3's SAC (torch) and, where the ``sbx-rl`` package is installed, sbx's
  SAC (JAX): the same hyperparameters and ``net_arch``, ``learning_starts`` capped at a third of
  ``--sac-steps``, the config's ``n_envs``, one thread each (``torch.set_num_threads(1)``; XLA's CPU client on
  one thread); each model is built once and warmed past ``learning_starts`` (JAX compiles there), then timed
  over ``--sac-steps`` more steps of training per repeat (the warm-up rates are printed apart).

Each config's ``env_id`` is replaced by ``--env-id``. Needs the ``rl`` extra (stable-baselines3, sb3-contrib).
"""
from __future__ import annotations

import argparse
import os
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence
    from typing import Any

#: PPO's second measure: this many envs, the rollout's size kept (``n_steps`` ÷ the envs each)
PPO_MORE_ENVS = 8
#: XLA on one CPU thread (read when JAX starts: set before sbx is imported)
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


def _config(name: str, env_id: str, **changes: Any) -> dict:
    from wrist_gym.rl.configs import get_config
    config = get_config(name)
    config["env_id"] = env_id
    config.update(changes)
    return config


def _best(candidates: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """{name: the best of ``repeats`` rates}, the candidates alternating within each repeat."""
    best = dict.fromkeys(candidates, 0.0)
    for _ in range(repeats):
        for name, measure in candidates.items():
            best[name] = max(best[name], measure())
    return best


def env_rate(vec: Any, steps: int, seed: int = 0) -> float:
    """Policy steps/s of a training vec env under uniform random actions (its ended envs reset as in training).

    :param vec: the SB3 ``VecEnv``.
    :param steps: the vector steps timed.
    :param seed: the actions' seed.
    :returns: policy steps/s, all envs together.
    """
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps, vec.num_envs, 2)).astype(np.float32)
    vec.seed(seed)
    vec.reset()
    start = time.perf_counter()
    for a in actions:
        vec.step(a)
    return steps * vec.num_envs / (time.perf_counter() - start)


def ars_rates(env_id: str, env_steps: int, repeats: int) -> tuple[int, dict[str, float]]:
    """ARS iterations against the batched env of the same envs.

    :param env_id: the env.
    :param env_steps: vector steps of the env-alone measure (at least an episode's, as many as an iteration).
    :param repeats: best of this many, alternating.
    :returns: (envs, {candidate: policy steps/s}).
    """
    from wrist_gym.rl import ars
    from wrist_gym.rl.front_end import FrontEndSpec
    from wrist_gym.rl.vec_env import make_batched_training_env, make_training_env

    config = _config("suppress-v1-residual-ars", env_id)
    hp = dict(ars.DEFAULTS, **config["hyperparameters"])
    n = 2 * int(hp["directions"])
    probe = make_training_env(config)
    episode = int(np.ceil(round(config["episode_seconds"] / probe.unwrapped.control_dt)
                          / FrontEndSpec.from_json(config["front_end"]).action_repeat))
    size = probe.front.size
    probe.close()
    env = make_batched_training_env(config, n)
    rng = np.random.default_rng(0)
    weights = 0.03 * rng.standard_normal((n, 2, size))
    mean, std = np.zeros(size), np.ones(size)
    seeds = list(range(ars.SEED_OFFSET, ars.SEED_OFFSET + n))

    def iteration(workers):
        def measure():
            start = time.perf_counter()
            _, _, seen = pool.rollouts(weights, mean, std, seeds, episode)
            return seen[0] / (time.perf_counter() - start)
        pool = ars._Workers(config, n, workers)
        pool.rollouts(weights, mean, std, seeds, 2)          # workers started, their envs built
        measure.pool = pool
        return measure

    # the env alone over as many steps as an iteration: a short measure would catch a quiet spell of a shared machine
    candidates = {"env alone": lambda: env_rate(env, max(env_steps, episode)), "ars, 1 worker": iteration(1)}
    if int(hp["workers"]) > 1:
        candidates[f"ars, {int(hp['workers'])} workers"] = iteration(int(hp["workers"]))
    best = _best(candidates, repeats)
    env.close()
    for measure in candidates.values():
        if hasattr(measure, "pool"):
            measure.pool.close()
    return n, best


def _learn_rate(make: Callable[[], Any], steps: int) -> float:
    model = make()
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return model.num_timesteps / (time.perf_counter() - start)


def ppo_rates(env_id: str, env_steps: int, rollouts: int, repeats: int,
              n_envs: int | None = None) -> tuple[int, dict[str, float]]:
    """RecurrentPPO and PPO (``suppress-recurrent-ppo``'s settings) against the batched env of its envs.

    :param env_id: the env.
    :param env_steps: vector steps of the env-alone measure (at least as many as the training run's).
    :param rollouts: rollouts of ``n_steps`` (and their updates) timed per run.
    :param repeats: best of this many, alternating.
    :param n_envs: the envs (None: the config's); the rollout keeps the config's size (``n_steps`` ÷ the envs
        each), so the updates per policy step stay the same.
    :returns: (envs, {candidate: policy steps/s}).
    """
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    from wrist_gym.rl.vec_env import make_batched_training_env

    config = _config("suppress-recurrent-ppo", env_id)
    own = int(config.get("n_envs", 1))
    n = own if n_envs is None else int(n_envs)
    hp = dict(config["hyperparameters"])
    hp["n_steps"] = max(1, hp["n_steps"] * own // n)
    net = hp.pop("net_arch")
    lstm = hp.pop("lstm_hidden_size")
    steps = rollouts * hp["n_steps"] * n
    vec = make_batched_training_env(config, n)

    def recurrent():
        return RecurrentPPO("MlpLstmPolicy", vec, seed=0, verbose=0, device="cpu",
                            policy_kwargs={"net_arch": net, "lstm_hidden_size": lstm}, **hp)

    def mlp():
        return PPO("MlpPolicy", vec, seed=0, verbose=0, device="cpu", policy_kwargs={"net_arch": net}, **hp)

    best = _best({"env alone": lambda: env_rate(vec, max(env_steps, steps // n)),
                  "recurrent-ppo": lambda: _learn_rate(recurrent, steps),
                  "ppo (mlp)": lambda: _learn_rate(mlp, steps)}, repeats)
    vec.close()
    return n, best


def _steady(make: Callable[[], Any], warm: int, steps: int, first: dict, name: str) -> Callable[[], float]:
    """A measure of one model's training rate once warm: built and trained ``warm`` steps now (past
    ``learning_starts``: JAX compiles here), then each call trains ``steps`` more."""
    model = make()
    start = time.perf_counter()
    model.learn(total_timesteps=warm)
    first[name] = model.num_timesteps / (time.perf_counter() - start)

    def measure():
        before, start = model.num_timesteps, time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        return (model.num_timesteps - before) / (time.perf_counter() - start)
    return measure


def sac_rates(env_id: str, env_steps: int, steps: int, repeats: int) -> tuple[int, dict[str, float]]:
    """SB3's SAC and (if installed) sbx's SAC on ``suppress-residual-sac``, and its batched env alone.

    Each SAC model is built once and warmed past ``learning_starts`` (capped at ``steps // 3``; JAX compiles
    there); its rate is that of ``steps`` more steps of training, the best of the repeats. The rates of the
    warm-up runs (the first ``learning_starts + steps // 3`` steps, compilation included) are printed apart.

    :param env_id: the env.
    :param env_steps: vector steps of the env-alone measure.
    :param steps: policy steps per timed training run.
    :param repeats: best of this many, alternating.
    :returns: (envs, {candidate: policy steps/s}).
    """
    os.environ.setdefault("XLA_FLAGS", XLA_ONE_THREAD)
    from stable_baselines3 import SAC

    from wrist_gym.rl.vec_env import make_batched_training_env

    config = _config("suppress-v1-residual-sac", env_id)
    n = int(config.get("n_envs", 1))
    hp = dict(config["hyperparameters"])
    net = hp.pop("net_arch")
    hp["learning_starts"] = min(hp["learning_starts"], steps // 3)
    warm = hp["learning_starts"] + steps // 3
    vecs = {"env alone": make_batched_training_env(config, n), "sb3 sac": make_batched_training_env(config, n)}
    makers = {"sb3 sac": lambda: SAC("MlpPolicy", vecs["sb3 sac"], seed=0, verbose=0, device="cpu",
                                     policy_kwargs={"net_arch": net}, **hp)}
    try:
        import sbx
    except ImportError:
        print("(sbx-rl not installed: sbx's SAC left out)")
    else:
        vecs["sbx sac"] = make_batched_training_env(config, n)
        makers["sbx sac"] = lambda: sbx.SAC("MlpPolicy", vecs["sbx sac"], seed=0, verbose=0,
                                            policy_kwargs={"net_arch": net}, **hp)
    first: dict[str, float] = {}
    candidates = {"env alone": lambda: env_rate(vecs["env alone"], env_steps)}
    candidates.update({name: _steady(make, warm, steps, first, name) for name, make in makers.items()})
    best = _best(candidates, repeats)
    print("(warm-up runs of " + str(warm) + " steps, compilation included: "
          + ", ".join(f"{name} {rate:.0f} policy steps/s" for name, rate in first.items()) + ")")
    for vec in vecs.values():
        vec.close()
    return n, best


def markdown(env_id: str, parts: Sequence[str] = ("ars", "ppo", "sac"), repeats: int = 2, env_steps: int = 300,
             ppo_rollouts: int = 2, sac_steps: int = 1500) -> list[str]:
    """Measure ``parts`` on ``env_id`` and return the table (markdown lines): each candidate's policy steps/s,
    ÷ the batched env alone of the same envs, and SAC ÷ SB3's SAC.

    :param env_id: replaces every config's ``env_id``.
    :param parts: ``ars``, ``ppo``, ``sac``.
    :param repeats: best of this many runs per candidate (alternating).
    :param env_steps: vector steps of each env-alone measure.
    :param ppo_rollouts: PPO rollouts per run.
    :param sac_steps: SAC policy steps per timed run.
    :returns: the lines.
    """
    lines = ["| part | envs | candidate | policy steps/s | ÷ env alone | ÷ sb3 sac |", "|---|---|---|---|---|---|"]
    for part in parts:
        if part == "ars":
            runs = [ars_rates(env_id, env_steps, repeats)]
        elif part == "ppo":                 # the config's envs, and as many as ARS batches (the rollout's size kept)
            runs = [ppo_rates(env_id, env_steps, ppo_rollouts, repeats, n) for n in (None, PPO_MORE_ENVS)]
        else:
            runs = [sac_rates(env_id, env_steps, sac_steps, repeats)]
        for n, best in runs:
            for name, rate in best.items():
                sac = f"{rate / best['sb3 sac']:.2f}" if "sb3 sac" in best and name.endswith("sac") else ""
                lines.append(f"| {part} | {n} | {name} | {rate:.0f} | {rate / best['env alone']:.2f} | {sac} |")
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    """Print the rates and their ratios (markdown tables).

    :param argv: the command line (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="*", default=["ars", "ppo", "sac"], choices=["ars", "ppo", "sac"])
    parser.add_argument("--env-id", default="WristGym/WristSuppress-v1", help="replaces every config's env_id")
    parser.add_argument("--repeats", type=int, default=2, help="best of this many runs per candidate (alternating)")
    parser.add_argument("--env-steps", type=int, default=300,
                        help="vector steps of each env-alone measure (ars, ppo: at least as many as the learner's run)")
    parser.add_argument("--ppo-rollouts", type=int, default=2, help="PPO rollouts (n_steps each) per run")
    parser.add_argument("--sac-steps", type=int, default=1500, help="SAC policy steps per timed run (and 3x the learning_starts cap)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    import torch
    torch.set_num_threads(args.threads)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; env {args.env_id}")
    print("\n".join(markdown(args.env_id, args.parts, args.repeats, args.env_steps, args.ppo_rollouts,
                              args.sac_steps)))
    print(f"(after: load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
