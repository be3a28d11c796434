"""Train a stable-baselines3 policy on a wrist-gym env (needs ``pip install "wrist-gym[rl]"``), then run it
as a controller.

    python examples/train_policy.py --steps 2000        # a tiny budget: a smoke run, not a good policy
    wrist-gym train --algo sac --env WristGym/Wrist-v0 --steps 60000   # the shipped policy's budget
"""
import argparse
import pathlib

import gymnasium

import wrist_gym
from wrist_gym import controllers
from wrist_gym.extras import require

gymnasium.register_envs(wrist_gym)


def main(steps: int = 2000, out: str = "out/example-train", algo: str = "ppo") -> pathlib.Path:
    require("rl", "examples/train_policy.py")
    from wrist_gym.rl import train
    path = train(algo, "WristGym/Wrist-v0", steps, out, seed=0, n_envs=1, progress_bar=False)
    env = gymnasium.make("WristGym/Wrist-v0", episode_seconds=0.5)
    name = controllers.register_policy(path)
    policy = controllers.make(name, env)
    obs, info = env.reset(seed=1)
    policy.reset(seed=1)
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
    print(f"trained {path} ({steps} steps); {name} acts: {info['applied_torque']}")
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="training steps")
    parser.add_argument("--algo", default="ppo", choices=("sac", "ppo"), help="algorithm")
    parser.add_argument("--out", default="out/example-train", help="output folder")
    args = parser.parse_args()
    main(args.steps, args.out, args.algo)
