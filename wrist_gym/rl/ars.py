"""Augmented Random Search ([Mania2018]; V1-t, or V2-t with ``normalize``) for a linear residual policy.

``wrist-gym train <an "algo": "ars" config>`` runs :func:`train_ars` (through :func:`wrist_gym.rl.train.train`). The
policy is linear in the front end's observation (the env's observation, the history window and the base controller's
action; see :class:`wrist_gym.rl.front_end.PolicyFrontEnd`)::

    action = clip(W (x − μ) / σ, −1, 1)        residual torque = residual_limit · action (then high-passed)

μ, σ are the running mean and standard deviation of every observation seen in training with ``normalize`` true (ARS
"V2"), else 0 and 1 (ARS "V1", what the shipped configs run: ``normalize = false`` in ``configs/defaults.toml``;
their observations are already in comparable units). One iteration draws
``directions`` perturbations δ_k of W, runs the pair W ± ν δ_k on **the same seed** (the same patient, tremor, reference
and noise: common random numbers, so that the pair's difference measures δ_k and not the draw), keeps the ``top``
directions by max(r⁺, r⁻) (the "-t") and steps ``W += α / (top · σ_R) Σ_k (r⁺_k − r⁻_k) δ_k`` with σ_R the standard
deviation of the kept returns. All 2·``directions`` rollouts of an iteration run at once in one
:class:`wrist_gym.rl.vec_env.BatchedTrainingEnv` (the physics batched on threads).

The return of a rollout is the task's reward summed over one episode; an episode that ends early (the hand out of its
range, a diverging simulation) is charged its remaining steps at the worst reward it had, so that ending early never
pays. W = 0 is the base controller exactly, so training starts from it.

Why ARS here (the design decision, also in docs/rl.md): the base controllers leave a small residual error, whose reward
differences between nearby policies are far below the noise of a fresh random draw; paired rollouts on one seed see
them, a critic fitted from single transitions (SAC) did not in 12–30 min of training. A linear policy on a window of the
sensed motion is a learned linear filter (FIR) on the motion: it cannot do anything out of its training distribution
that a filter could not, and it costs 0.3 µs a step.

Saved as the safe format (``<name>.pt`` with ``linear.weight``, ``linear.bias`` = W/σ, −W μ/σ, read with
``torch.load(weights_only=True)``; ``<name>.json``), run by ``controllers.make("ars", env)``.
"""
from __future__ import annotations

import json
import math
import pathlib
import time
from typing import TYPE_CHECKING

import numpy as np

from .cards import policy_metadata
from .curve import plot_curve
from .evaluate import evaluate
from .front_end import FrontEndSpec
from .policy_file import save_weights
from .vec_env import make_batched_training_env, make_training_env

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .vec_env import BatchedTrainingEnv

#: hyperparameters of an ARS config (``"hyperparameters"``) and their defaults
DEFAULTS = {"directions": 8, "top": 8, "step_size": 0.02, "noise": 0.03, "sigma_floor": 1e-2, "workers": 2,
            "normalize": True}
#: seeds of training rollouts start here (the suites use 0, 1, 2, …; evaluation 900, 901)
SEED_OFFSET = 100_000


