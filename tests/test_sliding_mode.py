"""Sliding-mode control (``smc``) on Wrist-v1 and TAWE-v1: holding under tremor, tracking Eq. 33, chattering."""
import gymnasium
import numpy as np
import pytest

from wrist_gym import controllers
from wrist_gym.controllers.sliding_mode import SlidingModeController
from test_controllers import ENVS, FS, band_power, run


def total_variation(actions):
    """Σ_k |a_{k+1} − a_k| per axis (N·m): how much the action moves, chattering included."""
    return np.abs(np.diff(actions, axis=0)).sum(axis=0)


def run_actions(env_id, seconds=2.0, seed=1, controller_kwargs=None, **env_kwargs):
    env = gymnasium.make(env_id, episode_seconds=seconds, **env_kwargs)
    ctrl = SlidingModeController(env, **(controller_kwargs or {}))
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    actions, errors = [], []
    while True:
        action = ctrl.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        errors.append(info["angles"] - info["reference"])
        if terminated or truncated:
            break
    assert not terminated and not info["unstable"]
    return np.array(actions), np.array(errors)


def test_smc_is_registered():
    assert "smc" in controllers.CONTROLLERS
    env = gymnasium.make(ENVS[0])
    assert isinstance(controllers.make("smc", env), SlidingModeController)


@pytest.mark.parametrize("env_id", ENVS)
def test_smc_holds_neutral_under_parkinsonian_tremor_better_than_pd(env_id):
    rows, ctrl = run(env_id, "smc", seconds=3.0, seed=1, tremor="parkinsonian")
    error = rows[int(FS):, :2] - rows[int(FS):, 4:6]
    pd_rows, _ = run(env_id, "pd", seconds=3.0, seed=1, tremor="parkinsonian")
    pd_error = pd_rows[int(FS):, :2] - pd_rows[int(FS):, 4:6]
    print(f"{env_id}: SMC hold max |e| {np.abs(error).max():.4f} rad, RMS {np.sqrt((error**2).mean()):.4f}; "
          f"PD max {np.abs(pd_error).max():.4f}; tremor-band power SMC {band_power(error):.2e} "
          f"PD {band_power(pd_error):.2e}")
    assert np.abs(error).max() < 0.01
    assert band_power(error) < band_power(pd_error)
    stats = ctrl.stats()
    assert stats["calls"] == len(rows)


@pytest.mark.parametrize("env_id", ENVS)
def test_smc_tracks_eq33(env_id):
    rows, _ = run(env_id, "smc", seconds=4.0, tremor="none", reference="eq33")
    error = np.abs(rows[int(FS):, :2] - rows[int(FS):, 4:6]).max()
    print(f"{env_id}: SMC max tracking error after 1 s {error:.4f} rad")
    assert error <= 0.07                        # the MPC paper's bound, as the MPC test
    without_model, _ = run(env_id, "smc", seconds=4.0, tremor="none", reference="eq33",
                           controller_kwargs={"model_feedforward": False})
    assert error < np.abs(without_model[int(FS):, :2] - without_model[int(FS):, 4:6]).max()


@pytest.mark.parametrize("env_id", ENVS)
def test_boundary_layer_prevents_chattering(env_id):
    layer, layer_error = run_actions(env_id, tremor="parkinsonian")
    sign, sign_error = run_actions(env_id, tremor="parkinsonian", controller_kwargs={"boundary_layer": 0.0})
    tv_layer, tv_sign = total_variation(layer), total_variation(sign)
    print(f"{env_id}: total variation of the action over 2 s, boundary layer {tv_layer.round(1)} N·m, "
          f"sign(s) {tv_sign.round(1)} N·m")
    assert np.all(tv_layer < 0.2 * tv_sign)
    assert np.all(tv_layer < 60.0)      # a smooth law: the tremor's own torque moves ≈ 2·5 Hz·0.5 N·m·2 s ≈ 10
    # the sign law switches its full ±K nearly every step: that is the chattering
    flips = np.mean(np.sign(np.diff(sign[int(FS):], axis=0)[1:]) != np.sign(np.diff(sign[int(FS):], axis=0)[:-1]))
    assert flips > 0.3


def test_smc_rejects_bad_gains():
    env = gymnasium.make(ENVS[0])
    with pytest.raises(ValueError, match="lam"):
        SlidingModeController(env, lam=0.0)
    with pytest.raises(ValueError, match="boundary_layer"):
        SlidingModeController(env, boundary_layer=-0.1)
    with pytest.raises(ValueError, match="k must"):
        SlidingModeController(env, k=np.nan)


def test_smc_reads_the_env_time_when_given():
    """ρ̈ comes from info["time"] when present (a controller reset mid-episode stays on the reference)."""
    env = gymnasium.make(ENVS[0], reference="eq33", tremor="none")
    obs, info = env.reset(seed=0)
    ctrl = SlidingModeController(env)
    ctrl.reset()
    first = ctrl.act(obs, {"time": 0.25})
    ctrl.reset()
    second = ctrl.act(obs, {"time": 0.0})
    assert np.abs(first - second).max() > 1e-3
