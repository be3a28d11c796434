"""Stable-baselines3 policies as controllers (``sac``, ``ppo``), loaded from the policies shipped in the package."""
from __future__ import annotations

import importlib.resources

import numpy as np

from .base import Controller


class PolicyController(Controller):
    """A trained SB3 policy; its actions in [-1, 1] (RescaleAction at training) are mapped to the env's box."""

    def __init__(self, env, algo: str, path=None, deterministic: bool = True):
        super().__init__(env)
        from stable_baselines3 import PPO, SAC

        from wrist_gym.rl import shipped_policy
        self.name = algo
        self.deterministic = deterministic
        if path is None:
            path, self.metadata = shipped_policy(algo, self.env.spec.id if self.env.spec else "WristGym/Wrist-v0")
        else:
            self.metadata = {}
        with importlib.resources.as_file(path) if not isinstance(path, str) else _nullcontext(path) as real:
            self.model = (SAC if algo == "sac" else PPO).load(str(real), device="cpu")
        if self.model.observation_space.shape != self.env.observation_space.shape:
            raise ValueError(f"the {algo} policy expects observations of shape {self.model.observation_space.shape}")

    def _act(self, obs, info):
        action, _ = self.model.predict(obs.astype(np.float32), deterministic=self.deterministic)
        action = np.clip(np.asarray(action, float), -1.0, 1.0)
        return self.low + 0.5 * (action + 1.0) * (self.high - self.low)


class _nullcontext:
    def __init__(self, value):
        self.value = value

    def __enter__(self):
        return self.value

    def __exit__(self, *exc):
        return False
