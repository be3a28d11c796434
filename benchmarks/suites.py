"""Named, versioned scenario suites for ``wrist-gym bench``.

A scenario fixes the environment and its kwargs; a suite lists scenarios, default controllers and seeds.
Every scenario gives the wrist the Charles-lab passive impedance (a person's wrist is not a free hinge, and
without it the no-control baseline falls out of the ROM) and gravity.
Changing a scenario's content means a new suite version: results are keyed by (suite, version).

**The realism rule** (issue 12): the tremor of every suite is one no estimator is tuned to (the narrow-band
stochastic presets, the multisine presets with random frequencies, or the limit-cycle oscillator); the
suppress suite, and every suite added from now on, runs the device as it really is — ``realistic`` sensors,
actuator and cuff (``wrist_gym.devices``) and controllers built on the ``nominal`` population-average model
(``wrist_gym.parameters.NOMINAL_PATIENT``), never the patient's own parameters. The assist suites ``default``
and ``smoke`` keep the MPC paper's idealisation (ideal device, true model) for comparison with the paper.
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
    device: str = "ideal"          # sensors, actuator and cuff presets (wrist_gym.devices)
    model: str = "true"            # the controllers' model: true, nominal (wrist_gym.parameters.NOMINAL_PATIENT)

    def env_kwargs(self) -> dict:
        kwargs = dict(tremor=self.tremor, reference=self.reference, episode_seconds=self.episode_seconds,
                      **PASSIVE_IMPEDANCE)
        if self.device != "ideal":
            kwargs.update(sensors=self.device, actuator=self.device, cuff=self.device)
        return kwargs

    def controller_kwargs(self, controller: str) -> dict:
        """What the device is configured with: its model, and the BMFLC band of the diagnosed tremor type
        (a clinician's diagnosis, not the tremor signal)."""
        kwargs = {} if self.model == "true" else {"model": self.model}
        if controller in ("bmflc", "pd-bmflc", "mpc-bmflc"):
            kwargs["bmflc"] = "essential" if "essential" in self.tremor else "parkinsonian"
        return kwargs

    def run_spec(self, controller: str):
        """(env id, env kwargs, controller actually run) of one episode; the suppress task's reference runs
        (``no-device``, ``intent``) are the zero-torque person on the bare wrist."""
        kwargs = self.env_kwargs()
        if controller in (NO_DEVICE, INTENT):
            for key in ("sensors", "actuator", "cuff"):      # no device worn: nothing of it on the hand
                kwargs.pop(key, None)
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


def _grid(envs, tasks, seconds, task="assist", device="ideal", model="true"):
    return tuple(Scenario(f"{env.split('/')[1]}:{ref}+{tremor}", env, tremor, ref, seconds, task, device, model)
                 for env in envs for ref, tremor in tasks)


PD, ET = "narrowband-parkinsonian", "narrowband-essential"
DEFAULT_TASKS = (("hold", PD), ("hold", ET), ("eq33", PD), ("quasiperiodic", ET), ("eq33", "none"),
                 ("hold", "oscillator"))

SUPPRESS_TASKS = (("hold", PD), ("hold", ET), ("quasiperiodic", PD), ("quasiperiodic", ET), ("reach", PD),
                  ("eq33", ET), ("hold", "oscillator"), ("hold", "parkinsonian"))

SUITES = {
    # the person moves by their own muscles; the device sees only its encoders (the default of make bench)
    # v2: + hold with the limit-cycle (oscillator) tremor; v3: the realism rule (narrow-band tremor, realistic
    # device, nominal model; hold + the random-frequency multisine kept as the link to v1/v2)
    "suppress": Suite("suppress", 3, _grid(("WristGym/WristSuppress-v0", "WristGym/TAWESuppress-v0"),
                                           SUPPRESS_TASKS, 5.0, "suppress", "realistic", "nominal"),
                      SUPPRESS_CONTROLLERS, 3, "suppress"),
    "suppress-smoke": Suite("suppress-smoke", 2, _grid(("WristGym/WristSuppress-v0",), (("hold", PD),), 2.0,
                                                       "suppress", "realistic", "nominal"),
                            ("none", "damping", "bmflc"), 1, "suppress"),
    # v2: + hold with the limit-cycle (oscillator) tremor; smc among the controllers; v3: narrow-band tremor
    "default": Suite("default", 3, _grid(("WristGym/Wrist-v0", "WristGym/TAWE-v0"), DEFAULT_TASKS, 5.0),
                     DEFAULT_CONTROLLERS, 3),
    "smoke": Suite("smoke", 2, _grid(("WristGym/Wrist-v0",), (("hold", PD),), 2.0), ("none", "pd", "mpc"), 1),
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}")
    return SUITES[name]
