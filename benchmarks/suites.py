"""Named, versioned scenario suites for ``wrist-gym bench``.

A scenario fixes the environment and its kwargs; a suite lists scenarios, default controllers and seeds.
Every scenario gives the wrist the Charles-lab passive impedance (a person's wrist is not a free hinge, and
without it the no-control baseline falls out of the ROM) and gravity.
Changing a scenario's content means a new suite version: results are keyed by (suite, version).
"""
from __future__ import annotations

import dataclasses

from wrist_gym.parameters import PASSIVE_IMPEDANCE

DEFAULT_CONTROLLERS = ("none", "pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc", "smc")


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    env_id: str
    tremor: str
    reference: str
    episode_seconds: float = 5.0

    def env_kwargs(self) -> dict:
        return dict(tremor=self.tremor, reference=self.reference, episode_seconds=self.episode_seconds,
                    **PASSIVE_IMPEDANCE)


@dataclasses.dataclass(frozen=True)
class Suite:
    name: str
    version: int
    scenarios: tuple
    controllers: tuple
    seeds: int


def _grid(envs, tasks, seconds):
    return tuple(Scenario(f"{env.split('/')[1]}:{ref}+{tremor}", env, tremor, ref, seconds)
                 for env in envs for ref, tremor in tasks)


DEFAULT_TASKS = (("hold", "parkinsonian"), ("hold", "essential"), ("eq33", "parkinsonian"),
                 ("quasiperiodic", "essential"), ("eq33", "none"))

SUITES = {
    "default": Suite("default", 1, _grid(("WristGym/Wrist-v0", "WristGym/TAWE-v0"), DEFAULT_TASKS, 5.0),
                     DEFAULT_CONTROLLERS, 3),
    "smoke": Suite("smoke", 1, _grid(("WristGym/Wrist-v0",), (("hold", "parkinsonian"),), 2.0),
                   ("none", "pd", "mpc"), 1),
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}")
    return SUITES[name]
