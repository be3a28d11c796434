"""Training stable-baselines3 policies on the wrist-gym environments, and loading the shipped ones.

    wrist-gym train --algo sac --env WristGym/Wrist-v0 --steps 60000 --out out/train

Conventions (SB3): actions normalised to [-1, 1] with 0 meaning zero torque (:class:`PolicyInterface`: ±1 is
the larger of the two limits of each axis, the env clips to its asymmetric box; a plain RescaleAction would
make the untrained policy's mean action a 2.5 N·m flexion torque), observations scaled by fixed constants
(angles ×10, velocities ×1) and rewards ×0.01 (fixed, so the shipped policy needs no running statistics),
vectorised training envs (``make_vec_env``; SB3's vec envs reset in the same step), a saved
``.zip`` plus a JSON with the library versions, the training configuration, steps, wall time and the
evaluation score. Randomisation per episode: the tremor preset (parkinsonian, essential, jbme), its seed, the
voluntary reference (hold, quasiperiodic) and the hand mass (± 20 %); the wrist has the Charles-lab passive
impedance, as in the benchmark scenarios.

Shipped policies live in ``wrist_gym/policies/<algo>_<env>.pt`` (+ ``.json``): the safe format of
:mod:`wrist_gym.learning` (a plain state dict read with ``torch.load(weights_only=True)``);
``wrist_gym.controllers.make("sac", env)`` loads the one trained on that env. Named configs with memory,
residual learning, randomisation without recompilation, checkpoints and curves: ``wrist-gym train --config``
(:func:`wrist_gym.learning.train_config`). :class:`RandomizedWristEnv` (a ``gymnasium.make`` per reset) is
kept for this plain path; :class:`wrist_gym.randomization.Randomized` writes into one compiled model.
"""
from __future__ import annotations

import importlib.resources
import json
import pathlib
import platform
import time
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence
    from importlib.abc import Traversable
    from typing import Any

    import numpy.typing as npt
    from stable_baselines3.common.base_class import BaseAlgorithm

ALGOS = ("sac", "ppo")
TRAIN_EPISODE_SECONDS = 2.0


class RandomizedWristEnv(gymnasium.Wrapper):
    """Re-creates the underlying env on every reset with a random tremor, reference and hand mass."""

    TREMORS = ("parkinsonian", "essential", "jbme")
    REFERENCES = ("hold", "quasiperiodic")

    def __init__(self, env_id: str, episode_seconds: float = TRAIN_EPISODE_SECONDS,
                 mass_range: Sequence[float] = (0.8, 1.2), **kwargs: Any) -> None:
        from .parameters import PASSIVE_IMPEDANCE
        self.env_id = env_id
        self.kwargs = dict(PASSIVE_IMPEDANCE, **kwargs, episode_seconds=episode_seconds)
        self.mass_range = mass_range
        self._rng = np.random.default_rng()
        super().__init__(gymnasium.make(env_id, **self.kwargs))

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        tremor = self.TREMORS[self._rng.integers(len(self.TREMORS))]
        reference = self.REFERENCES[self._rng.integers(len(self.REFERENCES))]
        mass = float(self._rng.uniform(*self.mass_range))
        hand = self.kwargs.get("hand", "paper")
        self.env.close()
        self.env = gymnasium.make(self.env_id, tremor=tremor, reference=reference, m=mass, **self.kwargs) \
            if hand == "paper" else gymnasium.make(self.env_id, tremor=tremor, reference=reference, **self.kwargs)
        return self.env.reset(seed=int(self._rng.integers(2**31)), options=options)


OBSERVATION_SCALE = np.array([10.0, 10.0, 1.0, 1.0, 10.0, 10.0, 1.0, 1.0])
REWARD_SCALE = 0.01


def action_scale(env: gymnasium.Env) -> np.ndarray:
    """Torque per unit normalised action on each axis: the larger of the two limits (N·m)."""
    space = env.unwrapped.action_space
    return np.maximum(np.abs(space.low), np.abs(space.high))


class PolicyInterface(gymnasium.Wrapper):
    """What a policy sees: scaled observations (float32), actions in [-1, 1] with 0 = no torque, scaled reward."""

    def __init__(self, env: gymnasium.Env) -> None:
        super().__init__(env)
        self.scale = action_scale(env)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(8,), dtype=np.float32)

    def observation(self, obs: npt.ArrayLike) -> np.ndarray:
        return (np.asarray(obs) * OBSERVATION_SCALE).astype(np.float32)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return self.observation(obs), info

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        torque = np.clip(np.asarray(action, float), -1.0, 1.0) * self.scale
        obs, reward, terminated, truncated, info = self.env.step(torque)
        return self.observation(obs), REWARD_SCALE * reward, terminated, truncated, info


