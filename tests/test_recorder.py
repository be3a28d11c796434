"""Episodes recorded to rerun and read back with rerun.chunk.RrdReader."""
import pathlib
import sys

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym import controllers
from wrist_gym.benchmarks.runner import run_suite
from wrist_gym.replay import summary

rerun = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402


def read(path):
    """{entity: (sim_time ns, rows of the first data column)} of the non-static chunks, plus properties."""
    series, properties = {}, {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        entity = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        if entity.startswith("/__properties/"):
            properties[entity.rsplit("/", 1)[-1]] = batch.column(batch.schema.names[-1]).to_pylist()[0][0]
            continue
        if chunk.is_static:
            series.setdefault(entity + "#static", []).append(batch.schema.names)
            continue
        data = [n for n in batch.schema.names if n not in ("sim_time", "log_time")]
        times, values = series.get(entity, ([], {}))
        times = list(times) + batch.column("sim_time").cast("int64").to_pylist()
        for name in data:
            values.setdefault(name, []).extend(batch.column(name).to_pylist())
        series[entity] = (times, values)
    return series, properties


def record_episode(path, env_id="WristGym/Wrist-v1", seconds=0.3, controller="pd"):
    """Record one episode; returns what the env and the controller said at every step, to compare with the file."""
    env = wrist_gym.RerunRecorder(gymnasium.make(env_id, episode_seconds=seconds, reference="eq33"), path,
                                  properties={"scenario": "test", "controller": controller})
    ctrl = controllers.make(controller, env)
    env.attach_controller(ctrl)
    obs, info = env.reset(seed=3)
    ctrl.reset()
    log = {"angles": [info["angles"]], "times": [info["time"]], "rewards": [], "estimates": [], "iterations": []}
    done = False
    while not done:
        action = ctrl.act(obs, info)
        log["estimates"].append(ctrl.tremor_estimate())
        log["iterations"].append(ctrl.iterations[-1] if hasattr(ctrl, "iterations") else None)
        obs, reward, terminated, truncated, info = env.step(action)
        assert not path.exists()                         # written under a temporary name until complete
        log["angles"].append(info["angles"]), log["times"].append(info["time"]), log["rewards"].append(reward)
        done = terminated or truncated
    env.close()
    log["reward_terms"] = sorted(k for k in info if k.startswith("reward_"))
    return {k: np.array(v) if k in ("angles", "times", "rewards") else v for k, v in log.items()}


def scalars(series, entity):
    times, values = series[entity]
    return np.array(times) / 1e9, np.array([v[0] for v in values["Scalars:scalars"]])


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v1", "WristGym/TAWE-v1"])
def test_recording_round_trip(tmp_path, env_id):
    path = tmp_path / "episode.rrd"
    log = record_episode(path, env_id)
    angles, times = log["angles"], log["times"]
    assert path.exists() and not path.with_name(path.name + ".partial").exists()
    series, properties = read(path)
    assert properties["controller"] == "pd" and properties["scenario"] == "test"
    assert properties["seed"] == "3" and properties["status"] == "complete" and properties["env_id"] == env_id
    bodies = ["/world/bodies/hand", "/world/bodies/focal_rod_pos", "/world/bodies/focal_rod_neg"]
    if env_id.endswith("TAWE-v1"):
        bodies += [f"/world/bodies/tawe_link{i}" for i in range(1, 5)]
    for entity in bodies + ["/plots/angles/q1", "/plots/angles/rho2", "/plots/tremor/fe", "/plots/control/rud",
                            "/plots/reward/total", "/plots/reward/tracking", "/plots/reward/effort"]:
        assert entity in series, entity
    for entity in bodies:         # the loader's qpos0 pose at t0, then one pose per control step (and the reset)
        assert len(series[entity][0]) == len(times) + 1
    geoms = {e for e in series if e.startswith("/world/visual_geometries/") and e.endswith("#static")}
    assert "/world/visual_geometries/hand/carpal_ellipsoid#static" in geoms
    assert len(geoms) == gymnasium.make(env_id).unwrapped.model.ngeom          # every geom drawn, TAWE's too
    for axis, name in enumerate(("q1", "q2")):
        t, logged = scalars(series, f"/plots/angles/{name}")
        np.testing.assert_allclose(t, times, atol=1e-9)
        np.testing.assert_array_equal(logged, angles[:, axis])
    t, reward = scalars(series, "/plots/reward/total")      # one per step, none at the reset
    np.testing.assert_allclose(t, times[1:], atol=1e-9)
    np.testing.assert_allclose(reward, log["rewards"], rtol=1e-12)
    assert not any(e.startswith("/plots/qp") or e.endswith("_estimate") for e in series)   # pd has neither


def test_recording_logs_the_tremor_estimate_and_qp_iterations(tmp_path):
    """mpc-bmflc on the composed TAWE model: the estimate beside the true tremor, the QP iterations, the
    reward terms; rerun's own checker accepts the file."""
    import shutil
    import subprocess
    path = tmp_path / "mpc.rrd"
    log = record_episode(path, "WristGym/TAWE-v1", seconds=0.1, controller="mpc-bmflc")
    series, properties = read(path)
    n = len(log["rewards"])
    assert n == 50 and properties["controller"] == "mpc-bmflc"
    estimates = np.array(log["estimates"])
    assert estimates.shape == (n, 2) and np.abs(estimates).max() > 0
    for j, axis in enumerate(("fe", "rud")):
        t, estimate = scalars(series, f"/plots/tremor/{axis}_estimate")
        np.testing.assert_allclose(t, log["times"][1:], atol=1e-9)
        np.testing.assert_allclose(estimate, estimates[:, j], rtol=1e-12)
        assert len(series[f"/plots/tremor/{axis}"][0]) == n + 1          # the true tremor, beside it
    t, iterations = scalars(series, "/plots/qp/iterations")
    assert len(t) == n and np.all(iterations >= 1)
    np.testing.assert_array_equal(iterations, log["iterations"])
    for term in log["reward_terms"]:
        assert len(series[f"/plots/reward/{term[len('reward_'):]}"][0]) == n
    assert len(series["/world/bodies/tawe_link4"][0]) == n + 2
    rerun_cli = shutil.which("rerun") or str(pathlib.Path(sys.executable).with_name("rerun"))
    if pathlib.Path(rerun_cli).exists():
        result = subprocess.run([rerun_cli, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr


def test_recording_closes_cleanly_on_an_exception(tmp_path):
    path = tmp_path / "aborted.rrd"
    env = wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v1", episode_seconds=1.0), path)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    assert path.exists() and not path.with_name(path.name + ".partial").exists()
    series, properties = read(path)
    assert properties["status"] == "aborted" and properties["steps"] == "11"
    assert len(series["/world/bodies/hand"][0]) == 12    # + the loader's qpos0 pose
    assert "aborted" in summary(path)


def test_bench_record_writes_one_recording_per_episode(tmp_path):
    run_suite("smoke", controllers=["pd"], out=tmp_path, record=True, progress=False)
    recordings = sorted((tmp_path / "recordings").glob("*.rrd"))
    assert len(recordings) == 2                               # none and pd
    _, properties = read(recordings[0])
    assert properties["suite"] == "smoke" and properties["controller"] in ("none", "pd")
