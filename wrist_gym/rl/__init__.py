"""Reinforcement learning on the wrist-gym envs: one training path, one policy file format, the shipped
policies. Modules (this package only re-exports their main names):

* :mod:`~wrist_gym.rl.front_end` -- the history window and the policy's front end (same in training and use);
* :mod:`~wrist_gym.rl.policy_file` -- the safe file format (``.pt`` + ``.json``), the SB3 ``.zip`` reader;
* :mod:`~wrist_gym.rl.trained_for` -- what a policy was trained for, what an env is;
* :mod:`~wrist_gym.rl.shipped` -- the shipped policies, found by what they were trained for;
* :mod:`~wrist_gym.rl.configs` -- the training configs (data files in ``wrist_gym/rl/configs``);
* :mod:`~wrist_gym.rl.shaping`, :mod:`~wrist_gym.rl.vec_env`, :mod:`~wrist_gym.rl.evaluate`,
  :mod:`~wrist_gym.rl.cards`, :mod:`~wrist_gym.rl.curve` -- what training is made of;
* :mod:`~wrist_gym.rl.train` -- ``train(config)``, dispatching to the trainers :mod:`~wrist_gym.rl.sb3` and
  :mod:`~wrist_gym.rl.ars`.

Importing this package needs neither torch nor stable-baselines3 (the trainers import them on use). The
functions named like their modules are not re-exported (``wrist_gym.rl.train`` is the module): train with
``from wrist_gym.rl.train import train``, evaluate with ``from wrist_gym.rl.evaluate import evaluate``.
"""
from .configs import get_config, names as config_names
from .controller import PolicyController, available_policies, register_policy
from .errors import PolicyFileError
from .front_end import FrontEndSpec, HistoryWindow, PolicyFrontEnd, action_scale
from .policy_file import load_policy, load_weights, save_weights
from .shipped import find as find_shipped, shipped_policies
from .vec_env import BatchedTrainingEnv, PolicyEnv, make_batched_training_env, make_training_env

__all__ = ["BatchedTrainingEnv", "PolicyController", "available_policies", "register_policy", "FrontEndSpec", "HistoryWindow", "PolicyEnv", "PolicyFileError",
           "PolicyFrontEnd", "action_scale", "config_names", "find_shipped", "get_config", "load_policy",
           "load_weights", "make_batched_training_env", "make_training_env", "save_weights", "shipped_policies"]
