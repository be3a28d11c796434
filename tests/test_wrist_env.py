"""WristGym/Wrist-v1: Gymnasium/SB3 conformance, determinism, rewards, limits, errors, rendering."""
import hashlib
import os
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym.envs.wrist import WristEnv

ENV_ID = "WristGym/Wrist-v1"


def rollout(env, seed, steps=300, action_seed=0):
    """Random actions; returns the concatenated observations, rewards and info arrays."""
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    rows = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-3, 3, 2))
        rows.append(np.concatenate([[reward], info["tremor_torque"], info["applied_torque"], info["angles"]]))
        if terminated or truncated:
            break
    return np.concatenate(rows)


def digest(array):
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env
    env = gymnasium.make(ENV_ID, episode_seconds=1.0)
    check_env(env.unwrapped, skip_render_check=True)


def test_stable_baselines3_check_env():
    from stable_baselines3.common.env_checker import check_env
    check_env(WristEnv(episode_seconds=1.0), warn=True)


def test_make_in_a_fresh_interpreter(tmp_path):
    code = (
        "import gymnasium, numpy as np\n"
        f"env = gymnasium.make('wrist_gym:{ENV_ID}', episode_seconds=0.1)\n"
        "obs, info = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(np.zeros(2))\n"
        "import wrist_gym; gymnasium.register_envs(wrist_gym)\n"
        f"vec = gymnasium.make_vec('{ENV_ID}', num_envs=2, vectorization_mode='sync', episode_seconds=0.1)\n"
        "o, _ = vec.reset(seed=1); o, r, te, tr, _ = vec.step(np.zeros((2, 2)))\n"
        "print(obs.shape, o.shape, type(env.unwrapped.wrist).__name__)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(8,) (2, 8) Wrist"


def test_same_seed_same_trajectory_bitwise():
    kwargs = dict(tremor="jbme", reference="quasiperiodic", obs_noise=(1e-3, 1e-2), episode_seconds=1.0)
    a = rollout(gymnasium.make(ENV_ID, **kwargs), seed=42)
    b = rollout(gymnasium.make(ENV_ID, **kwargs), seed=42)
    c = rollout(gymnasium.make(ENV_ID, **kwargs), seed=43)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_same_seed_same_trajectory_across_processes(tmp_path):
    kwargs = dict(tremor="parkinsonian", reference="eq33", episode_seconds=0.5)
    here = digest(rollout(gymnasium.make(ENV_ID, **kwargs), seed=7))
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "import gymnasium, wrist_gym, test_wrist_env as t\n"
        "print(t.digest(t.rollout(gymnasium.make(t.ENV_ID, **%r), seed=7)))\n"
    ) % (os.path.dirname(__file__), kwargs)
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == here


def test_reward_is_the_sum_of_its_terms_and_info_is_complete():
    env = gymnasium.make(ENV_ID, reference="eq33", episode_seconds=0.5)
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-2, 2, 2))
        assert reward == pytest.approx(info["reward_tracking"] + info["reward_effort"], abs=1e-12)
        for key in ("tremor_torque", "reference", "reference_velocity", "applied_torque", "angles", "velocities"):
            assert info[key].shape == (2,)
        assert isinstance(info["limit_violation"], bool) and info["unstable"] is False
        # the tracking term is the MPC paper's weighted error on the true state
        e = np.concatenate([info["angles"] - info["reference"], info["velocities"] - info["reference_velocity"]])
        assert info["reward_tracking"] == pytest.approx(-np.sum([200, 1000, 0.1, 0.1] * e**2))
        assert info["reward_effort"] == pytest.approx(-0.4 * np.sum(info["applied_torque"] ** 2))
        np.testing.assert_array_equal(obs[:2], info["angles"])          # no observation noise by default


