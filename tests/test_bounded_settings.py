"""Every delay, latency, substep count and buffer size is bounded, every divisor positive, every preset name
checked, at construction: a ValueError naming the parameter, fast, before anything large is allocated."""
from __future__ import annotations

import math
import re
import time

import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401  (registers the environments)
from wrist_gym import devices, person, tremor, voluntary
from wrist_gym.envs import wrist as wrist_env

SUPPRESS, ASSIST, TAWE = "WristGym/WristSuppress-v0", "WristGym/Wrist-v1", "WristGym/TAWESuppress-v0"

# (env id, kwargs, what the message must name)
BAD = [
    (SUPPRESS, dict(person_kwargs={"voluntary_delay": 1e4}), "'voluntary_delay'"),
    (SUPPRESS, dict(person_kwargs={"short_latency_delay": 2.5}), "'short_latency_delay'"),
    (SUPPRESS, dict(person_kwargs={"long_latency_delay": -0.01}), "'long_latency_delay'"),
    (SUPPRESS, dict(person_kwargs={"activation_time": 1e9}), "'activation_time'"),
    (SUPPRESS, dict(person_kwargs={"feedforward_knot": 0.0}), "'feedforward_knot'"),
    (SUPPRESS, dict(person_kwargs={"feedforward_lead": 1e6}), "'feedforward_lead'"),
    (SUPPRESS, dict(person_kwargs={"short_latency_stiffness": (1.0, 2.0, 3.0)}), "'short_latency_stiffness'"),
    (SUPPRESS, dict(person_kwargs={"voluntary_integral_gain": "fast"}), "'voluntary_integral_gain'"),
    (SUPPRESS, dict(person_kwargs={"strength": 5.0}), "'strength'"),
    (SUPPRESS, dict(sensors={"latency_steps": 10**7}), "'latency_steps'"),
    (SUPPRESS, dict(sensors={"latency_steps": 1.5}), "'latency_steps'"),
    (SUPPRESS, dict(sensors={"kind": "laser"}), "'kind'"),
    (TAWE, dict(sensors={"forward_kinematics": 2}), "'forward_kinematics'"),
    (SUPPRESS, dict(actuator={"delay_steps": 10**7}), "'delay_steps'"),
    (SUPPRESS, dict(actuator={"rate_limit": math.inf}), "'rate_limit'"),
    (SUPPRESS, dict(cuff={"substeps": 10**5}), "'substeps'"),
    (SUPPRESS, dict(cuff={"substeps": 0}), "'substeps'"),
    (SUPPRESS, dict(cuff={"inertia": 0.0}), "'inertia'"),
    (SUPPRESS, dict(cuff={"inertia": 1e-9}), "'substeps' to >= "),      # positive but unstable at 8 substeps
    (SUPPRESS, dict(sensors="realistic-imu"), "sensors must be one of ideal, realistic"),
    (SUPPRESS, dict(cuff="soft"), "cuff must be one of ideal, realistic"),
    (SUPPRESS, dict(tremor_weights=(1.0, 2.0, 3.0)), "tremor_weights"),
    (SUPPRESS, dict(resistance_weights="high"), "resistance_weights"),
    (ASSIST, dict(tremor_kwargs={"n_components": 10**6}), "tremor option n_components"),
    (ASSIST, dict(reference="quasiperiodic", reference_kwargs={"n_components": 10**6}),
     "reference option n_components"),
    (ASSIST, dict(sim_dt=1e-7), "sim_dt"),
    (ASSIST, dict(width=10**6), "width"),
    (ASSIST, dict(height=0), "height"),
    (ASSIST, dict(tremor="narrowband-parkinsonian", tremor_kwargs={"band": (2.0, 5.0)}), "centre_range"),
    (ASSIST, dict(tremor="tremble"), "valid tremors: parkinsonian"),
    (ASSIST, dict(reference="wave"), "valid references: eq33"),
]


