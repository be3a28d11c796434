"""Policies with memory, residual learning, randomisation without recompilation, safe policy files, training."""
import json
import os
import pathlib
import pickle

import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym.rl.front_end import FrontEndSpec, HistoryWindow
from wrist_gym.rl.policy_file import load_policy, load_weights
from wrist_gym.rl.vec_env import PolicyEnv
from wrist_gym.randomization import DEFAULT_RANGES, Randomized, equivalent_kwargs
from wrist_gym.rl.controller import register_policy


# --- history window ------------------------------------------------------------------------------------
def test_history_window_holds_exactly_the_past_samples_newest_first_and_reset_clears_it():
    window = HistoryWindow(samples=5, every=3, channels=2)
    assert np.array_equal(window.window(), np.zeros((5, 2)))
    pushed = []
    for k in range(20):
        value = np.array([k, -k], float)
        window.push(value)
        pushed.append(value)
        expected = np.array([pushed[k - 3 * i] if k - 3 * i >= 0 else np.zeros(2) for i in range(5)])
        assert np.array_equal(window.window(), expected), k          # shifted by one push, right order
    window.reset()
    assert np.array_equal(window.window(), np.zeros((5, 2)))
    window.push(np.ones(2))
    assert np.array_equal(window.window()[0], np.ones(2)) and not window.window()[1:].any()


def test_policy_observation_carries_the_sensed_window():
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.2)
    spec = FrontEndSpec(task="suppress", history=4, history_every=2)
    wrapped = PolicyEnv(env, spec)
    assert wrapped.observation_space.shape == (4 + 16,)
    obs, _ = wrapped.reset(seed=0)
    sensed = [env.unwrapped._observe()]               # the raw observation the policy's window saw
    raw = []
    for _ in range(7):
        obs, *_ = wrapped.step(np.zeros(2))
        raw.append(wrapped._obs.copy())
    history = obs[4:].reshape(4, 4) / np.array([10.0, 10.0, 1.0, 1.0])
    expected = [raw[-1], raw[-3], raw[-5], raw[-7]]
    assert np.allclose(history, expected, atol=1e-6)
    wrapped.reset(seed=1)
    assert not wrapped.front.window.window()[1:].any()     # only the reset's own sample
    assert sensed


def test_residual_with_zero_action_is_the_base_controller():
    from wrist_gym import controllers
    from wrist_gym.tasks import device_info
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.3)
    wrapped = PolicyEnv(env, FrontEndSpec(task="suppress", history=0, residual="bmflc", residual_limit=0.5))
    wrapped.reset(seed=3)
    with_policy = [wrapped.step(np.zeros(2))[4]["angles"] for _ in range(100)]
    env2 = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.3)
    ctrl = controllers.make("bmflc", env2)
    obs, info = env2.reset(seed=3)
    ctrl.reset(seed=3)
    alone = []
    for _ in range(100):
        obs, _, _, _, info = env2.step(ctrl.act(obs, device_info(info)))
        alone.append(info["angles"])
    assert np.array_equal(np.array(with_policy), np.array(alone))
    obs, *_ = wrapped.step(np.ones(2))                 # a full correction adds residual_limit N·m
    assert np.allclose(wrapped.front.torque(np.ones(2)) - wrapped.front._base_action, 0.5)


