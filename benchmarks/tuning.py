"""One tuning harness, one budget, for every controller: ``wrist-gym tune CONTROLLER``.

    result = tune("damping", suite="tune-suppress", budget=120_000, out="out/tune")
    result.parameters, result.objective["value"], result.steps_used     # and result.card: the tuning card

**What is searched**: the controller's declared ``tunable`` parameters (:func:`wrist_gym.controllers.tunable`:
constructor keyword -> (low, high, unit)), each over its declared range, log-uniform where the range spans
more than a decade (low > 0 and high / low > 10), else uniform (``params=`` narrows a range or leaves
parameters out; those left out keep the controller's own defaults). The first trial of a new study is the
controller's own defaults, where they lie inside the ranges.

**The objective** (dB, maximised): the mean tremor-power reduction over the tuning episodes (every scenario
and seed of the tuning suite; 10·log10(P_no-device / P), the benchmark's own metric), minus a penalty beyond
the caps (:class:`~wrist_gym.benchmarks.metrics.Caps`; the defaults,
:data:`~wrist_gym.benchmarks.metrics.SUITE_CAPS`, are also the reports' suite score's): for the voluntary
distortion *d* (deg) and the resistance *r* (N·m, the device's torque on the wrist below 2 Hz), each the mean over
the tuning episodes,
``penalty_db × (max(0, d / cap_d − 1) + max(0, r / cap_r − 1))``. The default caps, 3° and 0.4 N·m, are what the
hand-tuned ``damping`` (B = 0.50 N·m·s/rad) costs on the default tuning suite (2.96°, 0.39 N·m): a tuned
controller may buy more reduction only by costing the person no more than that. A
trial in which an episode ends early (out of the ROM, unstable) or fails scores :data:`FAILED_DB`, and its
remaining episodes are not run.

**The budget** is counted in environment steps: every episode's steps count, the reference runs' (the same
person without the device, and without tremor, once per scenario and seed) included. A trial starts only if
its full cost fits in what is left, so the budget is never exceeded.

**In the assist task** (``tune-assist``: the controllers of the ``default`` suite, which see the intent) the
reduction is against no control on the same scenario and seed (the ``none`` controller, the report's own
baseline) and the cost is the voluntary-band tracking error (``tracking_rmse_deg``, against the distortion cap);
an assisting device is meant to push, so no resistance is charged.

**The scenarios are not the benchmark's**: the default tuning suite ``tune-suppress``
(``benchmarks/suite_files/tune-suppress.toml``) runs other motion and tremor pairs than ``suppress`` and seeds
from 1000 (``first_seed``), so a tuned controller is never scored on what it was tuned on.

**Resumable**: the study lives in an Optuna journal in the out folder (``<out>/<controller>@<env>/study.journal``)
with the reference runs (``references/*.npz``); a rerun with the same folder continues the study (a larger
``budget`` runs more trials; the steps already spent count) and refuses a changed suite, caps, sampler, seed
or search space. A trial that was running when a run was killed counts its steps and is marked failed.

The result is a tuning card (:mod:`wrist_gym.controllers.tuned`) written to the out folder; copied into
``controllers/tuned/`` it ships with the package and :func:`wrist_gym.controllers.make` uses it by default.
Optuna is the ``tune`` extra (``pip install 'wrist-gym[tune]'``), imported only when a study runs.
"""
from __future__ import annotations

import dataclasses
import inspect
import json
import math
import pathlib
from typing import TYPE_CHECKING

import numpy as np

import wrist_gym
from wrist_gym import controllers
from wrist_gym.controllers.tuned import CARD_FORMAT, SAMPLERS, card_name, check_card

from .metrics import SUITE_CAPS, Caps, episode_metrics, suppress_metrics
from .runner import play_episode
from .suites import get_suite

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence
    from typing import Any

    from .suites import Scenario, Suite

#: the shipped tuning suites by task (motions and seeds disjoint from the ``suppress`` and ``default`` suites')
DEFAULT_SUITES = {"suppress": "tune-suppress", "assist": "tune-assist"}
#: the objective of a trial in which an episode ended early or failed, dB
FAILED_DB = -60.0
#: a range spanning more than this ratio (low > 0) is searched log-uniformly
LOG_RATIO = 10.0


