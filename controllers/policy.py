"""Stable-baselines3 policies as controllers (``sac``, ``ppo``), loaded from the policies shipped in the package."""
from __future__ import annotations

import importlib.resources

import numpy as np

from .base import Controller


class PolicyController(Controller):
    """A trained SB3 policy, seeing the env through :class:`wrist_gym.rl.PolicyInterface`'s fixed scalings."""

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
        from wrist_gym.rl import action_scale
        self._scale = action_scale(self.env)
        if self.model.observation_space.shape != self.env.observation_space.shape:
            raise ValueError(f"the {algo} policy expects observations of shape {self.model.observation_space.shape}")

    def _act(self, obs, info):
        from wrist_gym.rl import OBSERVATION_SCALE
        action, _ = self.model.predict((obs * OBSERVATION_SCALE).astype(np.float32), deterministic=self.deterministic)
        return np.clip(np.asarray(action, float), -1.0, 1.0) * self._scale


class _nullcontext:
    def __init__(self, value):
        self.value = value

    def __enter__(self):
        return self.value

    def __exit__(self, *exc):
        return False
