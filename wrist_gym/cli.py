"""The ``wrist-gym`` console script: ``bench``, ``tune``, ``report``, ``train``, ``replay``, ``info``, ``identify``,
``validate``, ``view``, ``export-mjcf`` (each with ``--help``; ``wrist-gym --version``)."""
from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Sequence


def _train(args):
    from .extras import require
    require("rl", "wrist-gym train")
    from .rl.train import train
    path = train(args.config, args.out, steps=args.steps, wall_s=args.wall_s, seed=args.seed, resume=args.resume,
                 n_envs=args.n_envs, progress_bar=not args.no_progress, vec=args.vec)
    print(f"wrote {path}, {path.with_suffix('.json')} and the learning curve {path.parent / 'curve.png'}")


def _info(args):
    import gymnasium

    from . import JOINT_TYPES
    from .extras import EXTRAS, available, versions
    from .tremor import PRESETS
    from .voluntary import REFERENCES
    from .controllers import all_names
    for key, value in versions().items():
        print(f"{key:18s} {value}")
    print("extras            ", ", ".join(f"{name} ({'installed' if available(name) else 'missing'})"
                                          for name in EXTRAS))
    print("environments      ", ", ".join(e for e in gymnasium.registry if e.startswith("WristGym/")))
    print("joints            ", ", ".join(JOINT_TYPES))
    print("tremors           ", ", ".join(PRESETS))
    print("references        ", ", ".join(REFERENCES))
    print("controllers       ", ", ".join(all_names()))
    from .benchmarks.suites import SUITES
    print("suites            ", ", ".join(SUITES))
    from .rl import trained_for
    from .rl.shipped import shipped_policies
    policies = shipped_policies()
    for meta in policies.values():
        training = meta.get("training", {})
        wall = training.get("wall_s")
        minutes = f"{wall / 60:.1f} min" if isinstance(wall, (int, float)) else "? min"
        made_for = trained_for.describe(trained_for.of_card(meta))
        print(f"policy            {meta['name']} ({meta['algo']}; trained for {made_for}): "
              f"{training.get('steps', '?')} steps, {minutes}")
    if not policies:
        print("policy             none shipped")


def _add_plugin_paths(paths):
    """``--plugin-path DIR``: the folders ``--controllers package.module:Class`` is imported from (the only way
    the CLI adds to ``sys.path``; the current folder is never added)."""
    import os
    for path in paths or ():
        folder = os.path.abspath(os.path.expanduser(path))
        if not os.path.isdir(folder):
            raise ValueError(f"--plugin-path {path!r}: not a folder (the folder holding your controller's module)")
        if folder not in sys.path:
            sys.path.insert(0, folder)


def _bench(args):
    from .extras import require
    if args.record or args.record_filter:
        require("replay", "wrist-gym bench --record")
    if args.executor == "ray":
        require("ray", "wrist-gym bench --executor ray")
    from .benchmarks.runner import run_suite
    _add_plugin_paths(args.plugin_path)
    run_suite(args.suite, controllers=args.controllers, seeds=args.seeds, jobs=args.jobs, out=args.out,
              record=args.record, executor=args.executor, address=args.address, record_filter=args.record_filter,
              policies=args.policy, episode_timeout_s=args.episode_timeout, progress=not args.no_progress,
              **({} if args.max_episodes is None else {"max_episodes": args.max_episodes}))


def _param_range(text):
    """argparse type: ``NAME=LOW:HIGH``, a range of a tunable parameter."""
    name, sep, bounds = text.partition("=")
    low, colon, high = bounds.partition(":")
    try:
        if not (sep and colon and name):
            raise ValueError
        return name, (float(low), float(high))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH (e.g. damping=0.1:1.5), got {text!r}") from None


_param_range.__name__ = "NAME=LOW:HIGH"


def _tune(args):
    from .extras import require
    require("tune", "wrist-gym tune")
    from .benchmarks.suites import get_suite
    from .benchmarks.tuning import default_suite, tune
    args.suite = args.suite or default_suite(args.controller)
    suite = get_suite(args.suite)
    envs = args.env or list(dict.fromkeys(s.env_id for s in suite.scenarios))
    params = dict(args.param) if args.param else None
    for env_id in envs:
        command = (f"wrist-gym tune {args.controller} --suite {args.suite} --env {env_id} --budget {args.budget} "
                   f"--seed {args.seed} --sampler {args.sampler}"
                   + "".join(f" --param {k}={lo:g}:{hi:g}" for k, (lo, hi) in (params or {}).items()))
        result = tune(args.controller, suite=args.suite, budget=args.budget, seed=args.seed, out=args.out,
                      sampler=args.sampler, env_id=env_id, params=params, progress=not args.no_progress,
                      command=command)
        values = ", ".join(f"{k}={v:.4g}" for k, v in result.parameters.items())
        cost = (f"distortion {result.objective['distortion_deg']:.2f} deg, resistance "
                f"{result.objective['resistance_nm']:.3f} N·m" if suite.task == "suppress"
                else f"tracking error {result.objective['distortion_deg']:.2f} deg")
        print(f"{args.controller} on {env_id}: {values}; objective {result.objective['value']:.2f} dB "
              f"(reduction {result.objective['reduction_db']:.2f} dB, {cost}); {result.steps_used:,} of "
              f"{result.budget_steps:,} env steps, {result.trials} trials")
        print(f"card: {result.card_path} (copy it into controllers/tuned/ to ship it)")


