"""The ``wrist-gym`` console script: ``bench``, ``report``, ``train``, ``replay``, ``info`` (each with ``--help``)."""
from __future__ import annotations

import argparse
import sys


def _train(args):
    from .rl import train
    path = train(args.algo, args.env, args.steps, args.out, seed=args.seed, n_envs=args.n_envs,
                 progress_bar=not args.no_progress)
    print(f"wrote {path} and {path.with_suffix('.json')}")


def _info(args):
    import gymnasium
    import importlib.resources
    import json

    from . import JOINT_TYPES
    from .rl import versions
    from .tremor import PRESETS
    from .voluntary import REFERENCES
    from .controllers import all_names
    for key, value in versions().items():
        print(f"{key:18s} {value}")
    print("environments      ", ", ".join(e for e in gymnasium.registry if e.startswith("WristGym/")))
    print("joints            ", ", ".join(JOINT_TYPES))
    print("tremors           ", ", ".join(PRESETS))
    print("references        ", ", ".join(REFERENCES))
    print("controllers       ", ", ".join(all_names()))
    from .benchmarks.suites import SUITES
    print("suites            ", ", ".join(SUITES))
    folder = importlib.resources.files("wrist_gym.policies")
    policies = sorted(p.name for p in folder.iterdir() if p.name.endswith(".json"))
    for name in policies:
        meta = json.loads(folder.joinpath(name).read_text())
        print(f"policy            {meta['name']}: {meta['config']['steps']} steps, "
              f"{meta['wall_time_s'] / 60:.1f} min, evaluation return {meta['evaluation']['mean_return']:.1f}")
    if not policies:
        print("policy             none shipped")


def _bench(args):
    import os
    from .benchmarks.runner import run_suite
    if os.getcwd() not in sys.path:          # --controllers package.module:Class from the current folder
        sys.path.insert(0, os.getcwd())
    run_suite(args.suite, controllers=args.controllers, seeds=args.seeds, jobs=args.jobs, out=args.out,
              record=args.record, executor=args.executor, address=args.address, record_filter=args.record_filter,
              policies=args.policy)


def _report(args):
    from .benchmarks.report import report
    report(args.out)


def _replay(args):
    from .replay import replay
    replay(args.file)


def _integer(minimum):
    """argparse type: an integer >= minimum (the error names the valid values)."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


class _UniqueNames(argparse.Action):
    """--controllers: each name at most once (a repeated name would be run and counted twice)."""

    def __call__(self, parser, namespace, values, option_string=None):
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            parser.error(f"argument {option_string}: controller name(s) given more than once: {', '.join(repeated)}")
        setattr(namespace, self.dest, values)


def build_parser():
    parser = argparse.ArgumentParser(prog="wrist-gym", description="Wrist tremor-suppression benchmarks.")
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="run a scenario suite for several controllers (resumable)")
    bench.add_argument("--suite", default="suppress",
                       help="a shipped suite: suppress (default), suppress-smoke, default (the assist task), smoke, "
                            "population; or a path to a suite file (.toml)")
    bench.add_argument("--controllers", nargs="+", default=None, action=_UniqueNames,
                       help="controller names, each once (default: the suite's): built-in, registered, an entry point "
                            "of group wrist_gym.controllers, or package.module:Class")
    bench.add_argument("--policy", action="append", default=[], metavar="PATH",
                       help="a saved stable-baselines3 policy (.zip) to run as controller policy:<file stem>; "
                            "repeatable")
    bench.add_argument("--seeds", type=_integer(1), default=None, help="seeds per scenario, >= 1 (default: the suite's)")
    bench.add_argument("--jobs", type=_integer(1), default=1, help="parallel worker processes, >= 1")
    bench.add_argument("--out", default="out/bench", help="output folder (results.jsonl, summary.md, PNGs)")
    bench.add_argument("--record", action="store_true", help="write a rerun recording per episode")
    bench.add_argument("--record-filter", action="append", default=None, metavar="GLOB",
                       help="record only the episodes whose key (suite@vN|scenario|controller|seed) matches this "
                            "glob, e.g. '*|mpc|0' (implies --record; repeatable)")
    bench.add_argument("--executor", choices=("process", "ray"), default="process",
                       help="process: --jobs local worker processes (default); ray: --jobs Ray workers")
    bench.add_argument("--address", default=None,
                       help="with --executor ray: an existing Ray cluster ('auto', 'ray://host:10001'); "
                            "default: a local Ray instance")
    bench.set_defaults(func=_bench)
    report = sub.add_parser("report", help="rebuild summary, tables and figures of a bench folder from its results")
    report.add_argument("out", help="a wrist-gym bench output folder (with results.jsonl)")
    report.set_defaults(func=_report)
    train = sub.add_parser("train", help="train a stable-baselines3 policy")
    train.add_argument("--algo", choices=("sac", "ppo"), required=True)
    train.add_argument("--env", default="WristGym/Wrist-v0")
    train.add_argument("--steps", type=_integer(1), default=60000, help="training steps, >= 1")
    train.add_argument("--seed", type=_integer(0), default=0, help="seed, >= 0")
    train.add_argument("--n-envs", type=_integer(1), default=2, help="parallel training envs, >= 1")
    train.add_argument("--out", default="out/train")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_train)
    replay = sub.add_parser("replay", help="open a rerun recording (or print its summary)")
    replay.add_argument("file")
    replay.set_defaults(func=_replay)
    info = sub.add_parser("info", help="versions, registered environments, shipped policies")
    info.set_defaults(func=_info)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, RuntimeError) as error:
        print(f"wrist-gym: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