@dataclasses.dataclass
class TuningResult:
    """What :func:`tune` returns.

    :ivar controller: the controller's name.
    :ivar env_id: the env id it was tuned on.
    :ivar parameters: the best trial's parameters.
    :ivar objective: the best trial's objective and its parts (``value``, ``reduction_db``, ...).
    :ivar budget_steps: the budget, env steps.
    :ivar steps_used: the steps spent, the reference runs' included (at most the budget).
    :ivar trials: the trials run (all runs of the study together).
    :ivar card: the tuning card (:mod:`wrist_gym.controllers.tuned`).
    :ivar card_path: where the card was written.
    """

    controller: str
    env_id: str
    parameters: dict
    objective: dict
    budget_steps: int
    steps_used: int
    trials: int
    card: dict
    card_path: pathlib.Path


def search_space(controller: str, params: Mapping[str, Sequence[float]] | None = None) -> dict:
    """The search space of a controller: each declared tunable parameter's range and scale.

    :param controller: the controller's name.
    :param params: ranges that replace the declared ones, name -> (low, high), each inside the declared
        range; given, only these parameters are searched (None: every declared one, over its declared range).
    :returns: name -> (low, high, log).
    :raises ValueError: for a controller that declares no tunable parameter, a name it does not declare, or a
        range that is not finite, not low < high, or outside the declared range (naming the valid ones).
    """
    declared = controllers.tunable(controller)
    valid = ", ".join(f"{k} [{lo:g}, {hi:g}] {unit}" for k, (lo, hi, unit) in declared.items())
    if not declared:
        raise ValueError(f"controller {controller!r} declares no tunable parameters (a `tunable` class attribute: "
                         f"constructor keyword -> (low, high, unit)); nothing to tune")
    chosen = {k: (lo, hi) for k, (lo, hi, _) in declared.items()} if params is None else dict(params)
    if not chosen:
        raise ValueError(f"params: give at least one parameter of controller {controller!r}; valid: {valid}")
    space = {}
    for name, bounds in chosen.items():
        if name not in declared:
            raise ValueError(f"{name!r} is not a tunable parameter of controller {controller!r}; valid: {valid}")
        try:
            low, high = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name!r}: the range must be (low, high), got {bounds!r}") from None
        d_low, d_high, unit = declared[name]
        if not (math.isfinite(low) and math.isfinite(high) and low < high and d_low <= low and high <= d_high):
            raise ValueError(f"parameter {name!r}: range ({low:g}, {high:g}) must be finite, low < high and inside "
                             f"its declared range [{d_low:g}, {d_high:g}] {unit}")
        space[name] = (low, high, bool(low > 0 and high / low > LOG_RATIO))
    return space


def default_parameters(controller: str, space: Mapping[str, tuple], task: str = "suppress") -> dict:
    """The controller's own defaults of the searched parameters, where its constructor declares them (a class:
    its ``__init__`` and its bases'), inside the space and numbers.

    :param controller: the controller's name.
    :param space: the search space (:func:`search_space`).
    :param task: the tuning suite's task (the suppress task's own defaults,
        :data:`wrist_gym.controllers.SUPPRESS_TUNED`, apply in it only).
    :returns: name -> default (those found).
    """
    factory = controllers._lookup(controller)[0]
    found = dict(controllers.SUPPRESS_TUNED.get(controller, {})) if task == "suppress" else {}
    targets = list(inspect.getmro(factory)) if inspect.isclass(factory) else [factory, getattr(factory, "__wrapped__", None)]
    for target in targets:
        init = getattr(target, "__init__", None) if inspect.isclass(target) else target
        if init is None:
            continue
        try:
            signature = inspect.signature(init)
        except (TypeError, ValueError):
            continue
        for name, parameter in signature.parameters.items():
            if name in space and name not in found and isinstance(parameter.default, (int, float)) \
                    and not isinstance(parameter.default, bool):
                found[name] = float(parameter.default)
    return {k: v for k, v in found.items() if k in space and space[k][0] <= v <= space[k][1]}


def _safe(text):
    return "".join(c if c.isalnum() or c in "-_.@+" else "_" for c in text)


@dataclasses.dataclass
class _Plan:
    """The tuning episodes of one study: (scenario, seed) pairs and each one's steps."""

    suite: Any
    env_id: str
    episodes: list
    steps: list

    @property
    def trial_steps(self):
        return int(sum(self.steps))