class RunningStats:
    """Count, mean and M2 of observation vectors ([Chan1979] parallel update): μ and σ of ARS V2.

    :param size: the observation's size.
    """

    def __init__(self, size: int) -> None:
        self.count, self.mean, self.m2 = 0, np.zeros(size), np.zeros(size)

    def update(self, count: int, mean: np.ndarray, m2: np.ndarray) -> None:
        """Merge the statistics of a batch of observations.

        :param count: the batch's count.
        :param mean: its mean.
        :param m2: its sum of squared deviations from its mean.
        """
        if count == 0:
            return
        total = self.count + count
        delta = mean - self.mean
        self.mean = self.mean + delta * count / total
        self.m2 = self.m2 + m2 + delta**2 * self.count * count / total
        self.count = total

    def std(self, floor: float) -> np.ndarray:
        """The standard deviation of every component, at least ``floor``.

        :param floor: the smallest σ returned (ones before two observations).
        :returns: σ.
        """
        if self.count < 2:
            return np.ones_like(self.mean)
        return np.maximum(np.sqrt(self.m2 / (self.count - 1)), floor)

    def to_json(self) -> dict:
        """The statistics as JSON (for ``ars_state.json``).

        :returns: ``count``, ``mean`` and ``m2``.
        """
        return {"count": self.count, "mean": self.mean.tolist(), "m2": self.m2.tolist()}

    @classmethod
    def from_json(cls, data: dict) -> RunningStats:
        """The statistics of :meth:`to_json`.

        :param data: the JSON object.
        :returns: the statistics.
        """
        stats = cls(len(data["mean"]))
        stats.count, stats.mean, stats.m2 = int(data["count"]), np.asarray(data["mean"]), np.asarray(data["m2"])
        return stats


def rollouts(vec: BatchedTrainingEnv, weights: np.ndarray, mean: np.ndarray, std: np.ndarray,
             seeds: Sequence[int], episode_steps: int) -> tuple[np.ndarray, np.ndarray, tuple[int, np.ndarray, np.ndarray]]:
    """One episode per env with env i acting clip(weights[i] (x − mean) / std).

    An early end is charged its missing steps at the episode's worst reward.

    :param vec: the batched training env, one env per rollout.
    :param weights: one W per env.
    :param mean: μ.
    :param std: σ.
    :param seeds: one seed per env.
    :param episode_steps: the episode's length in policy steps.
    :returns: (returns, ended early, (count, mean, M2) of the observations seen).
    """
    n = vec.num_envs
    obs = vec.reset_seeded(seeds).astype(np.float64)
    returns, worst = np.zeros(n), np.full(n, np.inf)
    steps, ended = np.zeros(n, int), np.zeros(n, bool)
    alive = np.ones(n, bool)
    seen = []
    while alive.any():
        seen.append(obs[alive])                       # a boolean index is a copy already
        actions = np.clip(np.einsum("nij,nj->ni", weights, (obs - mean) / std), -1.0, 1.0)
        obs, rewards, dones, infos = vec.step(actions.astype(np.float32))
        obs = obs.astype(np.float64)
        rewards = rewards.astype(np.float64)
        returns[alive] += rewards[alive]
        worst[alive] = np.minimum(worst[alive], rewards[alive])
        steps[alive] += 1
        for i in np.flatnonzero(alive & dones).tolist():
            if not infos[i].get("TimeLimit.truncated", False):
                ended[i] = True
                returns[i] += max(episode_steps - steps[i], 0) * min(worst[i], 0.0)
        alive &= ~dones
    seen = np.concatenate(seen)
    centred = seen - seen.mean(axis=0)
    return returns, ended, (len(seen), seen.mean(axis=0), (centred**2).sum(axis=0))


class _Workers:
    """The 2·directions rollouts of an iteration split over ``workers`` processes (each one batched env of
    its share of them), or run in this process for one worker. The same results either way (tested)."""

    def __init__(self, config: dict, n_envs: int, workers: int) -> None:
        self.n_envs, self.workers = n_envs, max(1, min(int(workers), n_envs))
        self.shares = np.array_split(np.arange(n_envs), self.workers)
        if self.workers == 1:
            self.vec, self.pool = make_batched_training_env(config, n_envs), None
        else:
            import multiprocessing
            self.vec = None
            context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods()
                                                  else "spawn")
            self.pool = context.Pool(self.workers, initializer=_init_worker, initargs=(config,))

    def rollouts(self, weights, mean, std, seeds, episode_steps):
        if self.pool is None:
            return rollouts(self.vec, weights, mean, std, seeds, episode_steps)
        seeds = np.asarray(seeds)
        parts = self.pool.starmap(_worker_rollouts, [(weights[s], mean, std, seeds[s].tolist(), episode_steps)
                                                     for s in self.shares], chunksize=1)
        returns = np.concatenate([p[0] for p in parts])
        ended = np.concatenate([p[1] for p in parts])
        stats = RunningStats(len(mean))
        for _, _, seen in parts:
            stats.update(*seen)
        return returns, ended, (stats.count, stats.mean, stats.m2)

    def close(self):
        if self.pool is not None:
            self.pool.close()
            self.pool.join()
        else:
            self.vec.close()