@pytest.mark.parametrize("env_id, kwargs, name", BAD, ids=[f"{n}-{i}" for i, (_, _, n) in enumerate(BAD)])
def test_a_bad_setting_fails_at_construction_naming_it(env_id, kwargs, name):
    start = time.perf_counter()
    with pytest.raises(ValueError) as caught:
        gymnasium.make(env_id, **kwargs)
    assert time.perf_counter() - start < 1.0                  # refused, never allocated
    assert name in str(caught.value), str(caught.value)


@pytest.mark.parametrize("make, name", [
    (lambda: devices.Sensors({"latency_steps": devices.MAX_DELAY_STEPS + 1}, None, 0.002), "'latency_steps'"),
    (lambda: devices.Actuator({"delay_steps": -1}, 0.002), "'delay_steps'"),
    (lambda: devices.Cuff({"inertia": math.nan}, 0.002), "'inertia'"),
    (lambda: devices.Cuff({"substeps": devices.MAX_CUFF_SUBSTEPS + 1}, 0.002), "'substeps'"),
    (lambda: devices.Cuff({"stiffness": 1e9}, 0.002), "'substeps' to >= "),
    (lambda: person.make_person_parameters(voluntary_delay=person.MAX_DELAY * 1.01), "'voluntary_delay'"),
    (lambda: tremor.make_tremor("essential", n_components=tremor.MAX_COMPONENTS + 1), "n_components"),
    (lambda: voluntary.make_reference("quasiperiodic", n_components=voluntary.MAX_COMPONENTS + 1), "n_components"),
    (lambda: voluntary.make_reference("reach", duration="long"), "duration"),
])
def test_the_classes_check_their_own_bounds(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_the_bounds_themselves_are_accepted_and_run():
    """The largest delays run (the bound is not off by one, nor too tight for a study of long delays)."""
    env = gymnasium.make(SUPPRESS, episode_seconds=0.02, sensors={"latency_steps": devices.MAX_DELAY_STEPS},
                         actuator={"delay_steps": devices.MAX_DELAY_STEPS}, cuff="realistic",
                         person_kwargs={"voluntary_delay": person.MAX_DELAY, "long_latency_delay": person.MAX_DELAY})
    env.reset(seed=0)
    assert len(env.unwrapped.sensors._buffer) == devices.MAX_DELAY_STEPS + 1
    assert env.unwrapped.task.person._history == round(person.MAX_DELAY / env.unwrapped.control_dt) + 1
    obs, *_ = env.step(np.zeros(2))
    assert np.all(np.isfinite(obs))
    assert wrist_env.MAX_FRAME_SKIP == 1000
    gymnasium.make(ASSIST, sim_dt=0.002 / wrist_env.MAX_FRAME_SKIP)     # exactly the most physics steps


def test_a_light_cuff_with_enough_substeps_gives_a_finite_torque():
    """inertia = 0 divided (NaN at step 1); a light cuff is refused at 8 substeps and runs with the substeps the
    error asks for."""
    with pytest.raises(ValueError, match=r"'substeps' to >= (\d+)") as caught:
        devices.Cuff({"inertia": 1e-6}, 0.002)
    needed = int(re.search(r"'substeps' to >= (\d+)", str(caught.value)).group(1))
    cuff = devices.Cuff({"inertia": 1e-6, "substeps": needed}, 0.002)
    cuff.reset(np.zeros(4))
    torque = [cuff(np.array([1.0, -1.0]), np.zeros(4)) for _ in range(200)]
    assert np.all(np.isfinite(torque)) and np.allclose(torque[-1], [1.0, -1.0], atol=0.05)  # the spring carries it
    with pytest.raises(ValueError):
        devices.Cuff({"inertia": 1e-6, "substeps": needed - 1}, 0.002)


def test_a_sensor_kind_picks_its_own_preset():
    """A kind other than the env's default starts from that kind's preset (it failed at reset with a KeyError)."""
    env = gymnasium.make(ASSIST, sensors={"kind": "encoder"}, episode_seconds=0.01)
    assert env.unwrapped.sensors.spec == devices.SENSOR_PRESETS["realistic-encoder"]
    obs, _ = env.reset(seed=0)
    quantum = devices.SENSOR_PRESETS["realistic-encoder"]["quantum"]
    assert np.allclose(obs[:2] / quantum, np.round(obs[:2] / quantum))        # quantised angles
