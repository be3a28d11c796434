"""The benchmark runner behind ``wrist-gym bench``: episodes in parallel, results appended as they finish.

Output folder:
* ``results.jsonl``: one JSON line per finished episode (appended, flushed and fsync'd), keyed by
  (suite@version, scenario, controller, seed). A rerun with the same folder skips the keys already there, so a
  killed run resumes without repeating or losing episodes. The file is only ever appended to, by one bench
  at a time (a lock on the folder); bad lines go to ``results.quarantine.jsonl`` (see :mod:`.store`).
* ``trajectories/<key>.npz``: the logged episode (angles, reference, actions, tremor) for the plots.
* ``summary.md``: mean ± sd over seeds per scenario and controller, with the tremor-power reduction against
  the no-control run of the same scenario and seed; also printed.
* ``psd_<scenario>.png`` (wrist-angle PSD per controller, tremor band shaded) and ``traces.png``.
Results do not depend on ``--jobs`` (every episode is seeded); only the timing columns do.
"""
from __future__ import annotations

import pathlib
import time

import numpy as np

from . import store as results_store
from .metrics import episode_metrics, psd, suppress_metrics, tremor_band
from .suites import INTENT, NO_DEVICE, get_suite

TIMING_FIELDS = ("compute_mean_s", "compute_median_s", "compute_p99_s", "realtime_factor", "wall_s")


def episode_key(suite, scenario, controller, seed):
    return f"{suite.name}@v{suite.version}|{scenario.name}|{controller}|{seed}"


def _safe_name(key):
    return key.replace("|", "__").replace("/", "_").replace(":", "-").replace("@", "_").replace("+", "_")


def _recording_path(out, key):
    return pathlib.Path(out) / "recordings" / f"{_safe_name(key)}.rrd"


def run_episode_safely(task):
    """run_episode, or {"key", "error"} if it raised: one broken episode does not stop the others."""
    try:
        return run_episode(task)
    except Exception as error:                      # reported at the end; not written, so a rerun retries it
        suite, scenario, name, seed = task[:4]
        return {"key": episode_key(suite, scenario, name, seed), "error": f"{type(error).__name__}: {error}"}


def run_episode(task):
    """Run one (scenario, controller, seed); returns its JSON record. Runs in a worker process."""
    import gymnasium

    import wrist_gym  # noqa: F401  (registers the environments)
    from wrist_gym import controllers

    from wrist_gym.tasks import device_info

    suite, scenario, controller_name, seed, out, record = task
    env_id, env_kwargs, runs = scenario.run_spec(controller_name)
    suppress = scenario.task == "suppress"
    env = gymnasium.make(env_id, **env_kwargs)
    if record:
        from wrist_gym.recorder import RerunRecorder
        path = _recording_path(out, episode_key(suite, scenario, controller_name, seed))
        env = RerunRecorder(env, path, properties={"suite": suite.name, "scenario": scenario.name,
                                                   "controller": controller_name, "seed": seed})
    ctrl = controllers.make(runs, env, **(scenario.controller_kwargs(runs) if runs != "none" else {}))
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    fields = ("angles", "reference", "action", "applied", "tremor", "limit_violation")
    if suppress:
        fields += ("velocities", "wrist_torque", "muscle")
    rows = {k: [] for k in fields}
    start = time.perf_counter()
    terminated = truncated = False
    while not (terminated or truncated):
        # in suppress, a controller gets only what a worn device knows (no intent, no tremor)
        action = ctrl.act(obs, device_info(info) if suppress else info)
        obs, reward, terminated, truncated, info = env.step(action)
        rows["angles"].append(info["angles"]), rows["reference"].append(info["reference"])
        rows["action"].append(action), rows["applied"].append(info["applied_torque"])
        rows["tremor"].append(info["tremor_torque"]), rows["limit_violation"].append(info["limit_violation"])
        if suppress:
            rows["velocities"].append(info["velocities"]), rows["muscle"].append(info["muscle_torque"])
            rows["wrist_torque"].append(info["device_torque"])
    wall = time.perf_counter() - start
    env.close()
    log = {k: np.asarray(v, float) for k, v in rows.items()}
    fs = 1.0 / env.unwrapped.control_dt
    key = episode_key(suite, scenario, controller_name, seed)
    folder = pathlib.Path(out) / "trajectories"
    folder.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(folder / f"{_safe_name(key)}.npz", fs=fs, **log)
    stats = ctrl.stats()
    metrics = episode_metrics(log, fs, scenario.tremor)
    if suppress:
        def baseline(name):
            if name == controller_name:
                return None
            path = folder / f"{_safe_name(episode_key(suite, scenario, name, seed))}.npz"
            return dict(np.load(path)) if path.exists() else None
        metrics.update(suppress_metrics(log, fs, scenario.tremor, baseline(NO_DEVICE), baseline(INTENT)))
    return {"key": key, "suite": suite.name, "suite_version": suite.version, "scenario": scenario.name,
            "env_id": env_id, "tremor": scenario.tremor, "reference": scenario.reference, "task": scenario.task,
            "controller": controller_name, "seed": seed, "steps": len(log["angles"]),
            "terminated": bool(terminated), "unstable": bool(info.get("unstable", False)),
            **metrics,
            "compute_mean_s": stats.get("mean_s", 0.0), "compute_median_s": stats.get("median_s", 0.0),
            "compute_p99_s": stats.get("p99_s", 0.0),
            "realtime_factor": len(log["angles"]) / fs / wall, "wall_s": wall}