_WORKER = {}


def _init_worker(config):
    import torch
    torch.set_num_threads(1)
    _WORKER["config"] = config


def _worker_rollouts(weights, mean, std, seeds, episode_steps):
    """In a worker: the rollouts on its batched env of len(seeds) envs (built on first use, one per size)."""
    n = len(seeds)
    if n not in _WORKER:
        _WORKER[n] = make_batched_training_env(_WORKER["config"], n, threads=1)
    return rollouts(_WORKER[n], weights, mean, std, seeds, episode_steps)


def folded(weights: np.ndarray, mean: np.ndarray, std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(W', b') with W' x + b' = W (x − μ) / σ: the linear layer a saved policy holds.

    :param weights: W.
    :param mean: μ.
    :param std: σ.
    :returns: W' and b'.
    """
    w = weights / std
    return w, -w @ mean


def train_ars(config: dict, folder: pathlib.Path, steps: int, wall_s: float, seed: int = 0, resume: bool = False,
              progress_bar: bool = False) -> pathlib.Path:
    """ARS on ``config`` (see the module docstring).

    Stops after ``steps`` policy steps (all rollouts together) or ``wall_s`` seconds of training.

    :param config: the training config (:mod:`wrist_gym.rl.configs`), its ``ars`` hyperparameters included.
    :param folder: gets ``ars_state.json`` (resumable), ``curve.json``, ``curve.png`` and the safe policy.
    :param steps: the budget in policy steps.
    :param wall_s: the budget in seconds.
    :param seed: the training seed.
    :param resume: whether to continue from ``folder``'s ``ars_state.json``.
    :param progress_bar: whether to show a progress bar.
    :returns: the .pt path.
    :raises ValueError: for unknown or inconsistent ARS hyperparameters.
    """
    hp = dict(DEFAULTS, **config.get("hyperparameters", {}))
    unknown = sorted(set(hp) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown ARS hyperparameter(s) {unknown}; valid: {', '.join(DEFAULTS)}")
    directions, top = int(hp["directions"]), int(hp["top"])
    if not 1 <= top <= directions:
        raise ValueError(f"ARS needs 1 <= top <= directions, got top={top}, directions={directions}")
    name = config["name"]
    probe = make_training_env(config)
    control_steps = int(round(config["episode_seconds"] / probe.unwrapped.control_dt))
    episode_steps = math.ceil(control_steps / FrontEndSpec.from_json(config["front_end"]).action_repeat)
    size = probe.front.size
    probe.close()
    vec = _Workers(config, 2 * directions, hp["workers"])
    state_path = folder / "ars_state.json"
    if resume and state_path.is_file():
        saved = json.loads(state_path.read_text())
        theta = np.asarray(saved["weights"])
        stats = RunningStats.from_json(saved["stats"])
        rng = np.random.default_rng()
        rng.bit_generator.state = saved["rng"]
        iteration, used, wall_before, curve = saved["iteration"], saved["steps"], saved["wall_s"], saved["curve"]
    else:
        theta, stats = np.zeros((2, size)), RunningStats(size)
        rng = np.random.default_rng([seed, 0xA125])
        iteration, used, wall_before, curve = 0, 0, 0.0, []
    base_eval = evaluate(config, lambda x: np.zeros(2)) if config["front_end"].get("residual") else None
    start = time.perf_counter()

    def elapsed():
        return wall_before + time.perf_counter() - start

    def moments():
        """(μ, σ) the policy divides by: the running statistics (V2) or none (V1, ``normalize`` false)."""
        if hp["normalize"]:
            return stats.mean, stats.std(hp["sigma_floor"])
        return np.zeros(size), np.ones(size)

    def predict_with(weights):
        w, b = folded(weights, *moments())
        return lambda x: np.clip(w @ np.asarray(x, float) + b, -1.0, 1.0)

    def record(extra=None):
        result = evaluate(config, predict_with(theta))
        result.update(steps=int(used), iterations=int(iteration), wall_s=elapsed(), **(extra or {}))
        if base_eval:
            result["base_reduction_db"], result["base_return"] = base_eval["reduction_db"], base_eval["mean_return"]
        curve.append(result)
        state_path.write_text(json.dumps({"weights": theta.tolist(), "stats": stats.to_json(),
                                          "rng": rng.bit_generator.state, "iteration": iteration, "steps": used,
                                          "wall_s": result["wall_s"], "curve": curve}))
        (folder / "curve.json").write_text(json.dumps({"curve": curve, "wall_before": result["wall_s"]}, indent=1))
        plot_curve(curve, folder / "curve.png", f"{name} (ARS, seed {seed})")
        print(f"[{name}] iteration {iteration} steps {used} wall {result['wall_s']:.0f} s return "
              f"{result['mean_return']:.1f} reduction {result['reduction_db']:.1f} dB ended early "
              f"{result['ended_early']}", flush=True)

    if not curve:
        record()
    bar = None
    if progress_bar:
        from tqdm.auto import tqdm
        bar = tqdm(total=steps, initial=min(used, steps), unit="step", desc=name)
    eval_every = max(int(config.get("eval_every_iterations", 5)), 1)
    train_returns = []
    while used < steps and elapsed() < wall_s:
        deltas = rng.standard_normal((directions, 2, size))
        weights = np.concatenate([theta + hp["noise"] * deltas, theta - hp["noise"] * deltas])
        pair_seeds = (SEED_OFFSET + seed * 1_000_003 + iteration * directions + np.arange(directions)).tolist()
        mean, std = moments()
        returns, ended, seen = vec.rollouts(weights, mean, std, pair_seeds + pair_seeds, episode_steps)
        plus, minus = returns[:directions], returns[directions:]
        keep = np.argsort(np.maximum(plus, minus))[directions - top:]
        sigma = float((plus[keep] - minus[keep]).std())
        if sigma > 0:
            theta = theta + hp["step_size"] / (top * sigma) * np.einsum("k,kij->ij", plus[keep] - minus[keep],
                                                                        deltas[keep])
        stats.update(*seen)
        used += int(seen[0])
        iteration += 1
        train_returns.append(float(returns.mean()))
        if bar is not None:
            bar.update(int(seen[0]))
        if iteration % eval_every == 0:
            record({"train_return": float(np.mean(train_returns)), "train_ended_early": int(ended.sum())})
            train_returns = []
    if bar is not None:
        bar.close()
    if curve[-1]["iterations"] != iteration:
        record()
    vec.close()
    final = curve[-1]
    w, b = folded(theta, *moments())
    import torch
    weights = {"linear.weight": torch.tensor(w, dtype=torch.float64), "linear.bias": torch.tensor(b, dtype=torch.float64)}
    meta, card = policy_metadata(config, seed=seed, steps=used, wall_s=final["wall_s"],
                                          n_envs=2 * directions, vec_mode="batched",
                                          budget={"steps": steps, "wall_s": wall_s}, curve=curve,
                                          base_eval=base_eval, final=final, net_arch=[])
    meta["training"]["iterations"] = int(iteration)
    return save_weights(weights, folder / name, meta, card)