def _plan(suite: Suite, env_id: str, seeds: int | None) -> _Plan:
    import gymnasium
    scenarios = [s for s in suite.scenarios if s.env_id == env_id]
    count = int(seeds or suite.seeds)
    episodes = [(s, seed) for s in scenarios for seed in range(suite.first_seed, suite.first_seed + count)]
    steps = []
    for scenario, _ in episodes:
        env_id_, kwargs, _ = scenario.run_spec("controller")
        env = gymnasium.make(env_id_, **kwargs)
        steps.append(int(env.unwrapped.episode_steps))
        env.close()
    return _Plan(suite, env_id, episodes, steps)


def _reference_log(folder: pathlib.Path, scenario: Scenario, seed: int, run: str) -> tuple[dict, int, bool]:
    """The stored log of a reference run, or a new one (played and stored); (log, steps, whether it ran now)."""
    path = folder / f"{_safe(scenario.name)}__{run}__{seed}.npz"
    if path.exists():
        log = dict(np.load(path))
        return log, len(log["angles"]), False
    played = play_episode(scenario, run, seed)
    folder.mkdir(parents=True, exist_ok=True)
    partial = path.with_name("." + path.name + ".partial.npz")
    np.savez_compressed(partial, **played.episode.log)
    partial.replace(path)
    return played.episode.log, played.episode.steps, True


def _sampler(name: str, seed: int):
    import optuna
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    raise ValueError(f"unknown sampler {name!r}; valid: {', '.join(SAMPLERS)}")


def _trial_steps(trial) -> int:
    return int(trial.user_attrs.get("steps", 0))


def evaluate(controller: str, parameters: Mapping[str, float], plan: _Plan, references: Mapping[tuple, tuple],
             caps: Caps, on_episode: Any = None) -> tuple[float, dict]:
    """The objective of one parameter set over the tuning episodes.

    :param controller: the controller's name.
    :param parameters: its keyword arguments (the others: its own defaults, no tuning card).
    :param plan: the tuning episodes.
    :param references: (scenario name, seed) -> (no-device log, intent log).
    :param caps: the caps.
    :param on_episode: called with each episode's steps after it ran (the budget's counter).
    :returns: (objective dB, its parts: reduction_db, distortion_deg, resistance_nm, penalty_db, per_scenario,
        ended_early).
    """
    per = {}
    for (scenario, seed), _ in zip(plan.episodes, plan.steps):
        try:
            played = play_episode(scenario, controller, seed, controller_kwargs=dict(parameters, tuned=False))
        except Exception as error:           # a parameter set the controller refuses, or a diverging episode
            if on_episode is not None:
                on_episode(0)
            return FAILED_DB, {"failed": f"{scenario.name} seed {seed}: {type(error).__name__}: {error}"}
        episode = played.episode
        if on_episode is not None:
            on_episode(episode.steps)
        if episode.ended_early:
            return FAILED_DB, {"failed": f"{scenario.name} seed {seed}: ended early after {episode.steps} steps"}
        # scored as the benchmark scores it: over the band the episode's generator declares
        if plan.suite.task == "suppress":
            no_device, intent = references[(scenario.name, seed)]
            metrics = suppress_metrics(episode.log, played.fs, played.generator, no_device, intent)
            base = suppress_metrics(no_device, played.fs, played.generator)["tremor_band_power"]
            cost = (metrics["distortion_rmse_deg"], metrics["resistance_nm"])
        else:                      # assist: against no control; the cost is the tracking error, no resistance
            (no_control,) = references[(scenario.name, seed)]
            metrics = episode_metrics(episode.log, played.fs, played.generator)
            base = episode_metrics(no_control, played.fs, played.generator)["tremor_band_power"]
            cost = (metrics["tracking_rmse_deg"], 0.0)
        reduction = 10.0 * math.log10(base / max(metrics["tremor_band_power"], 1e-300))
        per.setdefault(scenario.name, []).append((reduction, *cost))
    means = {name: tuple(float(np.mean(column)) for column in zip(*rows)) for name, rows in per.items()}
    reduction = float(np.mean([r for rows in per.values() for r, _, _ in rows]))
    distortion = float(np.mean([d for rows in per.values() for _, d, _ in rows]))
    resistance = float(np.mean([r for rows in per.values() for _, _, r in rows]))
    penalty = caps.penalty(distortion, resistance)
    parts = {"reduction_db": reduction, "distortion_deg": distortion, "resistance_nm": resistance,
             "penalty_db": penalty,
             "per_scenario": {name: {"reduction_db": m[0], "distortion_deg": m[1], "resistance_nm": m[2]}
                              for name, m in means.items()}}
    return reduction - penalty, parts