def normalized(env: gymnasium.Env) -> PolicyInterface:
    return PolicyInterface(env)


def versions() -> dict:
    import mujoco
    import stable_baselines3
    import torch

    import wrist_gym
    return {"python": platform.python_version(), "wrist_gym": wrist_gym.__version__, "mujoco": mujoco.__version__,
            "gymnasium": gymnasium.__version__, "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__, "numpy": np.__version__}


def evaluate(model: BaseAlgorithm, env_id: str, episodes: int = 3, seconds: float = 4.0, seed: int = 1000) -> float:
    """Mean episode return (the env's reward) on hold + parkinsonian, deterministic actions."""
    returns = []
    for i in range(episodes):
        from .parameters import PASSIVE_IMPEDANCE
        env = normalized(gymnasium.make(env_id, tremor="parkinsonian", reference="hold", episode_seconds=seconds,
                                        **PASSIVE_IMPEDANCE))
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward / REWARD_SCALE
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def train(algo: str, env_id: str, steps: int, out: str | pathlib.Path, seed: int = 0, n_envs: int = 2,
          progress_bar: bool = True) -> pathlib.Path:
    """Train and save ``<out>/<algo>_<env>.zip`` and its ``.json``; returns the zip path."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.env_util import make_vec_env

    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
    import wrist_gym  # noqa: F401
    if env_id not in gymnasium.registry:
        raise ValueError(f"unknown env {env_id!r}; valid: {', '.join(e for e in gymnasium.registry if e.startswith('WristGym/'))}")
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    vec = make_vec_env(lambda: normalized(RandomizedWristEnv(env_id)), n_envs=n_envs, seed=seed)
    config = {"algo": algo, "env_id": env_id, "steps": int(steps), "seed": seed, "n_envs": n_envs,
              "episode_seconds": TRAIN_EPISODE_SECONDS, "randomization": {"tremor": RandomizedWristEnv.TREMORS,
              "reference": RandomizedWristEnv.REFERENCES, "hand_mass": [0.8, 1.2]},
              "passive_impedance": True, "action_normalization": "[-1, 1], 0 = no torque, 1 = max(|low|, |high|)",
              "observation_scale": OBSERVATION_SCALE.tolist(), "reward_scale": REWARD_SCALE}
    if algo == "sac":
        model = SAC("MlpPolicy", vec, seed=seed, verbose=0, learning_starts=2000, batch_size=256,
                    policy_kwargs={"net_arch": [128, 128]}, train_freq=2, gradient_steps=1)
    else:
        model = PPO("MlpPolicy", vec, seed=seed, verbose=0, n_steps=1024, batch_size=256,
                    policy_kwargs={"net_arch": [128, 128]})
    start = time.perf_counter()
    model.learn(total_timesteps=int(steps), progress_bar=progress_bar)
    wall = time.perf_counter() - start
    name = f"{algo}_{env_id.split('/')[-1]}"
    path = out / f"{name}.zip"
    model.save(path)
    score = evaluate(model, env_id)
    metadata = {"name": name, "config": config, "versions": versions(), "wall_time_s": wall,
                "evaluation": {"scenario": "hold + parkinsonian, 4 s, 3 seeds", "mean_return": score}}
    (out / f"{name}.json").write_text(json.dumps(metadata, indent=2))
    return path


def has_shipped_policy(algo: str, env_id: str) -> bool:
    name = f"{algo}_{env_id.split('/')[-1]}"
    return importlib.resources.files("wrist_gym.policies").joinpath(f"{name}.pt").is_file()


def shipped_policies() -> dict:
    """name -> metadata of every policy shipped in ``wrist_gym/policies`` (``<algo>_<env>.pt`` + ``.json``)."""
    folder = importlib.resources.files("wrist_gym.policies")
    return {p.name[:-3]: json.loads(folder.joinpath(p.name[:-3] + ".json").read_text())
            for p in folder.iterdir() if p.name.endswith(".pt")}


def shipped_policy(algo: str, env_id: str) -> tuple[Traversable, dict[str, Any]]:
    """(.pt Traversable, metadata) of the policy shipped for (algo, env), or a ValueError listing what ships."""
    name = f"{algo}_{env_id.split('/')[-1]}"
    folder = importlib.resources.files("wrist_gym.policies")
    path = folder.joinpath(f"{name}.pt")
    if not path.is_file():
        available = sorted(shipped_policies())
        raise ValueError(f"no shipped {algo} policy for {env_id}; shipped: {', '.join(available) or 'none'}")
    return path, json.loads(folder.joinpath(f"{name}.json").read_text())
