"""Fill the model cards of the shipped learned policies of the current ids from the tracked results: their
benchmark per scenario (the headline suite of their task) and where they fail in every tracked suite that ran
them (over the distortion cap, ended early, below a tuned designed controller), as
:func:`wrist_gym.benchmarks.report.policy_benchmark` reads them.

    python -m studies.policy_cards [--results results] [--check]

Run after ``make results`` (the policies' cards then say what the suites measured); ``--check`` only reports
the cards that differ.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

from wrist_gym.benchmarks import report
from wrist_gym.rl.shipped import shipped_policies

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the tuned designed controller each task's policies are compared with: the simplest tuned law of the task
AGAINST = {"suppress": "damping", "assist": "pd"}
#: the suite whose per-scenario numbers a card holds (every suite that ran the policy adds where it fails)
HEADLINE = {"suppress": "suppress", "assist": "default"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", default=str(ROOT / "results"), help="the tracked results folders")
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a card differs")
    args = parser.parse_args(argv)
    loaded = [report.load_results(f) for f in report.results_folders([args.results])]
    folder = ROOT / "wrist_gym" / "policies"
    stale = []
    for name, card in shipped_policies().items():
        env_id, task, algo = card["env_id"], card["task"], card["algo"]
        found = [(s, r) for s, r in loaded if s["task"] == task and any(x["env_id"] == env_id and
                                                                          x["controller"] == algo for x in r)]
        if not found:
            continue
        found.sort(key=lambda pair: pair[0]["suite"] != HEADLINE[task])     # the headline suite's first
        benches = [report.policy_benchmark(s, r, algo, env_id, AGAINST[task]) for s, r in found]
        bench = benches[0]
        fails = " | ".join(b.pop("fails") for b in benches)
        path = folder / f"{name}.json"
        data = json.loads(path.read_text())
        new = dict(data, model_card=dict(data["model_card"], benchmark=bench, fails=fails))
        if new != data:
            stale.append(name)
            if not args.check:
                path.write_text(json.dumps(new, indent=2) + "\n")
        print(f"{name}: {fails}")
    if args.check and stale:
        print(f"out of date: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
