"""Augmented Random Search (wrist_gym.rl.ars): paired rollouts, the early-end charge, workers, resume, safe files."""
import json

import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym.rl import ars
from wrist_gym.rl.configs import get_config
from wrist_gym.rl.policy_file import load_policy, load_weights
from wrist_gym.rl.shaping import TremorBandShaping
from wrist_gym.rl.train import train
from wrist_gym.rl.vec_env import make_batched_training_env, make_training_env
from wrist_gym.rl.controller import register_policy


def _tiny_config(**front):
    config = get_config("assist-residual-ars")
    config.update(episode_seconds=0.1, eval_every_iterations=1)
    config["front_end"].update(history=3, history_every=2, **front)
    config["hyperparameters"].update(directions=2, top=2, workers=1)
    config["eval"].update(seconds=1.2, seeds=[900])
    return config


class _ScriptedVec:
    """A stand-in VecEnv: env i gets reward rewards[i][t] and ends (terminated) after ends[i] steps."""

    def __init__(self, rewards, ends):
        self.rewards, self.ends = rewards, ends
        self.num_envs = len(ends)

    def reset_seeded(self, seeds):
        self.t = 0
        return np.zeros((self.num_envs, 3), np.float32)

    def step(self, actions):
        r = np.array([self.rewards[i][min(self.t, len(self.rewards[i]) - 1)] for i in range(self.num_envs)])
        self.t += 1
        dones = np.array([self.t >= e for e in self.ends])
        infos = [{"TimeLimit.truncated": bool(d and e == 4)} for d, e in zip(dones, self.ends)]
        return np.ones((self.num_envs, 3), np.float32), r.astype(np.float32), dones, infos


def test_an_episode_that_ends_early_is_charged_its_missing_steps_at_its_worst_reward():
    """Env 0 runs its 4 steps (truncated); env 1 ends after 2 steps with rewards -1, -3: it is charged the
    2 missing steps at -3, so ending early never pays; the observation statistics count only live steps."""
    vec = _ScriptedVec([[-1.0, -1.0, -1.0, -1.0], [-1.0, -3.0]], [4, 2])
    returns, ended, (count, mean, m2) = ars.rollouts(vec, np.zeros((2, 2, 3)), np.zeros(3), np.ones(3),
                                                     [0, 0], episode_steps=4)
    np.testing.assert_allclose(returns, [-4.0, -1.0 - 3.0 - 2 * 3.0])
    assert ended.tolist() == [False, True]
    assert count == 4 + 2                              # 6 observations: the reset one and those after each step
    np.testing.assert_allclose(mean, [4 / 6] * 3)      # 2 zeros (resets) and 4 ones


def test_paired_rollouts_on_one_seed_are_identical_and_rollouts_are_deterministic():
    """Common random numbers: the same weights on the same seed give the same return in two envs of one
    batch; a second call repeats every return bit for bit; another seed is another patient."""
    config = _tiny_config()
    vec = make_batched_training_env(config, 4)
    size = vec.fronts[0].size
    weights = np.zeros((4, 2, size))
    weights[:, 0, 2] = -0.5                             # a damping-like residual on q̇1, the same in all four
    first, ended, _ = ars.rollouts(vec, weights, np.zeros(size), np.ones(size), [7, 7, 8, 8], 50)
    again, _, _ = ars.rollouts(vec, weights, np.zeros(size), np.ones(size), [7, 7, 8, 8], 50)
    vec.close()
    assert not ended.any()
    assert first[0] == first[1] and first[2] == first[3] and first[0] != first[2]
    np.testing.assert_array_equal(first, again)