def default_suite(controller: str) -> str:
    """The tuning suite a controller is tuned on by default: ``tune-suppress`` for a controller of the suppress
    task (``mpc-bmflc`` runs both tasks: the suppress one), else ``tune-assist``.

    :param controller: the controller's name.
    :returns: the suite's name.
    :raises ValueError: for an unknown controller.
    """
    tasks = controllers.controller_tasks(controller)
    return DEFAULT_SUITES["suppress" if "suppress" in tasks else "assist"]


def tune(controller: str, suite: str | Suite | None = None, budget: int = 120_000, seed: int = 0,
         out: str | os.PathLike[str] = "out/tune", sampler: str = "tpe", env_id: str | None = None,
         seeds: int | None = None, caps: Caps | None = None, params: Mapping[str, Sequence[float]] | None = None,
         progress: bool = True, command: str | None = None) -> TuningResult:
    """Tune a controller's declared parameters on a tuning suite within a budget of env steps (resumable).

    :param controller: the controller's name (one that declares ``tunable`` parameters, for the suite's task).
    :param suite: the tuning suite: a shipped suite's name or a ``.toml`` path (None: :func:`default_suite`).
    :param budget: the most env steps spent, reference runs included; never exceeded.
    :param seed: the sampler's seed.
    :param out: the out folder; the study goes in ``<out>/<controller>@<env>/``.
    :param sampler: ``"tpe"`` (default) or ``"cmaes"``.
    :param env_id: the suite's env to tune on (None: its first).
    :param seeds: the number of seeds per scenario (None: the suite's), from its ``first_seed``.
    :param caps: the objective's caps (None: :class:`Caps` ()).
    :param params: ranges replacing the declared ones (:func:`search_space`).
    :param progress: whether a progress bar (tqdm, in env steps) is shown.
    :param command: the command line recorded in the card (None: the equivalent ``wrist-gym tune`` command).
    :returns: the :class:`TuningResult`; its card is written to ``<out>/<controller>@<env>/``.
    :raises ValueError: for a controller without tunable parameters or not for the suite's task, a bad range,
        sampler, budget or seed, a budget smaller than the reference runs and one trial, or an out folder whose
        study was made with another suite, env, caps, sampler, seed or search space.
    :raises RuntimeError: if no trial completed (every one ended early or failed).
    """
    from tqdm import tqdm
    try:
        import optuna
        from optuna.storages.journal import JournalFileBackend, JournalStorage
        from optuna.trial import TrialState
    except ImportError:
        raise ImportError("wrist-gym tune needs Optuna: pip install 'wrist-gym[tune]'") from None
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ValueError(f"budget must be an integer number of env steps >= 1, got {budget!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if sampler not in SAMPLERS:
        raise ValueError(f"unknown sampler {sampler!r}; valid: {', '.join(SAMPLERS)}")
    caps = caps or SUITE_CAPS
    space = search_space(controller, params)
    suite = default_suite(controller) if suite is None else suite
    the_suite = get_suite(suite)
    if the_suite.task not in controllers.controller_tasks(controller):
        raise ValueError(f"controller {controller!r} does not support the {the_suite.task!r} task of suite "
                         f"{the_suite.name!r}")
    envs = list(dict.fromkeys(s.env_id for s in the_suite.scenarios))
    env_id = env_id or envs[0]
    if env_id not in envs:
        raise ValueError(f"env {env_id!r} is not an env of tuning suite {the_suite.name!r}; valid: {', '.join(envs)}")
    plan = _plan(the_suite, env_id, seeds)
    seed_list = sorted({s for _, s in plan.episodes})
    runs = the_suite.baselines             # suppress: no-device and intent; assist: no control
    reference_steps = len(runs) * plan.trial_steps
    if reference_steps + plan.trial_steps > budget:
        raise ValueError(f"budget {budget:,} env steps is too small: the reference runs take {reference_steps:,} "
                         f"and one trial {plan.trial_steps:,} ({len(plan.episodes)} episode(s)); give at least "
                         f"{reference_steps + plan.trial_steps:,}")
    folder = pathlib.Path(out) / _safe(f"{controller}@{env_id}")
    folder.mkdir(parents=True, exist_ok=True)
    config = {"suite": {"name": the_suite.name, "version": the_suite.version, "hash": the_suite.content_hash},
              "env_id": env_id, "seeds": seed_list, "caps": dataclasses.asdict(caps), "sampler": sampler,
              "seed": seed, "space": {k: list(v) for k, v in space.items()}}
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(folder / "study.journal")))
    study = optuna.create_study(study_name=f"{controller}@{env_id}", storage=storage, direction="maximize",
                                sampler=_sampler(sampler, seed), load_if_exists=True)
    stored = study.user_attrs.get("config")
    if stored is None:
        study.set_user_attr("config", config)
        defaults = default_parameters(controller, space, the_suite.task)
        if set(defaults) == set(space):
            study.enqueue_trial(defaults, user_attrs={"defaults": True})
    elif json.loads(json.dumps(stored)) != json.loads(json.dumps(config)):
        changed = sorted(k for k in config if stored.get(k) != json.loads(json.dumps(config[k])))
        raise ValueError(f"{folder} holds a study of {controller!r} made with another {', '.join(changed)} "
                         f"(stored: {', '.join(f'{k}={stored.get(k)!r}' for k in changed)}); a study continues only "
                         f"as it began: choose another --out")
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):     # a killed run's
        study.tell(trial.number, state=TrialState.FAIL)
    distributions = {k: optuna.distributions.FloatDistribution(lo, hi, log=log) for k, (lo, hi, log) in space.items()}

    def spent_by_trials():
        return sum(_trial_steps(t) for t in study.get_trials(deepcopy=False))

    references, ref_spent = {}, 0
    bar = tqdm(total=budget, desc=f"tune {controller} on {env_id.split('/')[-1]}", unit="step", disable=not progress)
    for (scenario, ep_seed), _ in zip(plan.episodes, plan.steps):
        logs = []
        for run in runs:
            log, steps, _ = _reference_log(folder / "references", scenario, ep_seed, run)
            ref_spent += steps
            logs.append(log)
        references[(scenario.name, ep_seed)] = tuple(logs)
    spent = ref_spent + spent_by_trials()
    bar.update(spent)
    ran = 0
    while spent + plan.trial_steps <= budget:
        trial = study.ask(distributions)
        used = [0]

        def count(steps, trial=trial, used=used):
            used[0] += steps
            trial.set_user_attr("steps", used[0])
            bar.update(steps)

        value, parts = evaluate(controller, trial.params, plan, references, caps, on_episode=count)
        trial.set_user_attr("parts", parts)
        study.tell(trial, value)
        spent += used[0]
        ran += 1
        bar.set_postfix(best=f"{study.best_value:.2f} dB")
    bar.close()
    completed = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    good = [t for t in completed if "failed" not in t.user_attrs.get("parts", {})]
    if not good:
        raise RuntimeError(f"no trial of {controller!r} completed within the caps' objective (every one ended "
                           f"early or failed); see {folder}")
    best = max(good, key=lambda t: t.value)
    objective = dict(best.user_attrs["parts"], value=float(best.value))
    first = next((t for t in completed if t.user_attrs.get("defaults")), None)
    if first is not None:
        objective["defaults"] = {"parameters": dict(first.params), "value": float(first.value)}
    steps_used = ref_spent + spent_by_trials()
    if command is None:
        command = (f"wrist-gym tune {controller} --suite {suite if isinstance(suite, str) else the_suite.name} "
                   f"--env {env_id} --budget {budget} --seed {seed} --sampler {sampler}")
    card = {"format": CARD_FORMAT, "controller": controller, "env_id": env_id,
            "parameters": {k: float(v) for k, v in best.params.items()}, "objective": objective,
            "caps": dataclasses.asdict(caps), "budget_steps": budget, "steps_used": int(steps_used),
            "trials": len(study.get_trials(deepcopy=False)), "sampler": sampler, "seed": seed,
            "suite": config["suite"], "seeds": seed_list, "wrist_gym_version": wrist_gym.__version__,
            "command": command}
    card = check_card(json.loads(json.dumps(card)), "the new tuning card", controller, env_id,
                      controllers.tunable(controller))
    path = folder / card_name(controller, env_id)
    path.write_text(json.dumps(card, indent=2) + "\n")
    return TuningResult(controller, env_id, card["parameters"], objective, budget, int(steps_used), card["trials"],
                        card, path)
