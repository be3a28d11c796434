"""Episodes recorded to rerun and read back with rerun.chunk.RrdReader."""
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


def record_episode(path, env_id="WristGym/Wrist-v0", seconds=0.3):
    env = wrist_gym.RerunRecorder(gymnasium.make(env_id, episode_seconds=seconds, reference="eq33"), path,
                                  properties={"scenario": "test", "controller": "pd"})
    ctrl = controllers.make("pd", env)
    obs, info = env.reset(seed=3)
    ctrl.reset()
    angles, times = [info["angles"]], [info["time"]]
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(ctrl.act(obs, info))
        assert not path.exists()                         # written under a temporary name until complete
        angles.append(info["angles"]), times.append(info["time"])
        done = terminated or truncated
    env.close()
    return np.array(angles), np.array(times)


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v0", "WristGym/TAWE-v0"])
def test_recording_round_trip(tmp_path, env_id):
    path = tmp_path / "episode.rrd"
    angles, times = record_episode(path, env_id)
    assert path.exists() and not path.with_name(path.name + ".partial").exists()
    series, properties = read(path)
    assert properties["controller"] == "pd" and properties["scenario"] == "test"
    assert properties["seed"] == "3" and properties["status"] == "complete" and properties["env_id"] == env_id
    bodies = ["/world/hand", "/world/focal_rod_pos", "/world/focal_rod_neg"]
    if env_id.endswith("TAWE-v0"):
        bodies += [f"/world/tawe_link{i}" for i in range(1, 5)]
    for entity in bodies + ["/plots/angles/q1", "/plots/angles/rho2", "/plots/tremor/fe", "/plots/control/rud"]:
        assert entity in series, entity
    for entity in bodies:                                  # one pose per control step (and the reset)
        assert len(series[entity][0]) == len(times)
    assert "/world/hand/carpal_ellipsoid#static" in series
    for axis, name in enumerate(("q1", "q2")):
        t, values = series[f"/plots/angles/{name}"]
        np.testing.assert_allclose(np.array(t) / 1e9, times, atol=1e-9)
        logged = np.array([v[0] for v in values["Scalars:scalars"]])
        np.testing.assert_array_equal(logged, angles[:, axis])


def test_recording_closes_cleanly_on_an_exception(tmp_path):
    path = tmp_path / "aborted.rrd"
    env = wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v0", episode_seconds=1.0), path)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    assert path.exists() and not path.with_name(path.name + ".partial").exists()
    series, properties = read(path)
    assert properties["status"] == "aborted" and properties["steps"] == "11"
    assert len(series["/world/hand"][0]) == 11
    assert "aborted" in summary(path)


def test_bench_record_writes_one_recording_per_episode(tmp_path):
    run_suite("smoke", controllers=["pd"], out=tmp_path, record=True, progress=False)
    recordings = sorted((tmp_path / "recordings").glob("*.rrd"))
    assert len(recordings) == 2                               # none and pd
    _, properties = read(recordings[0])
    assert properties["suite"] == "smoke" and properties["controller"] in ("none", "pd")
