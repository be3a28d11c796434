"""Every script in examples/ runs, on a short budget (CI runs them through this test)."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
RUNS = {
    "quick_start.py": ["--seconds", "0.3"],
    "train_policy.py": ["--steps", "256", "--out", "{tmp}/train"],
    "record_and_replay.py": ["--seconds", "0.2", "--out", "{tmp}/episode.rrd"],
    "population_sweep.py": ["--patients", "1", "--seconds", "1.2", "--out", "{tmp}/population"],
}


def test_every_example_is_run_here():
    scripts = {p.name for p in (ROOT / "examples").glob("*.py")}
    assert scripts == set(RUNS) | {"my_controller.py"}           # my_controller.py: tests/test_open_benchmark.py


@pytest.mark.parametrize("script", sorted(RUNS))
def test_example_runs(script, tmp_path):
    args = [a.format(tmp=tmp_path) for a in RUNS[script]]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    result = subprocess.run([sys.executable, str(ROOT / "examples" / script), *args], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip()
