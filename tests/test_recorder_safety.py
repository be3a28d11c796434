"""Recordings are never overwritten silently, and keep what was recorded when the script crashes or is killed."""
import gc
import signal
import subprocess
import sys
import textwrap

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym.benchmarks.runner import run_suite
from wrist_gym.replay import summary

rerun = pytest.importorskip("rerun")
from test_recorder import read  # noqa: E402
from wrist_gym.recorder import EpisodeRecording  # noqa: E402


def recorder(path, seconds=0.05, **kwargs):
    return wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v1", episode_seconds=seconds), path, **kwargs)


def record(path, steps=5, seed=0, **kwargs):
    env = recorder(path, **kwargs)
    env.reset(seed=seed)
    for _ in range(steps):
        env.step(np.zeros(2))
    env.close()
    return path


def q1(series):
    """The recorded q1 rows, as (times in s, values)."""
    times, values = series["/plots/angles/q1"]
    return np.array(times) / 1e9, np.array([v[0] for v in values["Scalars:scalars"]])


def test_a_second_recording_on_an_existing_path_is_refused_unless_overwrite(tmp_path):
    path = record(tmp_path / "episode.rrd", seed=1)
    before = path.read_bytes()
    with pytest.raises(FileExistsError, match="episode.rrd exists: pass overwrite=True"):
        recorder(path)
    with pytest.raises(FileExistsError, match="overwrite=True"):      # the lower-level class refuses too
        EpisodeRecording(gymnasium.make("WristGym/Wrist-v1").unwrapped.model, path)
    assert path.read_bytes() == before and not path.with_name("episode.rrd.partial").exists()
    record(path, steps=3, seed=2, overwrite=True)                     # explicit: replaced
    _, properties = read(path)
    assert properties["seed"] == "2" and properties["steps"] == "4" and properties["status"] == "complete"


def test_a_later_episode_never_overwrites_an_earlier_file(tmp_path):
    path = tmp_path / "episode.rrd"
    record(tmp_path / "episode-1.rrd", seed=9)                       # left from an earlier run
    env = recorder(path)
    env.reset(seed=0)
    env.step(np.zeros(2))
    with pytest.raises(FileExistsError, match="episode-1.rrd exists"):
        env.reset(seed=1)                                            # the second episode's file
    assert read(tmp_path / "episode-1.rrd")[1]["seed"] == "9"
    assert read(path)[1]["status"] == "complete"                     # the first one was still finished


def test_two_live_recorders_on_one_path_are_refused_even_with_overwrite(tmp_path):
    path = tmp_path / "episode.rrd"
    first = recorder(path)
    with pytest.raises(RuntimeError, match="another RerunRecorder in this process is recording to"):
        recorder(path, overwrite=True)
    first.reset(seed=0)
    first.step(np.zeros(2))
    with pytest.raises(RuntimeError, match="already writing"):
        EpisodeRecording(first.unwrapped.model, path, overwrite=True)
    first.close()
    record(path, seed=4, overwrite=True)                             # once the first is closed
    assert read(path)[1]["seed"] == "4"


def test_a_dropped_recorder_keeps_its_rows_marked_incomplete(tmp_path):
    path = tmp_path / "dropped.rrd"
    env = recorder(path, seconds=1.0)
    env.reset(seed=0)
    for _ in range(7):
        env.step(np.zeros(2))
    del env
    gc.collect()
    series, properties = read(path)
    assert properties["status"] == "incomplete" and properties["steps"] == "8"
    assert len(q1(series)[0]) == 8
    record(tmp_path / "dropped.rrd", overwrite=True)                 # the path is free again


#: a user's script: records @STEPS@ steps in main() (called by @CALL@), saves their times, then runs @END@
CRASH = """
import sys
import gymnasium
import numpy as np
import wrist_gym

def main():
    env = wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v1", episode_seconds=1.0), sys.argv[1],
                                  properties={"scenario": "crash"}, flush_every=100)
    env.reset(seed=0)
    times = []
    for _ in range(@STEPS@):
        times.append(env.step(np.zeros(2))[4]["time"])
    np.save(sys.argv[1] + ".times.npy", times)
    @END@

@CALL@
"""


def script(steps, end, call="main()"):
    return CRASH.replace("@STEPS@", str(steps)).replace("@END@", end).replace("@CALL@", call)


@pytest.mark.parametrize("scope", ["global", "function"])
def test_a_script_that_raises_keeps_every_recorded_step(tmp_path, scope):
    """130 steps (one flush of 100 rows, 31 buffered), then the script raises before close()."""
    path = tmp_path / "crash.rrd"
    code = script(130, 'raise RuntimeError("the user script failed")',
                  "main()" if scope == "function" else "env = None\nmain()")
    if scope == "global":                    # the recorder held by a module global until the interpreter exits
        code = code.replace("def main():\n    env", "def main():\n    global env\n    env")
    result = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "the user script failed" in result.stderr
    assert "could not finish" not in result.stderr
    assert path.exists() and not path.with_name("crash.rrd.partial").exists()
    series, properties = read(path)
    assert properties["status"] == "incomplete" and properties["steps"] == "131"
    assert properties["scenario"] == "crash"
    t, _ = q1(series)
    np.testing.assert_allclose(t, np.r_[0.0, np.load(str(path) + ".times.npy")], atol=1e-9)
    assert len(series["/plots/reward/total"][0]) == 130
    assert "status = incomplete" in summary(path)


