"""The benchmark runner, the console script and the RL entry points."""
import importlib.resources
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import wrist_gym
from wrist_gym.benchmarks import runner
from wrist_gym.benchmarks.runner import TIMING_FIELDS, read_results, run_suite


def test_cli_help_for_every_command():
    for args in ([], ["bench"], ["train"], ["replay"], ["info"]):
        result = subprocess.run([sys.executable, "-m", "wrist_gym.cli", *args, "--help"], capture_output=True,
                                text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        assert "usage: wrist-gym" in result.stdout


def test_smoke_suite_through_the_console_script(tmp_path):
    result = subprocess.run([sys.executable, "-m", "wrist_gym.cli", "bench", "--suite", "smoke", "--out",
                             str(tmp_path), "--no-progress"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "episodes:" not in result.stderr                     # --no-progress: no bar
    assert "| Wrist-v2:hold+narrowband-parkinsonian | mpc |" in result.stdout
    records = read_results(tmp_path / "results.jsonl")
    # the suite's controllers, and the shipped policy trained for this plant (ARS on the human hand, assist)
    assert sorted(r["controller"] for r in records) == ["ars", "mpc", "none", "pd"]
    by_name = {r["controller"]: r for r in records}
    # the controllers really suppress tremor relative to no control (narrow-band tremor: ~9 dB for the MPC)
    assert by_name["mpc"]["tremor_band_power"] < 0.3 * by_name["none"]["tremor_band_power"]
    assert (tmp_path / "summary.md").exists() and (tmp_path / "traces.png").stat().st_size > 1000
    assert any(p.name.startswith("psd_") for p in tmp_path.iterdir())


def test_resume_after_an_interrupted_run_repeats_and_loses_nothing(tmp_path):
    run_suite("smoke", controllers=["pd"], out=tmp_path, progress=False)
    path = tmp_path / "results.jsonl"
    first = read_results(path)
    assert len(first) == 2                                   # none + pd
    # simulate a kill in the middle of writing the second record: keep one record and a torn line
    lines = path.read_text().splitlines()
    path.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    run_suite("smoke", controllers=["pd"], out=tmp_path, progress=False)
    resumed = read_results(path)
    keys = [r["key"] for r in resumed]
    assert len(keys) == len(set(keys)) == 2
    assert resumed[0] == first[0]                            # the finished episode was not rerun
    # and a complete run is not repeated at all
    before = path.read_text()
    run_suite("smoke", controllers=["pd"], out=tmp_path, progress=False)
    assert path.read_text() == before


def test_results_do_not_depend_on_jobs(tmp_path):
    run_suite("smoke", controllers=["pd", "mpc"], out=tmp_path / "one", jobs=1, progress=False)
    run_suite("smoke", controllers=["pd", "mpc"], out=tmp_path / "two", jobs=2, progress=False)

    def strip(records):
        return {r["key"]: {k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records}

    assert strip(read_results(tmp_path / "one" / "results.jsonl")) == strip(read_results(tmp_path / "two" / "results.jsonl"))


def test_unknown_suite_and_controller_list_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match="valid suites: .*default, smoke"):
        run_suite("huge", out=tmp_path)
    with pytest.raises(ValueError, match="valid controllers"):
        run_suite("smoke", controllers=["lqr"], out=tmp_path)


def test_a_ppo_config_file_trains_on_the_one_path_and_runs_as_a_controller(tmp_path):
    import gymnasium
    from wrist_gym import controllers
    from wrist_gym.rl.train import train
    config = tmp_path / "tiny-ppo.toml"                 # a config file: the shared defaults fill the rest
    config.write_text('description = "a tiny PPO"\nalgo = "ppo"\nenv_id = "WristGym/Wrist-v1"\n'
                      'episode_seconds = 0.5\nsteps = 256\nwall_s = 120\neval_every = 128\n'
                      'hyperparameters = {n_steps = 128, batch_size = 64, n_epochs = 1, net_arch = [16]}\n'
                      'eval = {reference = "hold", tremor = "parkinsonian", seconds = 0.5, seeds = [900]}\n'
                      '[front_end]\ntask = "assist"\nhistory = 2\nhistory_every = 5\n')
    path = train(str(config), out=tmp_path / "out", steps=256)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["training"]["steps"] >= 256 and "torch" in meta["versions"] and meta["model_card"]["evaluation"]
    assert meta["training"]["config"]["reward_scale"] == 0.01           # the assist default
    assert meta["trained_for"]["device"] == "wrist" and meta["trained_for"]["passive_impedance"] is not None
    assert meta["training"]["command"] == "wrist-gym train tiny-ppo --seed 0"       # the file's budget
    env = gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.2)
    ctrl = controllers.make("ppo", env, path=str(path))
    obs, info = env.reset(seed=0)
    ctrl.reset(seed=0)
    for _ in range(50):
        action = ctrl.act(obs, info)
        assert np.all(action >= env.action_space.low) and np.all(action <= env.action_space.high)
        obs, *_ = env.step(action)


#: the ids with shipped policies -> the algos shipped for each: the paper-hand policies on the older ids, and the
#: learned policies of the tuning budget on the current ids (ARS on all four, SAC in suppress)
SHIPPED_ALGOS = {**dict.fromkeys(("WristGym/Wrist-v1", "WristGym/TAWE-v1", "WristGym/WristSuppress-v0",
                                  "WristGym/TAWESuppress-v0"), ("ars", "sac")),
                 "WristGym/Wrist-v2": ("ars",), "WristGym/TAWE-v2": ("ars",),
                 "WristGym/WristSuppress-v1": ("ars", "sac"), "WristGym/TAWESuppress-v1": ("ars", "sac")}


@pytest.mark.parametrize("env_id", SHIPPED_ALGOS)
def test_every_shipped_algo_runs_on_every_id_it_was_trained_for(env_id):
    """controllers.make(algo, gymnasium.make(id)) finds the shipped policy trained for the id's device, task, hand
    and impedance (never by the id string) and runs a 0.2 s episode with finite actions within the limits."""
    import gymnasium
    from wrist_gym import controllers
    from wrist_gym.controllers.base import task_of
    from wrist_gym.rl import available_policies
    from wrist_gym.tasks import device_info
    assert set(available_policies()) >= {"ars", "sac"}
    assert set(SHIPPED_ALGOS) >= set(wrist_gym.CURRENT_IDS)
    algos = SHIPPED_ALGOS[env_id]
    for algo in algos:
        env = gymnasium.make(env_id, episode_seconds=0.2)
        ctrl = controllers.make(algo, env)
        card = ctrl.policy.config
        assert card["algo"] == algo and card["trained_for"]["task"] == task_of(env)
        assert card["trained_for"]["device"] == (env.unwrapped.exo or "wrist")
        obs, info = env.reset(seed=0)
        ctrl.reset(seed=0)
        done, steps = False, 0
        while not done:
            action = ctrl.act(obs, device_info(info) if card["task"] == "suppress" else info)
            assert np.all(np.isfinite(action)), (env_id, algo)
            assert np.all(action >= env.action_space.low) and np.all(action <= env.action_space.high)
            obs, _, terminated, truncated, info = env.step(action)
            done, steps = terminated or truncated, steps + 1
        assert steps == 100 and not terminated, (env_id, algo)


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")      # checks an old id on purpose
@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v0", "WristGym/TAWE-v0"])
def test_a_shipped_policy_is_refused_on_an_env_without_the_passive_impedance_it_was_trained_for(env_id):
    import re

    import gymnasium
    from wrist_gym import controllers
    from wrist_gym.parameters import PASSIVE_IMPEDANCE
    env = gymnasium.make(env_id, episode_seconds=0.2)
    for algo in ("ars", "sac"):
        with pytest.raises(ValueError, match=re.escape(f"no shipped {algo} policy fits this env ({env_id}) (device ")
                           + ".*no passive impedance\\).*trained for: .*passive impedance stiffness \\[0.992, 2.92\\]"):
            controllers.make(algo, env)
    # the same id with the passive impedance on is what they were trained for
    ctrl = controllers.make("ars", gymnasium.make(env_id, episode_seconds=0.2, **PASSIVE_IMPEDANCE))
    assert ctrl.policy.config["trained_for"]["passive_impedance"] is not None


def test_the_suppress_suite_runs_the_shipped_policy_whose_card_names_the_plant(tmp_path):
    """One shipped policy per algorithm and hand: the suite on the current (human-hand) id runs the policy trained
    there, and the same suite on the paper's-hand id runs the paper's; never one on the other's plant."""
    from wrist_gym.controllers import POLICY_ALGOS
    from wrist_gym.rl.shipped import find_for
    current = {a: find_for(a, "WristGym/WristSuppress-v1") for a in POLICY_ALGOS}
    paper = {a: find_for(a, "WristGym/WristSuppress-v0") for a in POLICY_ALGOS}
    shipped = [a for a in POLICY_ALGOS if current[a]]
    assert shipped and shipped == [a for a in POLICY_ALGOS if paper[a]]
    for algo in shipped:
        assert current[algo][1]["trained_for"]["hand"] == "human"
        assert paper[algo][1]["trained_for"].get("hand", "paper") == "paper"
        assert current[algo][1]["training"]["control_steps"] == 120_000       # the tuning harness's budget
    text = (importlib.resources.files("wrist_gym.benchmarks") / "suite_files" / "suppress-smoke.toml").read_text()
    old = tmp_path / "paper.toml"
    old.write_text(text.replace("WristGym/WristSuppress-v1", "WristGym/WristSuppress-v0")
                   .replace('name = "suppress-smoke"', 'name = "suppress-smoke-paper"'))
    for suite, out, cards in (("suppress-smoke", "current", current), (str(old), "paper", paper)):
        run_suite(suite, out=tmp_path / out, progress=False)
        records = read_results(tmp_path / out / "results.jsonl")
        for algo in shipped:
            runs = [r for r in records if r["controller"] == algo]
            assert len(runs) == 1 and not runs[0]["terminated"] and not runs[0]["unstable"], (algo, runs)


def test_an_episode_that_ends_early_still_gets_metrics():
    from wrist_gym.benchmarks.metrics import episode_metrics
    n = 400                                                    # 0.8 s at 500 Hz: shorter than the 1 s skip
    t = np.arange(n) / 500.0
    log = {"angles": np.stack([0.1 * np.sin(2 * np.pi * 5 * t), 0.0 * t], 1), "reference": np.zeros((n, 2)),
           "action": np.zeros((n, 2)), "applied": np.zeros((n, 2)), "limit_violation": np.zeros(n, bool)}
    metrics = episode_metrics(log, 500.0, "parkinsonian")
    assert all(np.isfinite(v) for v in metrics.values())
    assert metrics["tremor_band_power"] > 0


def test_a_failing_episode_is_reported_and_the_others_are_kept(tmp_path, monkeypatch):
    original = runner.run_episode

    def flaky(task):
        if task[2] == "pd":
            raise RuntimeError("boom")
        return original(task)

    monkeypatch.setattr(runner, "run_episode", flaky)
    with pytest.raises(RuntimeError, match="1 episode"):
        run_suite("smoke", controllers=["pd"], out=tmp_path, progress=False)
    assert [r["controller"] for r in read_results(tmp_path / "results.jsonl")] == ["none"]
