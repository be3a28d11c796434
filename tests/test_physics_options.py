"""The performance page's physics options: an episode's inputs replayed on the env's own model give the env's own
trajectory to the bit, and the replay on another time step or integrator measures a real error (RK4's fourth order
against implicitfast's first)."""
import importlib.util
import pathlib
import sys

import gymnasium
import mujoco
import numpy as np
import pytest

import wrist_gym

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def env_speed():
    spec = importlib.util.spec_from_file_location("studies.env_speed", ROOT / "studies" / "env_speed.py")
    sys.path.insert(0, str(ROOT))
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(ROOT))
    return module


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v2", "WristGym/TAWESuppress-v1"])
def test_the_replayed_episode_is_the_envs_own_and_the_options_err_in_order(env_speed, env_id):
    env = gymnasium.make(env_id, episode_seconds=1.0)
    base = env.unwrapped
    episode = env_speed.record_episode(env, 300)
    own = env_speed.replay_loop(base.wrist.model, episode, base.substeps)
    own(300)
    qpos = own.states[0, base.substeps - 1::base.substeps, 1:1 + base.wrist.model.nq]
    assert np.array_equal(qpos[-1], base.wrist.data.qpos)                    # the env's own physics, bit for bit
    np.testing.assert_array_equal(qpos @ base.wrist.angle_map.T, episode["angles"])
    errors = {}
    for integrator, timestep in (("rk4", 0.002), ("implicitfast", 0.001)):
        substeps = int(round(base.control_dt / timestep))
        wrist = wrist_gym.Wrist(exo=base.exo, timestep=timestep, integrator=integrator, **base.plant_kwargs)
        assert wrist.model.eq_solref[0, 0] == pytest.approx(2 * timestep)    # the package's rule, not a copy's
        loop = env_speed.replay_loop(wrist.model, episode, substeps)
        loop(300)
        angles = loop.states[0, substeps - 1::substeps, 1:1 + wrist.model.nq] @ base.wrist.angle_map.T
        errors[integrator] = np.abs(angles - episode["angles"]).max()
    assert 0 < errors["rk4"] < errors["implicitfast"] / 10
    assert errors["implicitfast"] < np.radians(1.0)
    assert mujoco.mjtIntegrator(base.wrist.model.opt.integrator) == mujoco.mjtIntegrator.mjINT_RK4