def _report(args):
    from .benchmarks import report as results
    if args.docs is None:
        if len(args.out) != 1:
            raise ValueError(f"out: one bench folder without --docs, got {len(args.out)}: {' '.join(args.out)}")
        if args.readme is not None or args.headline is not None or args.check:
            raise ValueError("--readme, --headline and --check go with --docs DIR")
        if args.export is not None:
            print(f"results folder: {results.export_results(args.out[0], args.export)}")
        else:
            results.report(args.out[0])
        return
    if args.export is not None:
        raise ValueError("--export reads a bench folder; --docs reads results folders: give one of them")
    pages = results.result_pages(args.out, docs=args.docs, readme=args.readme, headline=args.headline)
    changed = results.write_pages(pages, check=args.check)
    if args.check:
        if changed:
            print("wrist-gym report: out of date (regenerate with wrist-gym report ... --docs without --check):\n  "
                  + "\n  ".join(changed))
            raise SystemExit(1)
        print(f"wrist-gym report: all {len(pages)} generated files are up to date")
        return
    print(f"wrote {len(changed)} of {len(pages)} generated files ({len(pages) - len(changed)} unchanged):"
          + "".join(f"\n  {name}" for name in changed))


def _replay(args):
    from .extras import require
    require("replay", "wrist-gym replay")
    from .replay import replay
    replay(args.file)


def _identify(args):
    from . import identification
    if args.population:
        accuracy = identification.population_accuracy(args.env, n=args.population, seconds=args.seconds,
                                                      seed=args.seed)
        print(f"{args.env}, {args.population} patients (c0 16-24 mm, kc 1.3-1.8, l0 80-120 mm, the four joints "
              f"in turn), {args.seconds:g} s calibration each, seed {args.seed}:")
        print(identification.accuracy_table(accuracy))
        return
    import gymnasium
    patient = {k: getattr(args, k) for k in ("c0", "kc", "l0", "m") if getattr(args, k) is not None}
    env = gymnasium.make(args.env, tremor="none", episode_seconds=args.seconds, joint=args.joint, **patient)
    hand_mass = args.hand_mass if args.hand_mass is not None else (args.m if args.m is not None else 1.0)
    result = identification.identify(env, seconds=args.seconds, seed=args.seed, sensor_noise=args.noise,
                                     hand_mass=hand_mass)
    print(f"{args.env}, sensors {args.noise}:")
    print(result.summary())


def _validate(args):
    from .validation.report import summary, validate
    command = "wrist-gym validate" + "".join(f" --env {e}" for e in args.env or ()) + \
        "".join(f" --kwarg {k}" for k in args.kwarg) + (" --quick" if args.quick else "")
    outcomes = validate(args.env, out=args.out, docs=args.docs, quick=args.quick, command=command,
                        env_kwargs=_env_kwargs(args.kwarg))
    for env_id, outcome in outcomes.items():
        print(f"{env_id}: {summary(outcome.rows)}")
    for target in (args.out, args.docs):
        if target is not None:
            print(f"wrote {target}")


