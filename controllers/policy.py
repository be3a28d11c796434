"""Learned policies as controllers (``sac``, ``ppo``, ``ars``, ``policy:<name>``), loaded safely.

A policy is ``<name>.pt`` (the actor's tensors, read with ``torch.load(weights_only=True)``) + ``<name>.json``
(its front end: history window, residual base controller, action repeat; see :mod:`wrist_gym.rl.policy_file`). A
stable-baselines3 ``.zip`` is read the same way (its ``policy.pth`` as weights only; nothing is unpickled).
The controller runs the same front end as training: the window and the base controller see every control
step, the network acts every ``action_repeat`` steps.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .base import Controller, task_of

if TYPE_CHECKING:
    import os

    import gymnasium


class PolicyController(Controller):
    tasks = ("assist", "suppress")

    def __init__(self, env: gymnasium.Env, algo: str | None = None, path: str | os.PathLike[str] | None = None,
                 deterministic: bool = True) -> None:
        from wrist_gym.rl.front_end import FrontEndSpec, PolicyFrontEnd
        from wrist_gym.rl.policy_file import load_policy
        self.name = algo or "policy"
        if path is None:                             # the shipped one trained for this env's device, task, plant
            from wrist_gym.rl.shipped import find
            path, _ = find(algo, env)
        self.policy = load_policy(path)
        self.metadata = self.policy.config.get("metadata", self.policy.config)
        task = task_of(env.unwrapped)
        spec = self.policy.spec() or FrontEndSpec(task=task, history=0)
        if spec.task != task:
            raise ValueError(f"the policy {path} was trained on task {spec.task!r}, not {task!r}")
        super().__init__(env)
        self.deterministic = deterministic           # the actor's mean action (the only mode of a safe policy)
        self.front = PolicyFrontEnd(env, spec)
        if self.policy.actor.input_size != self.front.size:
            raise ValueError(f"the policy {path} expects observations of size {self.policy.actor.input_size}, its "
                             f"front end on this env gives {self.front.size}")
        self._action = np.zeros(2)

    def _reset(self):
        self.front.reset()
        self._action = np.zeros(2)

    def _act(self, obs, info):
        self.front.sense(obs, info)
        if self.step_index % self.front.spec.action_repeat == 0:
            self._action = self.policy.actor(self.front.observation(obs))
        return self.front.torque(self._action)