def read_results(path):
    """The valid records of a results.jsonl, one per key (the first), in file order. Torn, corrupted or
    foreign lines are skipped here; a bench run also copies them to the quarantine file and reports them."""
    return results_store.read_records(path)


def run_suite(suite_name="default", controllers=None, seeds=None, jobs=1, out="out/bench", record=False,
              progress=True):
    """Run (or resume) a suite; returns the summary markdown. Holds the lock on ``out`` while it runs."""
    if seeds is not None and not (isinstance(seeds, int) and seeds >= 1):
        raise ValueError(f"seeds must be an integer >= 1, got {seeds!r}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    duplicated = sorted({n for n in (controllers or ()) if list(controllers).count(n) > 1})
    if duplicated:
        raise ValueError(f"controller(s) given more than once: {', '.join(duplicated)}")
    get_suite(suite_name)                                   # an unknown suite fails before the folder is locked
    with results_store.ResultsStore(out) as store:
        return _run_suite(store, suite_name, controllers, seeds, jobs, out, record, progress)


def _run_suite(store, suite_name, controllers, seeds, jobs, out, record, progress):
    from tqdm import tqdm

    from wrist_gym.controllers import CONTROLLERS, POLICY_ALGOS, available_policies, controller_tasks
    from wrist_gym.rl import has_shipped_policy
    suite = get_suite(suite_name)
    policies = available_policies() if suite.task == "assist" else ()
    names = tuple(controllers or (suite.controllers + policies))
    valid = CONTROLLERS + available_policies()
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"unknown controller(s) {unknown}; valid controllers: {', '.join(valid)}")
    wrong = [n for n in names if suite.task not in controller_tasks(n)]
    if wrong:
        fitting = [n for n in CONTROLLERS if suite.task in controller_tasks(n)]
        raise ValueError(f"controller(s) {wrong} do not support the {suite.task!r} task of suite {suite.name!r}; "
                         f"valid: {', '.join(fitting)}")
    # the reference runs every metric needs come first (suppress: no device, and the intent alone)
    names = tuple(b for b in suite.baselines if b not in names) + names
    seeds = int(seeds or suite.seeds)
    out = pathlib.Path(out)
    results = store.path
    for message in store.report.messages(results, store.quarantine_path):
        print(f"wrist-gym bench: {message}")
    done = set(store.report.records)

    def runnable(scenario, name):          # a learned policy runs only on the env it was trained for
        return name not in POLICY_ALGOS or has_shipped_policy(name, scenario.env_id)

    def wanted(key):                       # not stored yet, or stored but its recording is missing
        return key not in done or (record and not _recording_path(out, key).exists())

    def todo(group):
        return [(suite, scenario, name, seed, str(out), record)
                for scenario in suite.scenarios for name in names for seed in range(seeds)
                if (name in suite.baselines) == group and runnable(scenario, name)
                and wanted(episode_key(suite, scenario, name, seed))]

    # the baselines first: the suppress metrics of every other episode are measured against them
    phases = [todo(True), todo(False)] if suite.task == "suppress" else [todo(True) + todo(False)]
    every = [task for tasks in phases for task in tasks]
    rerecord = sum(episode_key(*task[:4]) in done for task in every)
    if rerecord:
        print(f"wrist-gym bench: {rerecord} episode(s) already in {results} run again only for their "
              f"recordings (their stored records are kept)")
    elif record and not every:
        print(f"wrist-gym bench: every episode and its recording is already in {out}; nothing to run")
    bar = tqdm(total=len(every), desc=f"{suite.name}: episodes", disable=not progress)
    failures = []

    def finish(record_):
        if "error" in record_:
            failures.append(record_)
        else:
            store.append(record_)          # refuses (returns False) a key already stored
        bar.update()

    for tasks in phases:
        if jobs <= 1:
            for task in tasks:
                finish(run_episode_safely(task))
        else:
            keys = [episode_key(*task[:4]) for task in tasks]
            for record_ in results_store.run_parallel(run_episode_safely, tasks, keys, jobs):
                finish(record_)
    bar.close()
    summary = summarize(store.records, suite, names, seeds)
    (out / "summary.md").write_text(summary)
    plot(out, suite, names)
    print(summary)
    print(f"results: {results.resolve()}\nsummary: {(out / 'summary.md').resolve()}")
    if failures:
        for failure in failures:
            print(f"FAILED {failure['key']}: {failure['error']}")
        raise RuntimeError(f"{len(failures)} episode(s) failed (not written; a rerun retries them)")
    return summary