def _env_kwargs(pairs):
    """``KEY=VALUE`` pairs -> kwargs; values are Python literals where they parse (``m=0.8``, ``gravity=False``,
    ``stiffness=(1,2)``), else strings (``tremor=essential``)."""
    import ast
    kwargs = {}
    for pair in pairs or []:
        key, sep, text = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--kwarg {pair!r}: expected KEY=VALUE, e.g. tremor=essential or m=0.8")
        try:
            kwargs[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            kwargs[key] = text
    return kwargs


def _make_env(args):
    import gymnasium
    return gymnasium.make(args.env, **_env_kwargs(args.kwarg))


def _view(args):
    from .viewer import view
    view(_make_env(args), seconds=args.seconds, controller=args.controller)


def _export(args):
    from .export import export_mjcf
    env = _make_env(args)
    path = export_mjcf(env, args.out)
    print(f"wrote {path} (the composed model of {args.env}; mujoco.MjModel.from_xml_path loads it)")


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


def _seconds(text):
    """argparse type: a finite number of seconds > 0 (the error names the valid values)."""
    import math
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    return value


_seconds.__name__ = "seconds > 0"


class _UniqueNames(argparse.Action):
    """--controllers: each name at most once (a repeated name would be run and counted twice)."""

    def __call__(self, parser, namespace, values, option_string=None):
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            parser.error(f"argument {option_string}: controller name(s) given more than once: {', '.join(repeated)}")
        setattr(namespace, self.dest, values)


def build_parser() -> argparse.ArgumentParser:
    """The ``wrist-gym`` argument parser, one subcommand each with its handler as ``func``.

    :returns: the parser
    """
    from . import __version__
    parser = argparse.ArgumentParser(prog="wrist-gym", description="Wrist tremor-suppression benchmarks.")
    parser.add_argument("--version", action="version", version=f"wrist-gym {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="run a scenario suite for several controllers (resumable)")
    bench.add_argument("--suite", default="suppress",
                       help="a shipped suite: suppress (default), suppress-smoke, default (the assist task), smoke, "
                            "population; or a path to a suite file (.toml)")
    bench.add_argument("--controllers", nargs="+", default=None, action=_UniqueNames,
                       help="controller names, each once (default: the suite's): built-in, registered, an entry point "
                            "of group wrist_gym.controllers, or package.module:Class (imported from an installed "
                            "package or a --plugin-path folder; never from the current folder)")
    bench.add_argument("--plugin-path", action="append", default=[], metavar="DIR",
                       help="a folder to import --controllers package.module:Class from (repeatable); the current "
                            "folder is not searched unless given here")
    bench.add_argument("--policy", action="append", default=[], metavar="PATH",
                       help="a saved policy (.pt + .json from wrist-gym train --config, or a stable-baselines3 "
                            ".zip; read without unpickling) to run as controller policy:<file stem>; repeatable")
    bench.add_argument("--seeds", type=_integer(1), default=None, help="seeds per scenario, >= 1 (default: the suite's)")
    bench.add_argument("--jobs", type=_integer(1), default=1, help="parallel worker processes, >= 1")
    bench.add_argument("--no-progress", action="store_true", help="no progress bar (as tune and train)")
    bench.add_argument("--episode-timeout", type=_seconds, default=600.0, metavar="S",
                       help="wall-clock budget of one episode in seconds, finite and > 0 (default 600): an episode "
                            "past it is stopped and reported as failed, and the run goes on")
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
    bench.add_argument("--max-episodes", type=_integer(1), default=None, metavar="N",
                       help="the most episodes (scenarios x runs x seeds) the run may have, checked before any runs "
                            "(default 100000)")
    bench.set_defaults(func=_bench)
    tune = sub.add_parser("tune", help="tune a controller's declared parameters on a tuning suite (Optuna; resumable)",
                          description="Search the controller's declared tunable parameters (Optuna) for the best "
                                      "mean tremor reduction (dB) on the tuning suite's scenarios, with a penalty "
                                      "beyond the caps on voluntary distortion and resistance (assist: on the "
                                      "tracking error), within a budget of env steps. The study is kept in OUT (a "
                                      "rerun continues it); the tuning card is written there.")
    tune.add_argument("controller", metavar="CONTROLLER", help="a controller that declares tunable parameters")
    tune.add_argument("--suite", default=None,
                      help="the tuning suite (default: tune-suppress for a suppress controller, tune-assist for an "
                           "assist one; scenarios and seeds the benchmark never scores)")
    tune.add_argument("--env", action="append", default=None, metavar="ENV_ID",
                      help="an env of the suite to tune on (repeatable; default: each of the suite's envs in turn)")
    tune.add_argument("--budget", type=_integer(1), default=120_000, metavar="STEPS",
                      help="env steps, reference runs included, never exceeded (default 120000)")
    tune.add_argument("--seed", type=_integer(0), default=0, help="the sampler's seed, >= 0")
    tune.add_argument("--out", default="out/tune", help="output folder (the study journal, the references, the card)")
    tune.add_argument("--sampler", choices=("tpe", "cmaes"), default="tpe", help="Optuna sampler (default tpe)")
    tune.add_argument("--param", action="append", type=_param_range, default=None, metavar="NAME=LOW:HIGH",
                      help="search only these parameters, over these ranges inside the declared ones (repeatable)")
    tune.add_argument("--no-progress", action="store_true", help="no progress bar")
    tune.set_defaults(func=_tune)
    report = sub.add_parser(
        "report", help="rebuild summary, tables and figures of a bench folder; or the docs' result pages",
        description="wrist-gym report OUT rebuilds summary.md, the tables and the figures of a bench folder from its "
                    "results; with --export DIR it writes them as a results folder to track instead (the records "
                    "without per-step logs, the suite file, its settings). wrist-gym report RESULTS... --docs DIR "
                    "writes the docs' result pages (markdown and SVG figures) from results folders alone, and "
                    "with --readme the README's headline between its marker lines.",
        epilog="e.g. wrist-gym report out/results/suppress --export results/suppress; "
               "wrist-gym report results --docs docs/results --readme README.md [--check]")
    report.add_argument("out", nargs="+", help="a wrist-gym bench output folder (with results.jsonl); with --docs: "
                                               "results folders, or folders holding them (e.g. results)")
    report.add_argument("--export", default=None, metavar="DIR",
                        help="write the bench folder's results as a results folder DIR (results.jsonl, suite.toml, "
                             "suite.json) instead of rebuilding its summary and figures")
    report.add_argument("--docs", default=None, metavar="DIR",
                        help="write the result pages (index.md, <suite>.md, figures/) into DIR")
    report.add_argument("--readme", default=None, metavar="FILE",
                        help="with --docs: fill FILE's block between <!-- results:begin --> and "
                             "<!-- results:end --> with the headline table and figure")
    report.add_argument("--headline", default=None, metavar="SUITE",
                        help="with --readme: the suite of the headline (default: suppress, else the first)")
    report.add_argument("--check", action="store_true",
                        help="with --docs: write nothing; exit 1 if a generated file differs from what is there")
    report.set_defaults(func=_report)
    train = sub.add_parser("train", help="train a policy from a training config (named, or a .toml/.json file)",
                           description="Train a policy from a training config: algorithm, env, front end, "
                                       "randomisation, budget. Writes <out>/<name>/: the checkpoint, curve.json, "
                                       "curve.png and the policy <name>.pt + <name>.json.")
    from .rl.configs import names as config_names
    train.add_argument("config", metavar="CONFIG",
                       help=f"a named training config ({', '.join(config_names())}) or the path of a .toml or "
                            ".json config file")
    train.add_argument("--steps", type=_integer(1), default=None, help="training steps, >= 1 (default: the config's)")
    train.add_argument("--wall-s", type=float, default=None, help="wall-time budget in s (default: the config's)")
    train.add_argument("--seed", type=_integer(0), default=0, help="seed, >= 0")
    train.add_argument("--resume", action="store_true", help="continue from the checkpoint in <out>/<name>/")
    train.add_argument("--out", default="out/train", help="output folder")
    train.add_argument("--n-envs", type=_integer(1), default=None,
                       help="parallel training envs, >= 1 (default: the config's; not for ARS, whose rollouts "
                            "per iteration its directions set)")
    train.add_argument("--vec", choices=("batched", "subproc"), default=None,
                       help="how the envs are stepped: one batched vector env in this process (wrist_gym.vector) "
                            "or one process per env (SB3 SubprocVecEnv); default: the config's \"vec\" key, "
                            "else batched")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_train)
    replay = sub.add_parser("replay", help="open a rerun recording (or print its summary)")
    replay.add_argument("file", help="a .rrd recording (from wrist-gym bench --record or RerunRecorder)")
    replay.set_defaults(func=_replay)
    identify = sub.add_parser(
        "identify", help="identify a simulated patient's wrist (c0, kc, l0, joint type) from a calibration motion",
        description="Drive a slow Lissajous calibration motion through the device, record what its sensors see "
                    "(TAWE-v1: the six exo encoders through the exo's own forward kinematics, and the motor "
                    "torques; Wrist-v1: an IMU pair and the device torque) and fit the wrist: joint type from "
                    "the twist pattern (the paper's r_zθ), c0 and kc from the centre path (TAWE only: IMUs do "
                    "not see translation), l0 from the holding torque. Prints estimates ± standard error and "
                    "the simulation's truth. --population N prints the accuracy table over N patients instead.")
    identify.add_argument("--env", default="WristGym/TAWE-v1", choices=("WristGym/TAWE-v1", "WristGym/Wrist-v1"),
                          help="the device: TAWE-v1 (exo encoders, default) or Wrist-v1 (an IMU pair)")
    identify.add_argument("--joint", default="ellipsoidal",
                          choices=("ellipsoidal", "fe-rud", "rud-fe", "double-universal"),
                          help="the simulated patient's joint (the truth)")
    identify.add_argument("--c0", type=float, help="the patient's ellipsoid semi-axis c0 (m; default 0.02)")
    identify.add_argument("--kc", type=float, help="the patient's axis ratio kc > 1 (default 1.5)")
    identify.add_argument("--l0", type=float, help="the patient's hand COM distance l0 (m; default 0.10)")
    identify.add_argument("--m", type=float, help="the patient's hand mass (kg; default 1.0)")
    identify.add_argument("--hand-mass", type=float, default=None,
                          help="the hand mass the device is told (kg; default: --m, i.e. a weighed hand, else "
                               "1.0): the holding torque gives m*l0")
    identify.add_argument("--seconds", type=float, default=10.0, help="calibration length (s, >= 1.5; default 10)")
    identify.add_argument("--seed", type=_integer(0), default=0, help="seed of the env and the sensor noise, >= 0")
    identify.add_argument("--noise", default="ideal", choices=("ideal", "realistic"),
                          help="sensor model: ideal (exact) or realistic (14-bit encoders, 0.5° IMUs, torque "
                               "noise and gain error; see wrist_gym.identification)")
    identify.add_argument("--population", type=_integer(1), default=None, metavar="N",
                          help="instead: the accuracy table over N patients, ideal and realistic sensors")
    identify.set_defaults(func=_identify)
    validate = sub.add_parser(
        "validate", help="measure the simulated person and plant against published human data",
        description="Run laboratory protocols on suppress envs (passive natural frequency and damping, torque-pulse "
                    "response, reflex latencies, holding stiffness, load correction, strength, minimum-jerk reaches "
                    "and tracking, each tremor preset without a device, a ladder of viscous dampers) and write a "
                    "table (quantity, simulated, published value, source key, within?) and a figure. A full run "
                    "takes a few minutes per env; --quick runs a short protocol set.")
    from .validation.protocols import default_env_ids
    validate.add_argument("--env", action="append", default=None, metavar="ID",
                          help="a suppress env id (repeatable; default: " + ", ".join(default_env_ids()) + ")")
    validate.add_argument("--kwarg", action="append", default=[], metavar="KEY=VALUE",
                          help="an env kwarg for every env, e.g. hand=paper (repeatable)")
    validate.add_argument("--out", default=None, metavar="DIR",
                          help="write validation.md, validation.json and validation.png into DIR")
    validate.add_argument("--docs", default=None, metavar="PAGE",
                          help="write the table as a docs page (e.g. docs/validation.md), its figure beside it")
    validate.add_argument("--quick", action="store_true",
                          help="short episodes, one seed, two tremor presets, three dampers")
    validate.set_defaults(func=_validate)
    info = sub.add_parser("info", help="versions of every dependency, extras, environments, shipped policies")
    info.set_defaults(func=_info)
    for name, helptext, func in (
            ("view", "open MuJoCo's interactive viewer on an env (needs a display)", _view),
            ("export-mjcf", "write an env's composed model (Wrist, or Wrist + TAWE) as one MJCF file", _export)):
        command = sub.add_parser(name, help=helptext, description=helptext)
        command.add_argument("--env", default="WristGym/Wrist-v1", help="registered env id (default WristGym/Wrist-v1)")
        command.add_argument("--kwarg", action="append", default=[], metavar="KEY=VALUE",
                             help="an env kwarg, e.g. joint=fe-rud, m=0.8, tremor=essential (repeatable)")
        if name == "view":
            command.add_argument("--seconds", type=float, default=None,
                                 help="close after this many simulated seconds (default: when the window closes)")
            command.add_argument("--controller", default="none",
                                 help="controller acting in the viewer (a wrist-gym controller name; default none)")
        else:
            command.add_argument("--out", default="model.xml", help="output MJCF file (default model.xml)")
        command.set_defaults(func=func)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``wrist-gym`` command; a ``ValueError``, ``RuntimeError`` or ``ImportError`` is printed, not raised.

    :param argv: the arguments (default: ``sys.argv[1:]``)
    :returns: the exit status: 0, or 2 after an error
    """
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, RuntimeError, ImportError) as error:
        print(f"wrist-gym: error: {error}", file=sys.stderr)
        return 2
    return 0


def _drop_script_folder() -> None:
    """``python -m wrist_gym.cli`` puts the current folder first on ``sys.path``; take it off, so that a
    ``tqdm.py`` lying where a user runs the benchmark is never imported (``--plugin-path .`` adds it on purpose)."""
    import os
    if not sys.flags.safe_path and sys.path and sys.path[0] in ("", os.getcwd()):
        del sys.path[0]


if __name__ == "__main__":
    _drop_script_folder()
    raise SystemExit(main())