def test_action_box_clipping_and_bad_actions():
    env = gymnasium.make(ENV_ID)
    np.testing.assert_array_equal(env.action_space.low, [-12.0, -9.5])     # flexion, ulnar
    np.testing.assert_array_equal(env.action_space.high, [7.0, 11.0])      # extension, radial
    env.reset(seed=0)
    *_, info = env.step(np.array([100.0, -100.0]))
    np.testing.assert_array_equal(info["applied_torque"], [7.0, -9.5])
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.inf]))
    with pytest.raises(ValueError, match="shape"):
        env.unwrapped.step(np.zeros(3))
    custom = gymnasium.make(ENV_ID, torque_limits={"flexion": 2.0})
    assert custom.action_space.low[0] == -2.0
    with pytest.raises(ValueError, match="valid: flexion, extension, radial, ulnar"):
        gymnasium.make(ENV_ID, torque_limits={"pronation": 2.0})


def test_at_rest_without_tremor_gravity_or_action():
    env = gymnasium.make(ENV_ID, tremor="none", gravity=False, reset_noise_scale=0.0, episode_seconds=1.0)
    env.reset(seed=0)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert np.abs(info["angles"]).max() < 1e-12 and np.abs(info["velocities"]).max() < 1e-12
    assert truncated and not terminated                  # 1 s at 500 Hz: truncated on the 500th step


def test_gravity_makes_an_uncontrolled_hand_leave_the_rom():
    """Without the passive impedance (a free hinge, as Wrist-v0) gravity takes the hand out of the ROM."""
    env = gymnasium.make(ENV_ID, tremor="none", stiffness=(0.0, 0.0), damping=(0.0, 0.0))
    env.reset(seed=0)
    violated = False
    for step in range(2000):
        obs, reward, terminated, truncated, info = env.step(np.zeros(2))
        violated |= info["limit_violation"]
        if terminated:
            break
    assert terminated and violated
    assert info["angles"][0] < -np.radians(75)           # palm down: the hand falls into flexion


def test_divergence_is_reported_not_hidden():
    huge = dict(flexion=1e9, extension=1e9, radial=1e9, ulnar=1e9)
    env = gymnasium.make(ENV_ID, torque_limits=huge, gravity=False)
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([1e9, 1e9]))
    assert truncated and info["unstable"]
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("residuals, broken", [
    ([1.001e-3], True), ([-1.001e-3], True), ([0.999e-3], False), ([0.3e-3] * 16, False),
    ([0.3e-3] * 15 + [-1.2e-3], True), ([0.0] * 16, False), ([np.inf], True)])
def test_a_broken_constraint_is_divergence_exactly_beyond_the_threshold(residuals, broken):
    """Any equality residual beyond CONSTRAINT_DIVERGENCE (and only then) marks the step unstable, whatever the
    others (the check's quick Σ r² bound must not change its verdict)."""
    from wrist_gym.physics import CONSTRAINT_DIVERGENCE
    assert CONSTRAINT_DIVERGENCE == 1e-3
    env = gymnasium.make(ENV_ID)
    env.reset(seed=0)
    physics = env.unwrapped.physics
    efc = np.zeros(max(physics.equality_rows, len(residuals)))
    efc[: len(residuals)] = residuals
    physics._efc_pos = efc
    physics.equality_rows = len(residuals)
    assert physics._diverged([0.0, 0.0, 0.0, 0.0]) is broken


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ValueError, match="valid tremors"):
        gymnasium.make(ENV_ID, tremor="cerebellar")
    with pytest.raises(ValueError, match="valid references"):
        gymnasium.make(ENV_ID, reference="circle")
    with pytest.raises(ValueError, match="valid joints"):
        gymnasium.make(ENV_ID, joint="ball")
    with pytest.raises(ValueError, match="must divide"):
        gymnasium.make(ENV_ID, sim_dt=0.0015)


def test_model_parameters_and_variants_pass_through():
    env = gymnasium.make(ENV_ID, joint="fe-rud", hand="tawe", m=0.5)
    wrist = env.unwrapped.wrist
    assert isinstance(wrist, wrist_gym.Wrist) and wrist.joint == "fe-rud" and wrist.params.mass == 0.5
    env.reset(seed=0)
    env.step(np.zeros(2))


def test_rgb_array_frame():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as error:                     # no EGL/OSMesa here
        pytest.skip(f"offscreen OpenGL unavailable (set MUJOCO_GL=egl or osmesa with Mesa installed): {error}")
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5                          # not a blank image
    env.close()
