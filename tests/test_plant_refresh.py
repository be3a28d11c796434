"""The controllers' nominal plant: the relinearisation spread over control steps installs what the all-at-once
one does, on the step its phases say; the holding torque holds the wrist; the configuration's rotation."""
import gymnasium
import mujoco
import numpy as np
import pytest

from wrist_gym import Wrist, kinematics
from wrist_gym.controllers.plant import NominalPlant, Refresh, holding_torque
from wrist_gym.parameters import JOINT_TYPES

STATE = np.array([0.21, -0.08, 0.9, -0.4])
ACTION = np.array([0.05, -0.02])
KEYS = ("A", "B", "B_d", "c", "gravity", "input_jacobian")


def _plant(env_id):
    env = gymnasium.make(env_id, episode_seconds=0.1)
    return NominalPlant(env.unwrapped)


def _installed(plant):
    return {key: np.array(getattr(plant, key), copy=True) for key in KEYS}


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v2", "WristGym/TAWE-v2"])
@pytest.mark.parametrize("level", NominalPlant.LEVELS)
@pytest.mark.parametrize("with_extra", [False, True])
def test_a_spread_refresh_installs_the_all_at_once_model_on_its_last_phase(env_id, level, with_extra):
    bare = Wrist(exo=None)
    extra = (lambda state: holding_torque(bare, state[:2])) if with_extra else None
    expected_plant = _plant(env_id)              # the same history (the loop closure starts from its last solution)
    for _ in expected_plant.phases(STATE * 0.5, ACTION, level, extra):
        pass
    expected_plant.commit()
    phases = sum(1 for _ in expected_plant.phases(STATE, ACTION, level, extra))
    expected_extra = expected_plant.commit()
    expected = _installed(expected_plant)

    plant, commits = _plant(env_id), []
    every = 6
    refresh = Refresh(plant, every, level, on_commit=commits.append, extra=extra)
    refresh(0, STATE * 0.5, ACTION)                 # the episode's first refresh: all at once
    assert len(commits) == 1
    for step in range(1, every):
        refresh(step, STATE * 0.5, ACTION)
    for step in range(every, 2 * every):
        refresh(step, STATE if step == every else STATE * 0.5, ACTION)
        if len(commits) == 2:
            break
    # the commit comes with the generator's last phase: as many control steps after the refresh as it has yields
    assert step - every == phases
    installed = _installed(plant)
    for key in KEYS:
        np.testing.assert_array_equal(installed[key], expected[key], err_msg=key)
    if with_extra:
        np.testing.assert_array_equal(commits[-1], expected_extra)
    else:
        assert commits[-1] is None


@pytest.mark.parametrize("exo", [None, "tawe"])
def test_an_extra_adds_one_phase_where_the_tangent_map_ends_the_work(exo):
    """Where the tangent map ends the work (kinematics, dynamics), an extra adds the one phase it runs in."""
    env_id = "WristGym/TAWE-v2" if exo else "WristGym/Wrist-v2"
    bare = Wrist(exo=None)
    for level in ("kinematics", "dynamics"):
        without = sum(1 for _ in _plant(env_id).phases(STATE, ACTION, level))
        with_extra = sum(1 for _ in _plant(env_id).phases(STATE, ACTION, level,
                                                          lambda state: holding_torque(bare, state[:2])))
        assert with_extra == without + 1, level


@pytest.mark.parametrize("q", [(0.1, 0.05), (0.4, -0.2), (-0.6, 0.3)])
def test_the_holding_torque_holds_the_wrist_still(q):
    """Against gravity and the springs: the wrist's acceleration drops by two orders of magnitude (what is left is
    the soft constraints' own compliance), from the same data a controller leaves behind."""
    wrist = Wrist(exo=None, stiffness=(1.0, 3.0), damping=(0.03, 0.08))
    wrist.data.ctrl[:] = 0.3
    wrist.data.qvel[:] = 0.5
    tau = holding_torque(wrist, np.array(q))

    def acceleration(torque):
        wrist.set_angles(*q)
        wrist.apply_torque(float(torque[0]), float(torque[1]))
        mujoco.mj_forward(wrist.model, wrist.data)
        return wrist.angle_map @ wrist.data.qacc

    free, held = acceleration((0.0, 0.0)), acceleration(tau)
    assert np.linalg.norm(free) > 10.0
    assert np.linalg.norm(held) < 0.02 * np.linalg.norm(free)
    assert np.linalg.norm(acceleration(-tau)) > 1.5 * np.linalg.norm(free)


@pytest.mark.parametrize("joint", JOINT_TYPES)
def test_hand_rotation_is_the_rotation_of_the_jacobian_path_to_the_bit(joint):
    rng = np.random.default_rng(3)
    for q in np.concatenate([rng.uniform(-1.0, 1.0, (50, 2)), [[0.0, 0.0], [-0.0, 0.3], [0.3, -0.0]]]):
        rotation = kinematics.hand_rotation(joint, q)
        assert rotation.tobytes() == kinematics.rotation_and_angular_jacobian(joint, q)[0].tobytes()
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-14)
