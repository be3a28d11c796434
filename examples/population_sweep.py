"""A population sweep: controllers on virtual patients drawn from the population suite's ranges.

    python examples/population_sweep.py --patients 2 --seconds 1.5       # tiny
    wrist-gym bench --suite population --jobs 2                           # the full suite (200 patients)

Writes a suite file with a smaller grid next to the results and runs it through the benchmark runner (the
same code as ``wrist-gym bench``: resumable, results.jsonl / summary.md).
"""
import argparse
import importlib.resources
import pathlib
import re

from wrist_gym.benchmarks.runner import run_suite


def main(patients: int = 2, seconds: float = 1.5, out: str = "out/example-population",
         controllers: tuple = ("none", "damping")) -> str:
    text = importlib.resources.files("wrist_gym.benchmarks").joinpath("suite_files/population.toml").read_text()
    text = re.sub(r"(?m)^n = \d+", f"n = {patients}", text)
    text = re.sub(r"(?m)^episode_seconds = [\d.]+", f"episode_seconds = {seconds}", text)
    text = re.sub(r'(?m)^name = "population"', 'name = "population-example"', text)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    suite = out / "population-example.toml"
    suite.write_text(text)
    summary = run_suite(str(suite), controllers=list(controllers), seeds=1, jobs=1, out=str(out / "results"),
                        progress=False)
    print(summary)
    return summary


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--patients", type=int, default=2, help="virtual patients")
    parser.add_argument("--seconds", type=float, default=1.5, help="episode length (s)")
    parser.add_argument("--out", default="out/example-population", help="output folder")
    args = parser.parse_args()
    main(args.patients, args.seconds, args.out)