def _fmt(values, digits=2):
    values = np.asarray([v for v in values if v is not None], float)
    if values.size == 0:
        return "n/a"
    return f"{values.mean():.{digits}f} ± {values.std():.{digits}f}" if len(values) > 1 else f"{values.mean():.{digits}f}"


def summarize_suppress(records, suite, names, seeds) -> str:
    """The suppress table: reduction against the same person without the device, and the cost to the person."""
    mine = [r for r in records if r["suite"] == suite.name and r["suite_version"] == suite.version
            and r["controller"] in names and r["seed"] < seeds]
    base = {(r["scenario"], r["seed"]): r["tremor_band_power"] for r in mine if r["controller"] == NO_DEVICE}
    lines = [f"## Benchmark `{suite.name}` v{suite.version} ({seeds} seed{'s' * (seeds > 1)}; mean ± sd)", "",
             "| scenario | controller | tremor power reduction (dB) | reduction (%) | voluntary distortion (deg) | "
             "lag (ms) | velocity error (deg/s) | resistance (N·m) | extra muscle effort (N·m) | ended early | "
             "compute median / p99 (ms) |", "|" + "---|" * 11]
    for scenario in suite.scenarios:
        for name in names:
            if name == INTENT:
                continue
            rows = [r for r in mine if r["scenario"] == scenario.name and r["controller"] == name]
            if not rows:
                continue
            ratio = [r["tremor_band_power"] / base[(r["scenario"], r["seed"])] for r in rows
                     if scenario.tremor != "none" and not r["terminated"] and not r.get("unstable", False)
                     and base.get((r["scenario"], r["seed"]), 0) > 0 and r["tremor_band_power"] > 0]
            db = _fmt([-10 * np.log10(x) for x in ratio], 1) if ratio else "n/a"
            pct = _fmt([100 * (1 - x) for x in ratio], 1) if ratio else "n/a"
            early = sum(r["terminated"] or r.get("unstable", False) for r in rows)
            timing = (f"{np.mean([r.get('compute_median_s', r['compute_mean_s']) for r in rows]) * 1e3:.3f} / "
                      f"{np.mean([r['compute_p99_s'] for r in rows]) * 1e3:.3f}")
            lines.append(
                f"| {scenario.name} | {name} | {db} | {pct} | {_fmt([r['distortion_rmse_deg'] for r in rows])} | "
                f"{_fmt([r['distortion_lag_ms'] for r in rows], 0)} | {_fmt([r['velocity_error_dps'] for r in rows])} | "
                f"{_fmt([r['resistance_nm'] for r in rows], 3)} | {_fmt([r['extra_effort_nm'] for r in rows], 3)} | "
                f"{early}/{len(rows)} | {timing} |")
    return "\n".join(lines) + "\n"