def test_residual_highpass_removes_a_steady_correction_and_reset_clears_it():
    env = gymnasium.make("WristGym/Wrist-v1", episode_seconds=2.0)
    spec = FrontEndSpec(task="assist", history=0, residual="pd-bmflc", residual_limit=1.0, residual_highpass_hz=1.0)
    wrapped = PolicyEnv(env, spec)
    wrapped.reset(seed=0)
    front = wrapped.front
    dt = env.unwrapped.control_dt
    alpha = (1 / (2 * np.pi)) / (1 / (2 * np.pi) + dt)
    residuals = [front.torque(np.full(2, 0.5)) - front._base_action for _ in range(3)]
    # a constant action steps in, then decays as a 1st-order high-pass: α·x, then α²·x, ...
    assert np.allclose(residuals[0], 0.5 * alpha) and np.allclose(residuals[2], 0.5 * alpha ** 3)
    for _ in range(int(3.0 / dt)):                    # 3 s of the same action: the steady part is gone
        residual = front.torque(np.full(2, 0.5)) - front._base_action
    assert np.all(np.abs(residual) < 1e-6)
    wrapped.reset(seed=0)                              # reset clears the filter: the step again
    assert np.allclose(front.torque(np.full(2, 0.5)) - front._base_action, 0.5 * alpha)
    with pytest.raises(ValueError, match="residual_highpass_hz"):
        PolicyEnv(gymnasium.make("WristGym/Wrist-v1"), FrontEndSpec(residual="pd", residual_highpass_hz=0.0))


# --- randomisation without recompilation ---------------------------------------------------------------
SETTINGS = {"tremor": "narrowband-essential", "tremor_kwargs": {"rms": 0.3}, "reference": "quasiperiodic",
            "hand_scale": 1.15, "stiffness": (1.3, 2.0), "damping": (0.05, 0.1), "obs_noise": 1e-3}


@pytest.mark.parametrize("env_id", ["WristGym/WristSuppress-v0", "WristGym/TAWE-v1"])
def test_randomisation_by_options_gives_the_trajectory_of_the_equivalent_kwargs(env_id):
    env = Randomized(gymnasium.make(env_id, episode_seconds=0.4))
    model = env.unwrapped.wrist.model
    env.reset(seed=1, options={"hand_scale": 0.8, "tremor": "parkinsonian"})      # another draw first
    reference = gymnasium.make(env_id, episode_seconds=0.4, **equivalent_kwargs(env, SETTINGS))
    obs, _ = env.reset(seed=5, options=SETTINGS)
    obs_ref, _ = reference.reset(seed=5)
    assert env.unwrapped.wrist.model is model                                      # not recompiled
    assert np.allclose(obs, obs_ref, atol=1e-12, rtol=0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        action = rng.uniform(-1.0, 1.0, 2)
        obs, reward, *_, info = env.step(action)
        obs_ref, reward_ref, *_, info_ref = reference.step(action)
        assert np.allclose(info["angles"], info_ref["angles"], atol=1e-9, rtol=0)
        assert np.allclose(obs, obs_ref, atol=1e-7, rtol=0)         # velocities: round-off of the inertia
    assert env.unwrapped.plant_kwargs["m"] == pytest.approx(reference.unwrapped.wrist.params.mass)
    # back to the nominal hand: the compiled model's nominal values again
    env.reset(seed=5, options={"hand_scale": 1.0})
    nominal = gymnasium.make(env_id, episode_seconds=0.4)
    assert np.allclose(env.unwrapped.wrist.model.body_mass, nominal.unwrapped.wrist.model.body_mass, rtol=1e-12)


def test_randomized_draws_from_ranges_and_reports_them():
    env = Randomized(gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.1), DEFAULT_RANGES["assist"])
    seen = set()
    for seed in range(8):
        _, info = env.reset(seed=seed)
        drawn = info["randomization"]
        assert 0.8 <= drawn["hand_scale"] <= 1.2
        seen.add(drawn["tremor"])
    assert len(seen) > 1
    _, info = env.reset(seed=0)
    _, again = env.reset(seed=0)
    assert info["randomization"] == again["randomization"]


