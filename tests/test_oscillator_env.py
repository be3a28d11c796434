"""The limit-cycle tremor inside the environments: it reacts to the device, unlike an additive torque."""
import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym import controllers
from wrist_gym.benchmarks.metrics import band_power, high_pass
from wrist_gym.tasks import device_info

FS = 500


def run(env_id, name, seed=0, seconds=4.0, **kwargs):
    env = gymnasium.make(env_id, tremor="oscillator", reference="hold", episode_seconds=seconds, **kwargs)
    ctrl = controllers.make(name, env)
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    suppress = env.unwrapped.task.name == "suppress"
    angles, torque = [], []
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info) if suppress else info))
        angles.append(info["angles"]), torque.append(info["tremor_torque"])
    assert not terminated
    return np.asarray(angles), np.asarray(torque)


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v1", "WristGym/WristSuppress-v0"])
def test_oscillator_tremor_is_in_band_and_seeded(env_id):
    angles, torque = run(env_id, "none")
    moving = high_pass(angles, FS)[FS:]
    total = band_power(angles[FS:], FS, (2.0, 50.0))
    assert band_power(angles[FS:], FS, (3.0, 6.0)) / total > 0.9
    assert np.degrees(moving.std(axis=0)).min() > 0.2          # a tremor one can see
    again, torque_again = run(env_id, "none")
    np.testing.assert_array_equal(angles, again)
    np.testing.assert_array_equal(torque, torque_again)
    other, _ = run(env_id, "none", seed=1)
    assert np.abs(other - angles).max() > 1e-4


@pytest.mark.parametrize("env_id, name", [("WristGym/Wrist-v1", "pd"), ("WristGym/WristSuppress-v0", "damping")])
def test_a_device_quenches_the_oscillator_itself(env_id, name):
    """An additive tremor torque is the same whatever the device does; the oscillator's own torque falls."""
    _, free = run(env_id, "none")
    _, loaded = run(env_id, name)
    assert loaded[FS:].std(axis=0).max() < 0.9 * free[FS:].std(axis=0).max()