def summarize(records, suite, names, seeds) -> str:
    """Markdown table: mean ± sd over seeds per scenario and controller.

    The reduction is n/a without tremor (nothing to reduce) and for episodes that ended early (terminated
    out of the ROM or diverged: their spectrum is not comparable); "ended early" counts those."""
    if suite.task == "suppress":
        return summarize_suppress(records, suite, names, seeds)
    mine = [r for r in records if r["suite"] == suite.name and r["suite_version"] == suite.version
            and r["controller"] in names and r["seed"] < seeds]
    none = {(r["scenario"], r["seed"]): r["tremor_band_power"] for r in mine if r["controller"] == "none"}
    lines = [f"## Benchmark `{suite.name}` v{suite.version} ({seeds} seed{'s' * (seeds > 1)}; mean ± sd)", "",
             "| scenario | controller | tremor power reduction (dB) | reduction (%) | voluntary RMSE (deg) | "
             "max error (deg) | control RMS (N·m) | control TV (N·m) | input viol. | state viol. (%) | "
             "ended early | compute mean / p99 (ms) | real-time factor |",
             "|" + "---|" * 13]

    def fmt(values, digits=2):
        values = np.asarray(values, float)
        return f"{values.mean():.{digits}f} ± {values.std():.{digits}f}" if len(values) > 1 else f"{values.mean():.{digits}f}"

    for scenario in suite.scenarios:
        for name in names:
            rows = [r for r in mine if r["scenario"] == scenario.name and r["controller"] == name]
            if not rows:
                continue
            # a reduction needs tremor, a baseline, and a full episode (one that ended early has no spectrum)
            ratio = [r["tremor_band_power"] / none[(r["scenario"], r["seed"])] for r in rows
                     if scenario.tremor != "none" and not r["terminated"]
                     and none.get((r["scenario"], r["seed"]), 0) > 0 and r["tremor_band_power"] > 0]
            db = fmt([-10 * np.log10(x) for x in ratio], 1) if ratio else "n/a"
            pct = fmt([100 * (1 - x) for x in ratio], 1) if ratio else "n/a"
            early = sum(r["terminated"] or r.get("unstable", False) for r in rows)
            lines.append(
                f"| {scenario.name} | {name} | {db} | {pct} | {fmt([r['tracking_rmse_deg'] for r in rows])} | "
                f"{fmt([r['tracking_max_deg'] for r in rows])} | {fmt([r['control_rms'] for r in rows])} | "
                f"{fmt([r['control_total_variation'] for r in rows], 1)} | "
                f"{fmt([r['input_violations'] for r in rows], 0)} | "
                f"{fmt([100 * r['state_violation_fraction'] for r in rows], 1)} | {early}/{len(rows)} | "
                f"{np.mean([r['compute_mean_s'] for r in rows]) * 1e3:.3f} / {np.mean([r['compute_p99_s'] for r in rows]) * 1e3:.3f} | "
                f"{np.mean([r['realtime_factor'] for r in rows]):.1f} |")
    return "\n".join(lines) + "\n"


def plot(out, suite, names):
    """PSD per controller for each hold scenario (tremor band shaded) and traces of one episode (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out)

    def load(scenario, name, seed=0):
        path = out / "trajectories" / f"{_safe_name(episode_key(suite, scenario, name, seed))}.npz"
        return np.load(path) if path.exists() else None

    for scenario in suite.scenarios:
        if scenario.tremor == "none":
            continue
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
        band = tremor_band(scenario.tremor)
        for name in names:
            log = load(scenario, name)
            if log is None:
                continue
            skip = min(int(log["fs"]), len(log["angles"]) // 2)          # as the metrics do
            f, p = psd(log["angles"][skip:], float(log["fs"]))
            for axis, ax in enumerate(axes):
                ax.semilogy(f, p[:, axis], label=name)
        top = max(line.get_ydata().max() for ax in axes for line in ax.get_lines())
        for axis, ax in enumerate(axes):
            ax.set_ylim(top * 1e-9, top * 10)           # 90 dB of range: below it is numerical floor
            ax.axvspan(*band, color="orange", alpha=0.15, label="tremor band" if axis == 0 else None)
            ax.set_xlim(0, 20)
            ax.set_xlabel("frequency [Hz]")
            ax.set_title(("FE q1", "RUD q2")[axis])
        axes[0].set_ylabel("PSD of the wrist angle [rad²/Hz]")
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{scenario.name} (seed 0)")
        fig.tight_layout()
        fig.savefig(out / f"psd_{_safe_name(scenario.name)}.png", dpi=110)
        plt.close(fig)
    scenario = suite.scenarios[0]
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for name in names:
        log = load(scenario, name)
        if log is None:
            continue
        t = np.arange(len(log["angles"])) / float(log["fs"])
        for axis, ax in enumerate(axes):
            ax.plot(t, np.degrees(log["angles"][:, axis]), label=name, lw=0.8)
    log = load(scenario, names[0])
    if log is not None:
        t = np.arange(len(log["reference"])) / float(log["fs"])
        for axis, ax in enumerate(axes):
            ax.plot(t, np.degrees(log["reference"][:, axis]), "k--", lw=1, label="reference")
    axes[0].set_ylabel("FE q1 [deg]")
    axes[1].set_ylabel("RUD q2 [deg]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=4)
    fig.suptitle(f"{scenario.name} (seed 0)")
    fig.tight_layout()
    fig.savefig(out / "traces.png", dpi=110)
    plt.close(fig)