def test_a_killed_process_leaves_the_flushed_rows_in_the_partial_file(tmp_path):
    """SIGKILL after 250 steps with flush_every=100: runs no Python, so the .partial holds the 200 rows flushed."""
    path = tmp_path / "killed.rrd"
    code = script(249, "import os, signal; os.kill(os.getpid(), signal.SIGKILL)")
    result = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == -signal.SIGKILL
    partial = path.with_name("killed.rrd.partial")
    assert not path.exists() and partial.exists()
    with pytest.warns(Warning, match="no footer"):
        series, properties = read(partial)
    assert properties["status"] == "incomplete" and properties["steps"] == "200"
    t, _ = q1(series)
    np.testing.assert_allclose(t, np.r_[0.0, np.load(str(path) + ".times.npy")][:200], atol=1e-9)
    assert "/world/visual_geometries/hand/carpal_ellipsoid#static" in series
    assert "unfinished" in summary(partial)
    with pytest.raises(FileExistsError, match="killed.rrd.partial exists: another process is recording"):
        recorder(path)
    record(path, overwrite=True)
    assert not partial.exists() and read(path)[1]["status"] == "complete"


def test_bad_recorder_input_raises_naming_the_parameter(tmp_path):
    (tmp_path / "file").write_text("")
    model = gymnasium.make("WristGym/Wrist-v1").unwrapped.model
    with pytest.raises(TypeError, match="path must be a str or os.PathLike"):
        recorder(3)
    with pytest.raises(ValueError, match="path .* is a folder"):
        recorder(tmp_path)
    with pytest.raises(ValueError, match="path .*: .*file is not a folder"):
        recorder(tmp_path / "file" / "deeper" / "e.rrd")
    with pytest.raises(ValueError, match="flush_every"):
        recorder(tmp_path / "e.rrd", flush_every=0)
    with pytest.raises(TypeError, match="properties must be a mapping"):
        recorder(tmp_path / "e.rrd", properties=["seed", 0])
    with pytest.raises(TypeError, match="model must be a mujoco.MjModel"):
        EpisodeRecording("wrist.xml", tmp_path / "e.rrd")
    env = recorder(tmp_path / "e.rrd")
    _, info = env.reset(seed=0)
    recording, data = env.recording, env.unwrapped.data
    bad = [({"info": dict(info, angles=np.zeros(3))}, ValueError, r"info\['angles'\] must be 2 numbers"),
           ({"info": {k: v for k, v in info.items() if k != "reference"}}, KeyError, "info lacks reference"),
           ({"reward": "high"}, TypeError, "reward must be a number"),
           ({"reward": 0.0, "tremor_estimate": np.zeros(3)}, ValueError, "tremor_estimate must be 2 numbers"),
           ({"reward": 0.0, "qp_iterations": "many"}, TypeError, "qp_iterations must be a number"),
           ({"time": "now"}, TypeError, "time must be a number"),
           ({"data": info}, TypeError, "data must be a mujoco.MjData")]
    for change, error, match in bad:
        kwargs = dict({"time": 0.002, "data": data, "info": info}, **change)
        with pytest.raises(error, match=match):
            recording.log_step(**kwargs)
    assert recording.steps == 1                                      # nothing half-buffered by a refused row
    with pytest.raises(ValueError, match="status must be one of"):
        recording.close("done")
    env.close()
    series, properties = read(tmp_path / "e.rrd")
    assert properties["steps"] == "1" and len(q1(series)[0]) == 1


def test_bench_rerun_rerecords_a_missing_recording_over_a_stale_partial(tmp_path):
    run_suite("smoke", controllers=["pd"], out=tmp_path, record=True, progress=False)
    first, second = sorted((tmp_path / "recordings").glob("*.rrd"))
    kept = second.read_bytes()
    first.unlink()
    first.with_name(first.name + ".partial").write_bytes(b"left by a killed worker")
    run_suite("smoke", controllers=["pd"], out=tmp_path, record=True, progress=False)
    assert sorted((tmp_path / "recordings").iterdir()) == [first, second]
    assert read(first)[1]["status"] == "complete" and second.read_bytes() == kept


def test_a_forked_child_leaves_its_parents_recording_alone(tmp_path):
    path = tmp_path / "fork.rrd"
    code = script(5, "pid = os.fork()\n    if pid == 0:\n        sys.exit(0)\n    os.waitpid(pid, 0)\n"
                     "    assert os.path.exists(sys.argv[1] + '.partial')\n"
                     "    env.step(np.zeros(2))\n    env.close()").replace("import sys", "import os, sys")
    result = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "could not finish" not in result.stderr                   # the child did not try to close it
    _, properties = read(path)
    assert properties["status"] == "complete" and properties["steps"] == "7"


def test_a_torn_recording_raises_naming_the_file(tmp_path):
    """A kill during a write can tear the last message: rerun cannot read the file, and summary() says which."""
    whole = record(tmp_path / "whole.rrd", steps=20).read_bytes()
    torn = tmp_path / "torn.rrd"
    torn.write_bytes(whole[:len(whole) // 2])
    with pytest.raises(ValueError, match="cannot read the recording .*torn.rrd"):
        summary(torn)
