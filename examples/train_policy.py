"""Train a policy from a named training config (needs ``pip install "wrist-gym[rl]"``), then run it as a
controller: the same path as ``wrist-gym train``.

    python examples/train_policy.py --steps 256               # the smoke config: a pipeline check, not a good policy
    wrist-gym train smoke --steps 256                         # the same from the command line
    wrist-gym train suppress-residual-ars --seed 0            # a shipped policy's config (its card names the command)
"""
import argparse
import pathlib

import gymnasium

import wrist_gym
from wrist_gym import controllers
from wrist_gym.extras import require
from wrist_gym.rl.controller import register_policy

gymnasium.register_envs(wrist_gym)


def main(config: str = "smoke", steps: int | None = None, out: str = "out/example-train") -> pathlib.Path:
    require("rl", "examples/train_policy.py")
    from wrist_gym.rl.configs import get_config
    from wrist_gym.rl.front_end import controller_info
    from wrist_gym.rl.train import train
    path = train(config, out, steps=steps, seed=0)
    settings = get_config(config)                      # run it where it was trained: its env id and env kwargs
    env = gymnasium.make(settings["env_id"], episode_seconds=0.5, **settings["env_kwargs"])
    name = register_policy(path)
    policy = controllers.make(name, env, **settings["controller_kwargs"])
    obs, info = env.reset(seed=1)
    policy.reset(seed=1)
    for _ in range(10):                                # a suppress controller sees the device's info only
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, controller_info(env, info)))
    print(f"trained {path} ({config}); {name} acts: {info['applied_torque']}")
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="smoke", help="a named training config (see wrist-gym train --help)")
    parser.add_argument("--steps", type=int, default=None, help="training steps (default: the config's)")
    parser.add_argument("--out", default="out/example-train", help="output folder")
    args = parser.parse_args()
    main(args.config, args.steps, args.out)
