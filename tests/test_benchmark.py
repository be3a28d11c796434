"""The benchmark runner, the console script and the RL entry points."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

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
                             str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "| Wrist-v0:hold+narrowband-parkinsonian | mpc |" in result.stdout
    records = read_results(tmp_path / "results.jsonl")
    from wrist_gym.controllers import available_policies
    assert sorted(r["controller"] for r in records) == sorted(["mpc", "none", "pd", *available_policies()])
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


def test_training_smoke_and_policy_controller(tmp_path):
    import gymnasium
    from wrist_gym import controllers
    from wrist_gym.rl import train
    path = train("ppo", "WristGym/Wrist-v0", steps=300, out=tmp_path, n_envs=1, progress_bar=False)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["config"]["steps"] == 300 and "torch" in meta["versions"] and "mean_return" in meta["evaluation"]
    env = gymnasium.make("WristGym/Wrist-v0", episode_seconds=0.2)
    ctrl = controllers.make("ppo", env, path=str(path))
    obs, info = env.reset(seed=0)
    ctrl.reset(seed=0)
    for _ in range(50):
        action = ctrl.act(obs, info)
        assert np.all(action >= env.action_space.low) and np.all(action <= env.action_space.high)
        obs, *_ = env.step(action)


def test_every_shipped_policy_runs_a_short_episode():
    import gymnasium
    import importlib.resources
    from wrist_gym import controllers
    folder = importlib.resources.files("wrist_gym.policies")
    shipped = [p.name for p in folder.iterdir() if p.name.endswith(".json")]
    if not shipped:
        pytest.skip("no policy shipped in wrist_gym/policies")
    for name in shipped:
        meta = json.loads(folder.joinpath(name).read_text())
        if meta.get("task", "assist") != "assist":
            continue                      # suppress policies: tests/test_learning.py
        env = gymnasium.make(meta["env_id"], episode_seconds=0.5)
        ctrl = controllers.make(meta["algo"], env)
        obs, info = env.reset(seed=0)
        ctrl.reset(seed=0)
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(ctrl.act(obs, info))
            done = terminated or truncated
        assert np.all(np.isfinite(obs))


def test_the_suppress_suite_runs_the_shipped_suppress_policies_by_default(tmp_path):
    from wrist_gym.controllers import POLICY_ALGOS
    from wrist_gym.rl import has_shipped_policy
    shipped = [a for a in POLICY_ALGOS if has_shipped_policy(a, "WristGym/WristSuppress-v0")]
    if not shipped:
        pytest.skip("no suppress policy shipped")
    run_suite("suppress-smoke", out=tmp_path, progress=False)
    records = read_results(tmp_path / "results.jsonl")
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