# --- safe loading ----------------------------------------------------------------------------------------
class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_crafted_pickle_payload_is_refused_and_runs_nothing(tmp_path):
    import io
    import zipfile
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.pt"
    import torch
    torch.save({"latent_pi.0.weight": _Payload(marker)}, evil)           # a pickle that would run a command
    (tmp_path / "evil.json").write_text(json.dumps({"format": "wrist-gym-policy/1", "algo": "sac"}))
    with pytest.raises(ValueError, match="refused"):
        load_weights(evil)
    with pytest.raises(ValueError, match="refused"):
        load_policy(evil)
    raw = tmp_path / "raw.pt"
    raw.write_bytes(pickle.dumps(_Payload(marker)))                     # a bare pickle stream
    with pytest.raises(ValueError, match="refused"):
        load_weights(raw)
    buffer = io.BytesIO()
    torch.save({"actor.latent_pi.0.weight": _Payload(marker)}, buffer)
    archive = tmp_path / "sac_evil.zip"                                 # an SB3 archive with a poisoned policy.pth
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("data", json.dumps({"policy_kwargs": {}}))
        z.writestr("policy.pth", buffer.getvalue())
    with pytest.raises(ValueError, match="refused"):
        register_policy(archive)
    assert not marker.exists()


def test_every_shipped_policy_loads_safely_and_completes_its_scenarios():
    from wrist_gym import controllers
    from wrist_gym.parameters import PASSIVE_IMPEDANCE
    from wrist_gym.rl.shipped import shipped_policies
    from wrist_gym.tasks import device_info
    shipped = shipped_policies()
    assert shipped, "no policy shipped"
    for name, meta in shipped.items():
        assert meta["format"] == "wrist-gym-policy/1" and meta["model_card"]
        for reference in ("hold", "quasiperiodic"):
            kwargs = dict(meta.get("env_kwargs", {}), episode_seconds=1.5, reference=reference)
            if meta["task"] == "assist":
                kwargs.update(PASSIVE_IMPEDANCE)
            env = gymnasium.make(meta["env_id"], **kwargs)
            ctrl = controllers.make(meta["algo"], env, **meta.get("controller_kwargs", {}))
            obs, info = env.reset(seed=0)
            ctrl.reset(seed=0)
            done = terminated = False
            while not done:
                obs, _, terminated, truncated, info = env.step(
                    ctrl.act(obs, device_info(info) if meta["task"] == "suppress" else info))
                done = terminated or truncated
            assert not terminated and not info["unstable"], (name, reference)


# --- training --------------------------------------------------------------------------------------------
def test_train_writes_a_safe_policy_curve_and_resumes(tmp_path):
    from wrist_gym import controllers
    from wrist_gym.rl.train import train
    path = train("smoke", out=tmp_path, steps=120)
    folder = path.parent
    assert path.suffix == ".pt" and (folder / "curve.png").is_file() and (folder / "checkpoint.zip").is_file()
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["training"]["steps"] >= 120 and meta["model_card"]["evaluation"] and meta["curve"]
    assert meta["training"]["vec"] == "batched"                  # the default: one batched vector env
    assert meta["training"]["command"] == "wrist-gym train smoke --steps 120 --seed 0"      # reproduces this run
    assert meta["trained_for"] == {"device": "wrist", "task": "suppress", "env_kwargs": {}, "hand": "human",
                                   "passive_impedance": {"stiffness": [0.992, 2.92], "damping": [0.028, 0.082]}}
    resumed = train("smoke", out=tmp_path, steps=200, resume=True, progress_bar=True)    # the bar: tqdm
    meta2 = json.loads(resumed.with_suffix(".json").read_text())
    assert meta2["training"]["steps"] >= 200 and len(meta2["curve"]) > len(meta["curve"])
    name = register_policy(resumed)
    try:
        assert controllers.controller_tasks(name) == ("suppress",)
        env = gymnasium.make("WristGym/WristSuppress-v1", episode_seconds=0.2)
        ctrl = controllers.make(name, env)
        obs, info = env.reset(seed=0)
        ctrl.reset(seed=0)
        for _ in range(50):
            obs, *_, info = env.step(ctrl.act(obs, {"time": info["time"]}))
    finally:
        controllers.unregister(name)


@pytest.mark.parametrize("name, episode_seconds, repeat, push", [("smoke", 0.5, 3, False),
                                                                  ("assist-residual-sac", 0.2, 3, False),
                                                                  ("assist-residual-sac", 0.4, 3, True)])
