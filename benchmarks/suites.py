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
SUPPRESS_CONTROLLERS = ("none", "damping", "bmflc", "pd-lowpass", "mpc-bmflc")
#: the suppress task's reference runs, per scenario and seed, on the bare wrist (no device worn):
#: the same person with their tremor, and the same person without tremor (their own voluntary motion)
NO_DEVICE, INTENT = "no-device", "intent"
BARE_SUPPRESS_ENV = "WristGym/WristSuppress-v0"


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    env_id: str
    tremor: str
    reference: str
    episode_seconds: float = 5.0
    task: str = "assist"

    def env_kwargs(self) -> dict:
        return dict(tremor=self.tremor, reference=self.reference, episode_seconds=self.episode_seconds,
                    **PASSIVE_IMPEDANCE)

    def run_spec(self, controller: str):
        """(env id, env kwargs, controller actually run) of one episode; the suppress task's reference runs
        (``no-device``, ``intent``) are the zero-torque person on the bare wrist."""
        kwargs = self.env_kwargs()
        if controller in (NO_DEVICE, INTENT):
            if controller == INTENT:
                kwargs["tremor"] = "none"
            return BARE_SUPPRESS_ENV, kwargs, "none"
        return self.env_id, kwargs, controller


@dataclasses.dataclass(frozen=True)
class Suite:
    name: str
    version: int
    scenarios: tuple
    controllers: tuple
    seeds: int
    task: str = "assist"

    @property
    def baselines(self) -> tuple:
        """Reference runs every controller is compared with: ``none`` (assist) or no-device + intent (suppress)."""
        return (NO_DEVICE, INTENT) if self.task == "suppress" else ("none",)


def _grid(envs, tasks, seconds, task="assist"):
    return tuple(Scenario(f"{env.split('/')[1]}:{ref}+{tremor}", env, tremor, ref, seconds, task)
                 for env in envs for ref, tremor in tasks)


DEFAULT_TASKS = (("hold", "parkinsonian"), ("hold", "essential"), ("eq33", "parkinsonian"),
                 ("quasiperiodic", "essential"), ("eq33", "none"), ("hold", "oscillator"))

SUPPRESS_TASKS = (("hold", "parkinsonian"), ("hold", "essential"), ("quasiperiodic", "parkinsonian"),
                  ("quasiperiodic", "essential"), ("reach", "parkinsonian"), ("eq33", "essential"),
                  ("hold", "oscillator"))

SUITES = {
    # the person moves by their own muscles; the device sees only its encoders (the default of make bench)
    # v2: + hold with the limit-cycle (oscillator) tremor
    "suppress": Suite("suppress", 2, _grid(("WristGym/WristSuppress-v0", "WristGym/TAWESuppress-v0"),
                                           SUPPRESS_TASKS, 5.0, "suppress"), SUPPRESS_CONTROLLERS, 3, "suppress"),
    "suppress-smoke": Suite("suppress-smoke", 1, _grid(("WristGym/WristSuppress-v0",), (("hold", "parkinsonian"),),
                                                       2.0, "suppress"), ("none", "damping", "bmflc"), 1, "suppress"),
    # v2: + hold with the limit-cycle (oscillator) tremor; smc among the controllers
    "default": Suite("default", 2, _grid(("WristGym/Wrist-v0", "WristGym/TAWE-v0"), DEFAULT_TASKS, 5.0),
                     DEFAULT_CONTROLLERS, 3),
    "smoke": Suite("smoke", 1, _grid(("WristGym/Wrist-v0",), (("hold", "parkinsonian"),), 2.0),
                   ("none", "pd", "mpc"), 1),
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}")
    return SUITES[name]