def test_two_worker_processes_give_the_one_process_results():
    config = _tiny_config()
    size = make_training_env(config).front.size
    rng = np.random.default_rng(1)
    weights = 0.05 * rng.standard_normal((4, 2, size))
    mean, std = rng.standard_normal(size), 1 + rng.random(size)
    results = []
    for workers in (1, 2):
        pool = ars._Workers(config, 4, workers)
        results.append(pool.rollouts(weights, mean, std, [3, 4, 3, 4], 50))
        pool.close()
    (r1, e1, s1), (r2, e2, s2) = results
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(e1, e2)
    assert s1[0] == s2[0]
    np.testing.assert_allclose(s1[1], s2[1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s1[2], s2[2], rtol=1e-9, atol=1e-12)


def test_running_stats_match_numpy_over_batches():
    rng = np.random.default_rng(2)
    data = [rng.standard_normal((n, 3)) * [1, 5, 0.1] + [2, -1, 0] for n in (5, 17, 1, 40)]
    stats = ars.RunningStats(3)
    for batch in data:
        centred = batch - batch.mean(axis=0)
        stats.update(len(batch), batch.mean(axis=0), (centred**2).sum(axis=0))
    everything = np.concatenate(data)
    np.testing.assert_allclose(stats.mean, everything.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(stats.std(1e-9), everything.std(axis=0, ddof=1), rtol=1e-12)
    assert np.all(stats.std(10.0) == 10.0)                          # the floor
    again = ars.RunningStats.from_json(json.loads(json.dumps(stats.to_json())))
    np.testing.assert_array_equal(again.mean, stats.mean)


def test_folded_weights_are_the_normalised_policy():
    rng = np.random.default_rng(3)
    weights, mean, std = rng.standard_normal((2, 6)), rng.standard_normal(6), 0.5 + rng.random(6)
    w, b = ars.folded(weights, mean, std)
    for _ in range(5):
        x = rng.standard_normal(6)
        np.testing.assert_allclose(w @ x + b, weights @ ((x - mean) / std), rtol=1e-12, atol=1e-12)


def test_ars_trains_resumes_to_the_same_weights_and_saves_a_safe_policy(tmp_path):
    """Two iterations in one go equal one iteration, a stop, and a resumed second one (the state file holds
    the weights, the statistics and the random stream); the saved policy loads with weights_only and acts as
    clip(W'x + b'), and controllers run it on its env."""
    from wrist_gym import controllers
    config = _tiny_config()
    (tmp_path / "tiny.json").write_text(json.dumps(config))
    steps_per_iteration = 2 * 2 * 50
    straight = train(str(tmp_path / "tiny.json"), out=tmp_path / "a", steps=2 * steps_per_iteration)
    train(str(tmp_path / "tiny.json"), out=tmp_path / "b", steps=steps_per_iteration)
    resumed = train(str(tmp_path / "tiny.json"), out=tmp_path / "b", steps=2 * steps_per_iteration,
                                    resume=True)
    a, b = (json.loads((p.parent / "ars_state.json").read_text()) for p in (straight, resumed))
    assert a["iteration"] == b["iteration"] == 2
    np.testing.assert_array_equal(a["weights"], b["weights"])
    assert np.abs(np.asarray(a["weights"])).max() > 0                 # it moved
    meta = json.loads(straight.with_suffix(".json").read_text())
    assert meta["algo"] == "ars" and meta["training"]["iterations"] == 2 and meta["format"] == "wrist-gym-policy/1"
    assert [c["iterations"] for c in meta["curve"]] == [0, 1, 2]
    state = load_weights(straight)
    assert sorted(state) == ["linear.bias", "linear.weight"]
    policy = load_policy(straight)
    x = np.random.default_rng(4).standard_normal(policy.actor.input_size)
    w, bias = state["linear.weight"].numpy(), state["linear.bias"].numpy()
    np.testing.assert_allclose(policy.actor(x), np.clip(w @ x + bias, -1, 1), rtol=1e-12)
    name = register_policy(straight)
    try:
        env = gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.3)
        ctrl = controllers.make(name, env)
        obs, info = env.reset(seed=0)
        ctrl.reset(seed=0)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(ctrl.act(obs, info))
            done = terminated or truncated
        assert not terminated
    finally:
        controllers.unregister(name)


def test_bad_ars_settings_are_refused(tmp_path):
    config = _tiny_config()
    config["hyperparameters"]["top"] = 5
    (tmp_path / "bad.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match="1 <= top <= directions"):
        train(str(tmp_path / "bad.json"), out=tmp_path)
    config["hyperparameters"] = {"step": 0.1}
    (tmp_path / "bad.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match="unknown ARS hyperparameter.*'step'.*valid: directions"):
        train(str(tmp_path / "bad.json"), out=tmp_path)
    with pytest.raises(ValueError, match="vec must be batched"):
        train("assist-residual-ars", out=tmp_path, vec="subproc")


def test_the_shaping_term_is_the_tremor_band_error_and_both_training_paths_add_it():
    """A steady error is filtered out (the voluntary band); a 5 Hz error passes; PolicyEnv and the batched
    env add the same term (their rewards stay equal)."""
    shaping = TremorBandShaping([1.0, 1.0], 2.0, 0.002)
    steady = [shaping([0.1, 0.0], [0.0, 0.0]) for _ in range(2000)]
    assert abs(steady[-1]) < 1e-12
    shaping.reset()
    t = np.arange(2000) * 0.002
    tremor = [shaping([0.01 * np.sin(2 * np.pi * 5 * s), 0.0], [0.0, 0.0]) for s in t]
    np.testing.assert_allclose(-np.mean(tremor[1000:]), 0.5 * 0.01**2, rtol=0.05)     # |H(5 Hz)| ≈ 0.99
    from stable_baselines3.common.vec_env import DummyVecEnv
    config = _tiny_config(action_repeat=2)
    config["episode_seconds"] = 0.2
    batched = make_batched_training_env(config, 2, threads=1)
    single = DummyVecEnv([lambda: make_training_env(config)] * 2)
    plain = dict(config, shaping=None)
    unshaped = DummyVecEnv([lambda: make_training_env(plain)] * 2)
    for vec in (batched, single, unshaped):
        vec.seed(5)
        vec.reset()
    rng = np.random.default_rng(0)
    differs = False
    for _ in range(120):
        actions = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        rewards = []
        for vec in (batched, single, unshaped):
            vec.step_async(actions)
            rewards.append(vec.step_wait()[1])
        np.testing.assert_array_equal(rewards[0], rewards[1])
        differs |= bool(np.any(rewards[1] < rewards[2]))
    assert differs
    batched.close()