def test_batched_training_env_equals_the_per_env_path(name, episode_seconds, repeat, push):
    """BatchedTrainingEnv (one WristVectorEnv) gives DummyVecEnv(PolicyEnv)'s observations, rewards, dones,
    terminal observations and truncation flags, across autoresets (the suppress smoke config: the per-env
    path of the vector env; assist: its vectorised path). ``push``: no residual, env 0 pushed out of the ROM at
    full torque, so that it terminates inside an action repeat while env 1 goes on (the ended env is held)."""
    from stable_baselines3.common.vec_env import DummyVecEnv
    from wrist_gym.rl.configs import get_config
    from wrist_gym.rl.vec_env import make_batched_training_env, make_training_env
    config = get_config(name)
    config["episode_seconds"], config["front_end"]["action_repeat"] = episode_seconds, repeat
    if push:
        config["front_end"]["residual"], config["env_kwargs"] = None, {"termination_margin": 0.0}
    n = 2
    batched = make_batched_training_env(config, n, threads=2)
    single = DummyVecEnv([lambda: make_training_env(config)] * n)
    for vec in (batched, single):
        vec.seed(5)
    np.testing.assert_array_equal(batched.reset(), single.reset())
    rng = np.random.default_rng(0)
    steps = int(round(episode_seconds * 500 / repeat)) * 2 + 5           # two episodes per env and a bit
    ended = held = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        if push:
            actions[0] = 1.0
        batched.step_async(actions)
        single.step_async(actions)
        (obs_b, rew_b, done_b, info_b), (obs_s, rew_s, done_s, info_s) = batched.step_wait(), single.step_wait()
        np.testing.assert_array_equal(obs_b, obs_s)
        np.testing.assert_array_equal(rew_b, rew_s)
        np.testing.assert_array_equal(done_b, done_s)
        for b, s in zip(info_b, info_s):
            assert b["TimeLimit.truncated"] == s["TimeLimit.truncated"]
            assert ("terminal_observation" in b) == ("terminal_observation" in s)
            if "terminal_observation" in s:
                np.testing.assert_array_equal(b["terminal_observation"], s["terminal_observation"])
            np.testing.assert_array_equal(b["angles"], s["angles"])
        ended += int(done_s.sum())
        held += int(done_s.any() and not done_s.all())
    assert ended >= 2 * n and (held > 0) == push
    batched.close()
    single.close()


def test_train_with_subprocesses_and_a_bad_vec_is_refused(tmp_path):
    from wrist_gym.rl.train import train
    path = train("smoke", out=tmp_path, steps=60, vec="subproc")
    assert json.loads(path.with_suffix(".json").read_text())["training"]["vec"] == "subproc"
    with pytest.raises(ValueError, match="unknown vec 'threads'; valid: batched, subproc"):
        train("smoke", out=tmp_path / "x", steps=60, vec="threads")
    assert not (tmp_path / "x").exists()


def test_a_recurrent_ppo_config_trains_and_evaluates_with_its_lstm_state(tmp_path):
    pytest.importorskip("sb3_contrib")
    from wrist_gym.rl.configs import get_config
    from wrist_gym.rl.train import train
    config = get_config("suppress-recurrent-ppo")
    config.update(episode_seconds=0.5, steps=128, wall_s=120, eval_every=64)
    config["hyperparameters"].update(n_steps=64, batch_size=32, n_epochs=1, lstm_hidden_size=8, net_arch=[8])
    config["eval"].update(seconds=1.5, seeds=[900])                # > the 1 s the reduction skips
    (tmp_path / "rppo.json").write_text(json.dumps(config))
    path = train(str(tmp_path / "rppo.json"), out=tmp_path / "out")
    meta = json.loads(path.with_suffix(".json").read_text())
    assert path.suffix == ".zip" and path.is_file() and (path.parent / "curve.png").is_file()
    assert meta["training"]["steps"] >= 128 and len(meta["curve"]) >= 2
    assert all(np.isfinite(c["reduction_db"]) for c in meta["curve"])
