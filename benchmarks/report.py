"""Summary, tables and figures of a results folder, from the results alone (``wrist-gym report OUT``).

Everything here reads only the stored records (``results.jsonl``) and the trajectories beside them
(``trajectories/<key>.npz``), so a bench and a later ``wrist-gym report`` write the same ``summary.md``.

* :func:`summary_markdown`: per suite (name, version, content hash) a table per scenario and controller,
  mean ± sample sd over seeds (over patients and seeds for a sampled population, plus its percentiles);
* :func:`write_tables`: ``results.parquet`` and ``results.csv``, one row per episode with every field of its
  record, the scenario's grid parameters as ``param.<name>`` columns and lists as JSON text;
* :func:`make_figures`: ``bars.png`` (each metric per scenario, 95 % confidence intervals over seeds from the
  sample sd and Student's t), ``tradeoff.png`` (tremor reduction against the cost to voluntary motion, the
  Pareto front drawn), ``psd_<scenario>.png`` (the Welch PSD of exactly the signal the tremor metric uses,
  :func:`.metrics.tremor_signal`, seeds averaged, band shaded) and ``traces_<scenario>.png`` (the deviation from
  the intended motion of every controller, at the tremor's scale, the no-control run in its own panel).
  One colour per controller in every figure (Okabe-Ito, then Paul Tol's colour-blind-safe colours).
"""
from __future__ import annotations

import csv
import json
import math
import os
import pathlib
import zlib
from typing import TYPE_CHECKING

import numpy as np

import wrist_gym
from wrist_gym import controllers as registry
from wrist_gym.controllers import CONTROLLERS, POLICY_ALGOS
from wrist_gym.controllers.tuned import TuningCardError, read_card, shipped_cards
from wrist_gym.rl.shipped import find_for, shipped_policies

from .suites import INTENT, NO_DEVICE
from .metrics import SUITE_CAPS, capped_reduction_db, paired_difference, psd, sample_sd, t_interval, tremor_signal
from .metrics import tremor_band
from . import store
from wrist_gym import __version__
from .suites import get_suite, shipped_suite_path

if TYPE_CHECKING:
    from collections.abc import Iterable
    from typing import Any

# --- controllers: order and colours ----------------------------------------------------------------------
#: the reference runs, then the controller registry's names in its order
CANONICAL = (NO_DEVICE, INTENT) + CONTROLLERS + POLICY_ALGOS
COLOURS = {
    "no-device": "#000000", "intent": "#000000", "none": "#7F7F7F",
    "pd": "#0072B2", "computed-torque": "#E69F00", "mpc": "#009E73", "mpc-bmflc": "#D55E00",
    "pd-bmflc": "#56B4E9", "smc": "#CC79A7", "sac": "#882255", "ars": "#661100",
    "damping": "#332288", "bmflc": "#44AA99", "pd-lowpass": "#999933", "ppo": "#DDCC77",
    "wflc": "#EE7733", "wflc-kf": "#EE3377", "bmflc-kf": "#009988", "ehwflc-kf": "#0077BB",
    "band-impedance": "#33BBEE",
}
#: for controllers of your own: the rest of Paul Tol's colour-blind-safe "muted" and "bright" schemes
EXTRA_COLOURS = ("#CC6677", "#117733", "#88CCEE", "#AA4499", "#EE6677", "#228833", "#4477AA", "#AA3377")
STYLES = {"computed-torque": "--", "mpc-bmflc": "--", "pd-bmflc": "-.", "smc": ":", "bmflc": "--",
          "pd-lowpass": "-.", "intent": ":", "none": "-", "no-device": "-", "wflc-kf": "--", "bmflc-kf": "--",
          "ehwflc-kf": "-.", "band-impedance": ":"}


def colour(name: str) -> str:
    """The controller's colour, the same in every figure (a stable hash for names not listed).

    :param name: a controller name
    :returns: a matplotlib colour
    """
    return COLOURS.get(name) or EXTRA_COLOURS[zlib.crc32(name.encode()) % len(EXTRA_COLOURS)]


def linestyle(name: str) -> str:
    """The controller's line style, the same in every figure (a stable hash for names not listed).

    :param name: a controller name
    :returns: a matplotlib line style
    """
    return STYLES.get(name, "-" if name in COLOURS else ("--", "-.", ":")[zlib.crc32(name.encode()) % 3])


def controller_order(names: Iterable[str]) -> list:
    """Reference runs first, then the shipped controllers in their usual order, then the others by name.

    :param names: controller names (repeats allowed)
    :returns: the names, each once, in that order
    """
    names = list(dict.fromkeys(names))
    known = [n for n in CANONICAL if n in names]
    return known + sorted(n for n in names if n not in CANONICAL)


# --- scenarios in words -------------------------------------------------------------------------------------
REFERENCE_WORDS = {"hold": "holding still", "quasiperiodic": "slow voluntary motion", "eq33": "fast tracking (Eq. 33)",
                   "reach": "point-to-point reaches"}
TREMOR_WORDS = {"parkinsonian": "multisine Parkinsonian tremor", "essential": "multisine essential tremor",
                "none": "no tremor", "jbme": "J. Biomech. Eng. tremor", "recorded": "recorded tremor",
                "oscillator": "limit-cycle (oscillator) tremor",
                "narrowband-parkinsonian": "narrow-band Parkinsonian tremor",
                "narrowband-essential": "narrow-band essential tremor"}
PARAM_WORDS = {"hand_mass": ("hand mass", "kg"), "hand_inertia": ("hand inertia", "kg·m²"),
               "tremor_rms": ("tremor RMS", "N·m"), "tremor_hz": ("tremor", "Hz"),
               "stiffness_scale": ("stiffness ×", ""), "damping_scale": ("damping ×", "")}


def hardware(env_id: str) -> str:
    """What an env puts on the wrist: ``"TAWE exoskeleton"`` (the TAWE ids) or ``"bare wrist"`` (torques applied
    at the wrist itself). Whether that device is ideal or realistic is the scenario's setting, not the env's:
    :func:`conditions` says it.

    :param env_id: a registered id, with or without the ``WristGym/`` namespace
    :returns: the words
    """
    return "TAWE exoskeleton" if env_id.rpartition("/")[2].startswith("TAWE") else "bare wrist"


def _hardware_of(record):
    """The scenario's hardware (a suppress reference run itself runs on the bare wrist, whatever its scenario)."""
    return hardware(record.get("scenario_group", record["scenario"]).split(":")[0])


def describe(record: dict[str, Any], population: bool = False) -> str:
    """A scenario in words: 'bare wrist: holding still, narrow-band Parkinsonian tremor (hand mass 0.8 kg)'.

    :param record: one episode's record (its scenario's env, reference, tremor and grid parameters are read)
    :param population: whether the words stand for a sampled population's every patient
    :returns: the words
    """
    env = record.get("scenario_group", record["scenario"]).split(":")[0]
    text = (f"{hardware(env)}: {REFERENCE_WORDS.get(record.get('reference'), record.get('reference'))}, "
            f"{TREMOR_WORDS.get(record.get('tremor'), record.get('tremor'))}")
    if population:
        return text + " (population)"
    if record.get("grid") == "sample":
        return text + f" (patient {record['scenario'].rsplit('#p', 1)[-1]})"
    params = record.get("params") or {}
    if params:
        words = []
        for name, value in params.items():
            label, unit = PARAM_WORDS.get(name, (name, ""))
            shown = f"{value:.3g}" if isinstance(value, float) else str(value)
            words.append(f"{label} {shown}{' ' + unit if unit else ''}")
        text += " (" + ", ".join(words) + ")"
    return text


# --- per-episode values -------------------------------------------------------------------------------------
def _ended_early(r):
    return bool(r["terminated"] or r.get("unstable", False))


def _groups(records):
    """(suite, version, hash) -> records, in order of first appearance."""
    out = {}
    for r in records:
        out.setdefault((r["suite"], r["suite_version"], r.get("suite_hash")), []).append(r)
    return out


def _task(records):
    return "suppress" if any(r.get("task") == "suppress" for r in records) else "assist"


def _baseline_name(task):
    return NO_DEVICE if task == "suppress" else "none"


def _reduction_ratio(r, base, task):
    """P / P_reference of one episode, or None (no tremor, ended early, no reference)."""
    b = base.get((r["scenario"], r["seed"]))
    if r.get("tremor") == "none" or not b or r["tremor_band_power"] <= 0:
        return None
    if r["terminated"] or (task == "suppress" and r.get("unstable", False)):
        return None
    return r["tremor_band_power"] / b


def with_reduction(records: list[dict[str, Any]]) -> list:
    """The records with ``reduction_db`` and ``reduction_pct`` (against the reference run of the same scenario
    and seed: no device in suppress, no control in assist); None where undefined.

    :param records: the episodes' records
    :returns: new records, the two fields added
    """
    out = []
    for key, group in _groups(records).items():
        task = _task(group)
        base = {(r["scenario"], r["seed"]): r["tremor_band_power"] for r in group
                if r["controller"] == _baseline_name(task)}
        for r in group:
            ratio = _reduction_ratio(r, base, task)
            out.append(dict(r, reduction_db=None if ratio is None else -10 * math.log10(ratio),
                            reduction_pct=None if ratio is None else 100 * (1 - ratio)))
    return out


def _scenario_rows(group):
    """[(row label, population?, [scenario names])] in suite order: one row per scenario, one per sampled group."""
    index = {}
    for position, r in enumerate(group):
        index.setdefault(r["scenario"], (r.get("scenario_index", 10**9), position, r))
    ordered = [index[name][2] for name in sorted(index, key=lambda n: index[n][:2])]
    rows, seen = [], {}
    for r in ordered:
        if r.get("grid") == "sample":
            label = r.get("scenario_group", r["scenario"])
            if label not in seen:
                seen[label] = (label, True, [])
                rows.append(seen[label])
            seen[label][2].append(r["scenario"])
        else:
            rows.append((r["scenario"], False, [r["scenario"]]))
    return rows


# --- the summary --------------------------------------------------------------------------------------------
def _fmt(values, digits=2):
    values = np.asarray([v for v in values if v is not None], float)
    if values.size == 0:
        return "n/a"
    if values.size == 1:
        return f"{values.mean():.{digits}f}"
    return f"{values.mean():.{digits}f} ± {sample_sd(values):.{digits}f}"


SUPPRESS_COLUMNS = ("tremor power reduction (dB)", "reduction (%)", "voluntary distortion (deg)", "lag (ms)",
                    "velocity error (deg/s)", "resistance (N·m)", "extra muscle effort (N·m)", "ended early",
                    "compute median / p99 / max (ms)")
ASSIST_COLUMNS = ("tremor power reduction (dB)", "reduction (%)", "voluntary RMSE (deg)", "max error (deg)",
                  "control RMS (N·m)", "control TV (N·m)", "input viol.", "state viol. (%)", "ended early",
                  "compute mean / p99 / max (ms)", "real-time factor")


def _cells(rows, task):
    db = _fmt([r["reduction_db"] for r in rows], 1)
    pct = _fmt([r["reduction_pct"] for r in rows], 1)
    early = f"{sum(_ended_early(r) for r in rows)}/{len(rows)}"
    if task == "suppress":
        timing = (f"{np.mean([r.get('compute_median_s', r['compute_mean_s']) for r in rows]) * 1e3:.3f} / "
                  f"{np.mean([r['compute_p99_s'] for r in rows]) * 1e3:.3f} / {_worst(rows)}")
        return [db, pct, _fmt([r.get("distortion_rmse_deg") for r in rows]),
                _fmt([r.get("distortion_lag_ms") for r in rows], 0), _fmt([r.get("velocity_error_dps") for r in rows]),
                _fmt([r.get("resistance_nm") for r in rows], 3), _fmt([r.get("extra_effort_nm") for r in rows], 3),
                early, timing]
    return [db, pct, _fmt([r["tracking_rmse_deg"] for r in rows]), _fmt([r["tracking_max_deg"] for r in rows]),
            _fmt([r["control_rms"] for r in rows]), _fmt([r["control_total_variation"] for r in rows], 1),
            _fmt([r["input_violations"] for r in rows], 0),
            _fmt([100 * r["state_violation_fraction"] for r in rows], 1), early,
            f"{np.mean([r['compute_mean_s'] for r in rows]) * 1e3:.3f} / "
            f"{np.mean([r['compute_p99_s'] for r in rows]) * 1e3:.3f} / {_worst(rows)}",
            f"{np.mean([r['realtime_factor'] for r in rows]):.1f}"]


def _worst(rows):
    """The worst step's compute time (ms) over these episodes (``compute_max_s``; n/a for older records)."""
    worst = [r["compute_max_s"] for r in rows if isinstance(r.get("compute_max_s"), (int, float))]
    return f"{max(worst) * 1e3:.3f}" if worst else "n/a"


def summary_markdown(records: list[dict[str, Any]], heading: str = "##") -> str:
    """The summary tables of these records, one per suite (name, version, content hash); mean ± sample sd.

    The reduction is n/a without tremor (nothing to reduce) and for episodes that ended early (terminated out
    of the ROM, or diverged in suppress: their spectrum is not comparable); "ended early" counts those.
    Scenarios are in their suite's order (each record carries its scenario's index).

    :param records: the episodes' records
    :param heading: the markdown heading of each suite's table (``"##"``; ``"###"`` inside a page)
    :returns: the markdown
    """
    if not records:
        return "No results.\n"
    parts = []
    for (suite, version, content), group in _groups(with_reduction(records)).items():
        task = _task(group)
        seeds = len({r["seed"] for r in group})
        names = controller_order(r["controller"] for r in group)
        columns = SUPPRESS_COLUMNS if task == "suppress" else ASSIST_COLUMNS
        lines = [f"{heading} Benchmark `{suite}` v{version} ({seeds} seed{'s' * (seeds > 1)}; mean ± sample sd"
                 f"{f'; suite file {content}' if content else ''})", "",
                 "| scenario | controller | " + " | ".join(columns) + " |", "|" + "---|" * (len(columns) + 2)]
        populations = []
        for label, population, scenarios in _scenario_rows(group):
            for name in names:
                if name == INTENT:
                    continue
                rows = [r for r in group if r["scenario"] in scenarios and r["controller"] == name]
                if not rows:
                    continue
                shown = f"{label} ({len(scenarios)} patients)" if population else label
                lines.append(f"| {shown} | {name} | " + " | ".join(_cells(rows, task)) + " |")
                if population:
                    populations.append((label, name, rows))
        if populations:
            lines += ["", "Population: mean ± sd over patients (and seeds); reduction percentiles over patients:", "",
                      "| scenario | controller | patients | reduction p10 / median / p90 (dB) | "
                      "worst patient (dB) | ended early |", "|---|---|---|---|---|---|"]
            for label, name, rows in populations:
                db = [r["reduction_db"] for r in rows if r["reduction_db"] is not None]
                if name == _baseline_name(task) or not db:
                    continue
                p10, p50, p90 = np.percentile(db, [10, 50, 90])
                lines.append(f"| {label} | {name} | {len({r['scenario'] for r in rows})} | {p10:.1f} / {p50:.1f} / "
                             f"{p90:.1f} | {min(db):.1f} | {sum(_ended_early(r) for r in rows)}/{len(rows)} |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


# --- tables -------------------------------------------------------------------------------------------------
def _cell(value):
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def flat_rows(records: list[dict[str, Any]]) -> list:
    """One flat row per record: its fields, ``param.<name>`` per grid parameter, lists/dicts as JSON text;
    every row has every column (None where a record lacks it).

    :param records: the episodes' records
    :returns: the rows, as dicts
    """
    rows = []
    for r in records:
        row = {k: _cell(v) for k, v in r.items() if k != "params"}
        for name, value in (r.get("params") or {}).items():
            row[f"param.{name}"] = _cell(value)
        rows.append(row)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    return [{c: row.get(c) for c in columns} for row in rows]


def _replace(path, write):
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_tables(out: str | os.PathLike[str], records: list[dict[str, Any]]) -> None:
    """``results.parquet`` (pyarrow) and ``results.csv`` of the records (written whole, then renamed in place).

    :param out: the folder to write them in
    :param records: the episodes' records
    """
    out = pathlib.Path(out)
    rows = flat_rows(records)
    columns = list(rows[0]) if rows else []

    def write_csv(path):
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(columns)
            for row in rows:
                writer.writerow(["" if row[c] is None else repr(row[c]) if isinstance(row[c], float) else row[c]
                                 for c in columns])

    _replace(out / "results.csv", write_csv)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:                               # pyarrow is a dependency; a CSV is still written
        return
    _replace(out / "results.parquet", lambda path: pq.write_table(pa.Table.from_pylist(rows), path))


def read_csv(path: str | os.PathLike[str]) -> list:
    """The rows of a results.csv with their types back (numbers, booleans, None for empty cells).

    :param path: a ``results.csv`` written by :func:`write_tables`
    :returns: the rows, as dicts
    """
    def parse(text):
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    with open(path, newline="") as handle:
        return [{k: parse(v) for k, v in row.items()} for row in csv.DictReader(handle)]


# --- figures ------------------------------------------------------------------------------------------------
SUPPRESS_METRICS = (("reduction_db", "Tremor power reduction (dB)"),
                    ("distortion_rmse_deg", "Voluntary distortion (deg)"),
                    ("velocity_error_dps", "Voluntary velocity error (deg/s)"),
                    ("resistance_nm", "Resistance to voluntary motion (N·m)"),
                    ("extra_effort_nm", "Extra muscle effort (N·m)"))
ASSIST_METRICS = (("reduction_db", "Tremor power reduction (dB)"), ("tracking_rmse_deg", "Voluntary tracking error (deg)"),
                  ("control_rms", "Control torque RMS (N·m)"), ("compute_mean_s", "Compute time per step (ms)"))
MAX_FIGURE_SCENARIOS = 12           # PSD and trace figures: at most this many scenarios (2 patients of a population)


def ci95(values: np.ndarray) -> tuple[float, float]:
    """Mean and 95 % confidence half-width (Student's t, sample sd) of the finite values; None is skipped.

    :param values: the samples
    :returns: (mean, half-width): the half-width 0 for one value, (nan, 0) for none (:func:`.metrics.t_interval`)
    """
    return t_interval(values)


def _safe_name(key):
    return key.replace("|", "__").replace("/", "_").replace(":", "-").replace("@", "_").replace("+", "_")


def _wrap(text, width=28):
    import textwrap
    return "\n".join(textwrap.wrap(text, width))


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "figure.titlesize": 11, "axes.spines.top": False,
                         "axes.spines.right": False, "svg.hashsalt": "wrist-gym", "svg.fonttype": "none"})
    return plt


def _save(fig, path):
    """Save a figure so that the same data give the same bytes: no date, fixed SVG ids, text kept as text."""
    import matplotlib
    fmt = pathlib.Path(path).suffix[1:]
    metadata = ({"Date": None, "Creator": f"wrist-gym report (matplotlib {matplotlib.__version__})"} if fmt == "svg"
                else {"Software": None} if fmt == "png" else None)
    fig.savefig(path, dpi=130, bbox_inches="tight", metadata=metadata)


def make_figures(out: str | os.PathLike[str], records: list[dict[str, Any]],
                 prefix: str | None = None) -> list[pathlib.Path]:
    """Every figure of the records (see the module docstring), into ``out``.

    :param out: the folder to write them in
    :param records: the episodes' records
    :param prefix: the start of every file name (default: ``"<suite>_"`` where the records hold several suites,
        else none)
    :returns: the paths written
    """
    out = pathlib.Path(out)
    written = []
    groups = _groups(with_reduction(records))
    for (suite, version, content), group in groups.items():
        head = prefix if prefix is not None else (f"{suite}_" if len(groups) > 1 else "")
        written += _bars(out, group, head)
        written += _tradeoff(out, group, head)
        written += _spectra_and_traces(out, group, head)
    return written


def _legend(fig, names, extra=(), patches=False):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    handles = [Patch(color=colour(n)) if patches else Line2D([], [], color=colour(n), ls=linestyle(n), lw=2)
               for n in names] + [h for h, _ in extra]
    fig.legend(handles, list(names) + [label for _, label in extra], loc="center left", bbox_to_anchor=(1.0, 0.5),
               frameon=False, title="controller")


def _per_episode(group):
    task = _task(group)
    value = {"compute_mean_s": lambda r: 1e3 * r["compute_mean_s"]}
    return task, lambda r, key: value[key](r) if key in value else r.get(key)


def _bars(out, group, head, fmt="png"):
    plt = _plt()
    task, get = _per_episode(group)
    metrics = SUPPRESS_METRICS if task == "suppress" else ASSIST_METRICS
    rows = _scenario_rows(group)
    names = [n for n in controller_order(r["controller"] for r in group) if n != INTENT]
    seeds = len({r["seed"] for r in group})
    width = 0.8 / max(len(names), 1)
    fig, axes = plt.subplots(len(metrics), 1, figsize=(max(6.5, 1.0 + 0.75 * len(rows) * max(len(names), 3) / 4),
                                                       2.1 * len(metrics) + 1.2), sharex=True, squeeze=False)
    for ax, (key, label) in zip(axes[:, 0], metrics):
        for j, name in enumerate(names):
            if key == "reduction_db" and name == _baseline_name(task):
                continue                                        # zero by definition
            for i, (row, population, scenarios) in enumerate(rows):
                values = [get(r, key) for r in group if r["scenario"] in scenarios and r["controller"] == name]
                mean, half = ci95(values)
                if not np.isfinite(mean):
                    continue
                x = i - 0.4 + width * (j + 0.5)
                ax.bar(x, mean, width * 0.9, color=colour(name), edgecolor="white", lw=0.3)
                if half > 0:
                    ax.errorbar(x, mean, yerr=half, color="black", lw=0.8, capsize=1.5)
        ax.set_ylabel(_wrap(label, 22))
        ax.axhline(0, color="black", lw=0.5)
        ax.grid(axis="y", lw=0.3, alpha=0.5)
    labels = []
    for row, population, scenarios in rows:
        first = next(r for r in group if r["scenario"] == scenarios[0])
        labels.append(_wrap(describe(first, population) + (f", {len(scenarios)} patients" if population else ""), 24))
    axes[-1, 0].set_xticks(range(len(rows)), labels, rotation=90 if len(rows) > 6 else 0, fontsize=7)
    over = "patients and seeds" if any(p for _, p, _ in rows) else f"{seeds} seed{'s' * (seeds > 1)}"
    fig.suptitle(f"Benchmark {group[0]['suite']} v{group[0]['suite_version']}: each metric per scenario\n"
                 f"(bars: mean over {over}; whiskers: 95 % confidence interval, Student's t, sample sd)")
    _legend(fig, names, patches=True)
    fig.tight_layout()
    path = out / f"{head}bars.{fmt}"
    _save(fig, path)
    plt.close(fig)
    return [path]


def pareto_front(points: np.ndarray) -> list[int]:
    """Indices of the non-dominated points (x: cost, lower is better; y: benefit, higher is better), by x.

    :param points: (x, y) pairs
    :returns: the indices of the Pareto front, in increasing x
    """
    order = sorted(range(len(points)), key=lambda i: (points[i][0], -points[i][1]))
    front, best = [], -np.inf
    for i in order:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front


def _tradeoff(out, group, head, fmt="png"):
    plt = _plt()
    task, get = _per_episode(group)
    xkey, xlabel = (("distortion_rmse_deg", "Voluntary distortion (deg RMS, < 2 Hz)") if task == "suppress"
                    else ("tracking_rmse_deg", "Voluntary tracking error (deg RMS, < 2 Hz)"))
    rows = [row for row in _scenario_rows(group)
            if next(r for r in group if r["scenario"] == row[2][0]).get("tremor") != "none"]
    names = [n for n in controller_order(r["controller"] for r in group)
             if n not in (INTENT, NO_DEVICE) and not (task == "assist" and n == "none")]
    if not rows or not names:
        return []
    ncols = min(3, len(rows))
    nrows = math.ceil(len(rows) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.0 * ncols, 3.2 * nrows + 0.8), squeeze=False)
    for ax, (row, population, scenarios) in zip(axes.flat, rows):
        points, who = [], []
        for name in names:
            mine = [r for r in group if r["scenario"] in scenarios and r["controller"] == name]
            x, xh = ci95([get(r, xkey) for r in mine])
            y, yh = ci95([r["reduction_db"] for r in mine])
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            if population:
                ax.scatter([get(r, xkey) for r in mine], [r["reduction_db"] for r in mine], s=5, alpha=0.25,
                           color=colour(name), lw=0)
            ax.errorbar(x, y, xerr=xh or None, yerr=yh or None, fmt="o", ms=6, color=colour(name),
                        mec="black", mew=0.5, lw=0.8, capsize=2, zorder=3)
            points.append((x, y))
            who.append(name)
        front = pareto_front(points)
        if front:
            ax.scatter([points[i][0] for i in front], [points[i][1] for i in front], s=150, facecolors="none",
                       edgecolors="black", lw=0.8, zorder=2)
        if len(front) > 1:
            xs, ys = [points[i][0] for i in front], [points[i][1] for i in front]
            ax.step(xs, ys, where="post", color="black", ls="--", lw=0.8, zorder=2)
        first = next(r for r in group if r["scenario"] == scenarios[0])
        ax.set_title(_wrap(describe(first, population) + (f", {len(scenarios)} patients" if population else ""), 40))
        ax.set_xlabel(xlabel)
        ax.set_ylabel("Tremor power reduction (dB)")
        ax.grid(lw=0.3, alpha=0.5)
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    from matplotlib.lines import Line2D
    fig.suptitle(f"Benchmark {group[0]['suite']} v{group[0]['suite_version']}: tremor reduction against the cost to "
                 f"voluntary motion\n(mean and 95 % confidence interval per controller; up and left is better)")
    _legend(fig, names, extra=[(Line2D([], [], color="black", ls="--", lw=0.8, marker="o", mfc="none", ms=9),
                                "Pareto front")])
    fig.tight_layout()
    path = out / f"{head}tradeoff.{fmt}"
    _save(fig, path)
    plt.close(fig)
    return [path]


def _load(out, key):
    path = pathlib.Path(out) / "trajectories" / f"{_safe_name(key)}.npz"
    return dict(np.load(path)) if path.exists() else None


def _figure_scenarios(group):
    rows = _scenario_rows(group)
    chosen = []
    for row, population, scenarios in rows:
        chosen += scenarios[:2] if population else scenarios
    return chosen[:MAX_FIGURE_SCENARIOS]


def _spectra_and_traces(out, group, head):
    plt = _plt()
    task = _task(group)
    written = []
    for scenario in _figure_scenarios(group):
        mine = [r for r in group if r["scenario"] == scenario]
        first = mine[0]
        title = describe(first)
        names = [n for n in controller_order(r["controller"] for r in mine) if n != INTENT]
        seeds = sorted({r["seed"] for r in mine})
        logs = {(r["controller"], r["seed"]): _load(out, r["key"]) for r in mine}
        # PSD of exactly the metric's signal, averaged over seeds
        if first.get("tremor") != "none":
            band = first.get("band_hz")
            if band is None:
                band = tremor_band(first.get("tremor", "none"))
            fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
            top = 0.0
            for name in names:
                spectra = []
                for seed in seeds:
                    log = logs.get((name, seed))
                    if log is not None and len(log["angles"]) > 4:
                        f, p = psd(tremor_signal(log["angles"], float(log["fs"])), float(log["fs"]))
                        spectra.append(p)
                if not spectra or len({s.shape for s in spectra}) > 1:
                    continue
                p = np.mean(spectra, axis=0)
                top = max(top, float(p.max()))
                for axis, ax in enumerate(axes):
                    ax.semilogy(f, p[:, axis], color=colour(name), ls=linestyle(name), lw=1.2)
            if top > 0:
                for axis, ax in enumerate(axes):
                    ax.set_ylim(top * 1e-7, top * 5)
                    ax.axvspan(*band, color="#F0E442", alpha=0.3, lw=0)
                    ax.set_xlim(0, 20)
                    ax.set_xlabel("Frequency (Hz)")
                    ax.set_title(("Flexion-extension", "Radial-ulnar deviation")[axis])
                    ax.grid(lw=0.3, alpha=0.5)
                axes[0].set_ylabel("PSD of the wrist angle\nhigh-passed at 2 Hz (rad²/Hz)")
                from matplotlib.patches import Patch
                fig.suptitle(f"{title}\nWelch PSD of the signal the tremor metric integrates, mean of "
                             f"{len(seeds)} seed{'s' * (len(seeds) > 1)}")
                _legend(fig, names, extra=[(Patch(color="#F0E442", alpha=0.3),
                                            f"tremor band {band[0]:.3g}-{band[1]:.3g} Hz")])
                fig.tight_layout()
                path = out / f"{head}psd_{_safe_name(scenario)}.png"
                fig.savefig(path, dpi=130, bbox_inches="tight")
                written.append(path)
            plt.close(fig)
        # traces: deviation from the intended motion, seed 0, the reference runs in their own panel
        seed = seeds[0]
        intent = logs.get((INTENT, seed))
        baseline = NO_DEVICE if task == "suppress" else "none"
        shown = [n for n in names if logs.get((n, seed)) is not None]
        if not shown:
            continue
        fig, axes = plt.subplots(len(shown), 2, figsize=(10, 1.25 * len(shown) + 1.3), sharex=True, squeeze=False)
        limit = 0.0
        for i, name in enumerate(shown):
            log = logs[(name, seed)]
            fs = float(log["fs"])
            t = np.arange(len(log["angles"])) / fs
            if task == "suppress" and intent is not None:
                n = min(len(intent["angles"]), len(log["angles"]))
                deviation, t = log["angles"][:n] - intent["angles"][:n], t[:n]
            else:
                deviation = log["angles"] - log["reference"]
            window = (t >= 1.0) & (t <= min(t[-1], 3.0)) if t[-1] > 1.5 else t >= 0
            dev = np.degrees(deviation[window])
            for axis in range(2):
                ax = axes[i, axis]
                ax.plot(t[window], dev[:, axis], color=colour(name), lw=0.9)
                ax.axhline(0, color="black", lw=0.4)
                ax.grid(lw=0.3, alpha=0.5)
                if axis == 0:
                    ax.set_ylabel(_wrap(name, 12), rotation=0, ha="right", va="center", color=colour(name))
            if name != baseline and dev.size:
                limit = max(limit, float(np.nanmax(np.abs(dev))))
        for i, name in enumerate(shown):
            if name != baseline and limit > 0:
                for axis in range(2):
                    axes[i, axis].set_ylim(-1.1 * limit, 1.1 * limit)
        axes[0, 0].set_title("Flexion-extension deviation (deg)")
        axes[0, 1].set_title("Radial-ulnar deviation (deg)")
        for axis in range(2):
            axes[-1, axis].set_xlabel("Time (s)")
        against = ("the same person's motion without tremor and without the device" if task == "suppress"
                   else "the reference")
        fig.suptitle(f"{title}\nwrist angle minus {against} (seed {seed}); "
                     f"the {'no-device' if task == 'suppress' else 'no-control'} run on its own scale")
        fig.tight_layout()
        path = out / f"{head}traces_{_safe_name(scenario)}.png"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
        if not (out / f"{head}traces.png").exists() or scenario == _figure_scenarios(group)[0]:
            import shutil
            shutil.copyfile(path, out / f"{head}traces.png")        # the first scenario's, under the old name
    return written


# --- the command ------------------------------------------------------------------------------------------
def report(out: str | os.PathLike[str]) -> str:
    """Rebuild ``summary.md``, ``results.parquet``/``.csv`` and the figures of ``out`` from its results alone.

    :param out: a ``wrist-gym bench`` output folder
    :returns: the summary's markdown (also printed)
    :raises ValueError: when ``out`` holds no results
    """
    out = pathlib.Path(out)
    if not (out / store.RESULTS).is_file():
        raise ValueError(f"{out} has no {store.RESULTS}: run wrist-gym bench --out {out} first")
    with store.ResultsStore(out) as held:                 # never while a bench writes to the same folder
        records = held.records
        for message in held.report.messages(held.path, held.quarantine_path):
            print(f"wrist-gym report: {message}")
        summary = summary_markdown(records)
        (out / "summary.md").write_text(summary)
        write_tables(out, records)
        figures = make_figures(out, records)
    print(summary)
    print(f"summary: {(out / 'summary.md').resolve()}\ntables: {(out / 'results.parquet').resolve()}, results.csv\n"
          f"figures: {len(figures)} PNG(s) in {out.resolve()}")
    return summary


# --- tracked results and the docs' result pages -------------------------------------------------------------
#: a results folder's files: the records, the suite file they ran, and the settings and provenance
RESULTS_RECORDS, RESULTS_SUITE, RESULTS_SETTINGS = "results.jsonl", "suite.toml", "suite.json"
RESULTS_FORMAT = "wrist-gym-results/1"
#: the README's generated block lies between these lines
README_BEGIN, README_END = "<!-- results:begin -->", "<!-- results:end -->"
#: the first line of every generated page (a page without it in the docs folder is never touched)
GENERATED = ("<!-- generated by wrist-gym report from the results files in results/: do not edit; "
             "`make results` reruns the benches and regenerates it -->")
REGENERATE = "wrist-gym report results --docs docs/results --readme README.md"
DEVICE_WORDS = {"ideal": "ideal device (the controller reads the simulation's state; its torque acts at once and "
                         "rigidly)",
                "realistic": "realistic device (sensor noise, bias and latency; actuator delay, rate limit and lag; "
                             "a soft cuff: `wrist_gym.devices`)"}
PLANT_WORDS = {"true": "controllers on the patient's own model",
               "nominal": "controllers on the nominal (population-average) model"}
TASK_WORDS = {"suppress": "suppress (the person moves by their own muscles; the device sees only its sensors)",
              "assist": "assist (the device tracks a reference it is given)"}


def _scenario_settings(scenario) -> dict:
    kwargs = scenario.env_kwargs()
    return {"name": scenario.name, "env_id": scenario.env_id, "reference": scenario.reference,
            "tremor": scenario.tremor, "episode_seconds": scenario.episode_seconds, "device": scenario.device,
            "plant_model": scenario.plant_model,
            "device_kwargs": {k: kwargs[k] for k in ("sensors", "actuator", "cuff") if k in kwargs}}


def _command(name, seeds, controllers):
    runs = " ".join(c for c in controllers if c not in (NO_DEVICE, INTENT))
    return f"wrist-gym bench --suite {name} --seeds {seeds} --controllers {runs} --jobs 2 --out OUT"


def export_results(out: str | os.PathLike[str], dest: str | os.PathLike[str],
                   suite: str | os.PathLike[str] | None = None) -> pathlib.Path:
    """Write a bench folder's results as a results folder to track: ``results.jsonl`` (the records in the
    suite's order, no per-step logs), ``suite.toml`` (the suite file they ran) and ``suite.json`` (the suite's
    name, version and content hash, the package version, the seeds, the controllers, the command that
    reproduces them and every scenario's own settings: env, device, plant model).

    :param out: a ``wrist-gym bench`` output folder holding the records of exactly one suite
    :param dest: the results folder to write (created; its three files replaced)
    :param suite: the suite's name or file (default: the shipped suite the records name)
    :returns: ``dest``
    :raises ValueError: when ``out`` has no records, records of more than one suite, or the suite file is not
        the one the records ran (another content hash)
    """

    out, dest = pathlib.Path(out), pathlib.Path(dest)
    if not (out / store.RESULTS).is_file():
        raise ValueError(f"out: {out} has no {store.RESULTS}: run wrist-gym bench --out {out} first")
    with store.ResultsStore(out) as held:
        records = list(held.records)
    groups = _groups(records)
    if len(groups) != 1:
        found = ", ".join(f"{n} v{v} ({h})" for n, v, h in groups) or "none"
        raise ValueError(f"out: {out} must hold the records of exactly one suite to export, found: {found}")
    (name, version, content), = groups
    text = pathlib.Path(suite).read_text() if suite is not None and (
        str(suite).endswith(".toml") or "/" in str(suite)) else shipped_suite_path(str(suite or name)).read_text()
    loaded = get_suite(suite if suite is not None else name, max_episodes=None)
    if (loaded.name, loaded.version, loaded.content_hash) != (name, version, content):
        raise ValueError(f"suite: {suite or name} is {loaded.name} v{loaded.version} with content hash "
                         f"{loaded.content_hash}, but the records in {out} ran {name} v{version} with hash {content}: "
                         f"rerun the bench with this suite (into a fresh --out)")
    names = controller_order(r["controller"] for r in records)
    place = {n: i for i, n in enumerate(names)}
    records.sort(key=lambda r: (r.get("scenario_index", 10**9), r["scenario"], place[r["controller"]], r["seed"]))
    seeds = sorted({r["seed"] for r in records})
    settings = {"format": RESULTS_FORMAT, "suite": name, "version": version, "hash": content, "task": loaded.task,
                "package_version": __version__,
                "command": _command(name, len(seeds), names), "seeds": seeds, "suite_seeds": loaded.seeds,
                "controllers": names,
                "episodes": len(records), "episode_wall_s": round(sum(r.get("wall_s", 0.0) for r in records), 1),
                "scenarios": [_scenario_settings(s) for s in loaded.scenarios]}
    dest.mkdir(parents=True, exist_ok=True)
    lines = "".join(json.dumps(r) + "\n" for r in records)
    _replace(dest / RESULTS_RECORDS, lambda path: path.write_text(lines))
    _replace(dest / RESULTS_SUITE, lambda path: path.write_text(text))
    _replace(dest / RESULTS_SETTINGS, lambda path: path.write_text(json.dumps(settings, indent=1) + "\n"))
    return dest


def load_results(folder: str | os.PathLike[str]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A results folder's settings (``suite.json``) and records (``results.jsonl``, validated by the store).

    :param folder: a folder written by :func:`export_results`
    :returns: (settings, records)
    :raises ValueError: when a file is missing, of another format, or a record is invalid or of another suite
    """
    folder = pathlib.Path(folder)
    for name in (RESULTS_RECORDS, RESULTS_SETTINGS):
        if not (folder / name).is_file():
            raise ValueError(f"results folder {folder} has no {name} (write one with wrist-gym report OUT "
                             f"--export {folder})")
    settings = json.loads((folder / RESULTS_SETTINGS).read_text())
    if settings.get("format") != RESULTS_FORMAT:
        raise ValueError(f"{folder / RESULTS_SETTINGS}: format {settings.get('format')!r}, expected {RESULTS_FORMAT!r}")
    loaded = store.parse((folder / RESULTS_RECORDS).read_bytes())
    problems = loaded.messages(folder / RESULTS_RECORDS) + (["the last line is torn"] if loaded.torn_tail else [])
    if problems:
        raise ValueError("; ".join(problems))
    records = list(loaded.records.values())
    wrong = {(r["suite"], r["suite_version"], r.get("suite_hash")) for r in records} - {
        (settings["suite"], settings["version"], settings["hash"])}
    if wrong or not records:
        raise ValueError(f"{folder / RESULTS_RECORDS}: {'no records' if not records else f'records of {sorted(wrong)}'}"
                         f", expected {settings['suite']} v{settings['version']} ({settings['hash']})")
    return settings, records


def results_folders(paths: Iterable[str | os.PathLike[str]]) -> list[pathlib.Path]:
    """The results folders named: each path is one (it holds ``suite.json``) or holds them (its subfolders that
    do, by name).

    :param paths: folders
    :returns: the results folders, each once, in the order given
    :raises ValueError: for a path that is neither
    """
    found = []
    for path in map(pathlib.Path, paths):
        if (path / RESULTS_SETTINGS).is_file():
            found.append(path)
            continue
        inside = sorted(p.parent for p in path.glob(f"*/{RESULTS_SETTINGS}")) if path.is_dir() else []
        if not inside:
            raise ValueError(f"results: {path} is not a results folder (no {RESULTS_SETTINGS}) and holds none; "
                             f"write one with wrist-gym report OUT --export {path}/NAME")
        found += inside
    return list(dict.fromkeys(found))


def _device_overrides(kwargs):
    words = []
    for key, value in kwargs.items():
        if isinstance(value, dict):
            words += [f"{key}.{k} = {v}" for k, v in value.items()]
        elif value not in ("ideal", "realistic"):
            words.append(f"{key} = {value}")
    return f" with {', '.join(words)}" if words else ""


def conditions(settings: dict[str, Any]) -> str:
    """The realism the episodes ran under, in words, from the scenarios' own settings (``device``,
    ``plant_model`` and the device options of each scenario of ``suite.json``), never from the env's name.

    :param settings: a results folder's settings (:func:`load_results`)
    :returns: e.g. 'realistic device (...) (`device = "realistic"`); controllers on the nominal ... model
        (`plant_model = "nominal"`)'; where scenarios differ, the words per env
    """
    def words(s):
        device, plant = s["device"], s["plant_model"]
        return (f"{DEVICE_WORDS.get(device, 'device')}{_device_overrides(s.get('device_kwargs', {}))} "
                f"(`device = \"{device}\"`); {PLANT_WORDS.get(plant, 'controllers on the model')} "
                f"(`plant_model = \"{plant}\"`)")
    per = {}
    for s in settings["scenarios"]:
        per.setdefault(words(s), []).append(hardware(s["env_id"]))
    if len(per) == 1:
        return next(iter(per))
    return "; ".join(f"{', '.join(dict.fromkeys(envs))}: {text}" for text, envs in per.items())


def _motions(settings):
    pairs = dict.fromkeys((s["reference"], s["tremor"]) for s in settings["scenarios"])
    return [f"{REFERENCE_WORDS.get(ref, ref)} + {TREMOR_WORDS.get(tremor, tremor)}" for ref, tremor in pairs]


def _seeds_words(settings):
    seeds = settings["seeds"]
    return f"{len(seeds)} seed{'s' * (len(seeds) > 1)} ({', '.join(map(str, seeds))})"


# --- fair comparisons: the suite score, paired differences, each method's budget -----------------------------
def _cost(r, task):
    """(distortion, resistance) the caps apply to: the suppress task's own; the assist task's tracking error."""
    if task == "suppress":
        return r.get("distortion_rmse_deg"), r.get("resistance_nm")
    return r.get("tracking_rmse_deg"), None


def suite_score(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Each controller's suite score: the mean over every episode with tremor (every scenario, hold and moving,
    and seed) of :func:`.metrics.capped_reduction_db`: the tremor-power reduction where the episode's distortion
    and resistance are within :data:`.metrics.SUITE_CAPS` (the tuning caps; in assist the tracking error stands
    for the distortion), a loss only where over a cap, 0 dB where it ended early.

    :param records: the episodes' records of one suite (the reference runs are left out)
    :returns: controller -> {``score_db``, ``episodes``: {(scenario, seed): dB}, ``scenarios``: how many it ran}
    """
    group = with_reduction(records)
    task = _task(group)
    out = {}
    for name in controller_order(r["controller"] for r in group):
        if name in (INTENT, _baseline_name(task)):
            continue
        episodes = {(r["scenario"], r["seed"]): capped_reduction_db(r["reduction_db"], *_cost(r, task),
                                                                    _ended_early(r))
                    for r in group if r["controller"] == name and r.get("tremor") != "none"}
        if episodes:
            out[name] = {"score_db": float(np.mean(list(episodes.values()))), "episodes": episodes,
                         "scenarios": len({k[0] for k in episodes})}
    return out


def policy_benchmark(settings: dict[str, Any], records: list[dict[str, Any]], controller: str, env_id: str,
                     against: str) -> dict[str, Any]:
    """A learned policy's benchmark for its model card, from a suite's results: per scenario of its env the
    mean reduction (dB), the episodes that ended early and the mean distortion (assist: tracking error), and
    where it fails: the scenarios over the suite's distortion cap, those it ended early in, and those where it
    reduces the tremor less than ``against`` (a tuned designed controller of the same suite), by the mean over
    seeds.

    :param settings: the results folder's settings (:func:`load_results`)
    :param records: its records
    :param controller: the policy's name in the records (``ars``, ``sac``)
    :param env_id: the env it was trained on
    :param against: the controller it is compared with
    :returns: ``{"command", "seeds", "scenarios": {name: {reduction_db, ended_early, distortion_deg}},
        "fails": a sentence}``
    """
    group = [r for r in with_reduction(records) if r["env_id"] == env_id]
    task = _task(group)
    cap = SUITE_CAPS.distortion_deg
    scenarios, over, ended, behind = {}, [], [], []
    for scenario in dict.fromkeys(r["scenario"] for r in group if r["controller"] == controller):
        mine = [r for r in group if r["controller"] == controller and r["scenario"] == scenario]
        theirs = [r for r in group if r["controller"] == against and r["scenario"] == scenario]
        name = scenario.split(":", 1)[-1]
        reductions = [r["reduction_db"] for r in mine if r["reduction_db"] is not None]
        costs = [c for c in (_cost(r, task)[0] for r in mine) if c is not None]
        early = sum(_ended_early(r) for r in mine)
        entry = {"reduction_db": round(float(np.mean(reductions)), 2) if reductions else None,
                 "ended_early": f"{early}/{len(mine)}",
                 "distortion_deg": round(float(np.mean(costs)), 3) if costs else None}
        scenarios[name] = entry
        if entry["distortion_deg"] is not None and entry["distortion_deg"] > cap:
            over.append(f"{name} ({entry['distortion_deg']:.1f}°)")
        if early:
            ended.append(f"{name} ({early}/{len(mine)})")
        other = [r["reduction_db"] for r in theirs if r["reduction_db"] is not None]
        if entry["reduction_db"] is not None and other and entry["reduction_db"] < float(np.mean(other)):
            behind.append(f"{name} ({entry['reduction_db']:.1f} vs {float(np.mean(other)):.1f} dB)")
    words = [f"over the {cap:g}° distortion cap on {', '.join(over)}" if over else "",
             f"ended early on {', '.join(ended)}" if ended else "",
             f"below `{against}` on {', '.join(behind)}" if behind else ""]
    fails = "; ".join(w for w in words if w) or f"nowhere in the suite: within the cap and at least `{against}`"
    seeds = sorted({r["seed"] for r in group})
    return {"command": settings["command"], "suite": f"{settings['suite']} v{settings['version']}",
            "seeds": len(seeds), "scenarios": scenarios,
            "fails": f"{settings['suite']} v{settings['version']}, {len(seeds)} seed(s), {conditions(settings)}: {fails}"}


def rank(values: dict[str, dict[Any, float | None]]) -> list[dict[str, Any]]:
    """Methods ranked by their mean, each with its paired difference (:func:`.metrics.paired_difference`, over the
    keys both hold: the same scenario and seed) against the best, the best's against the runner-up.

    :param values: method -> {(scenario, seed): value}; higher is better
    :returns: one dict per method, best first: ``name``, ``mean``, ``against`` (the method it is compared with,
        None where it is alone), ``difference`` (its :class:`.metrics.PairedDifference` against ``against``),
        ``best`` (whether it is first and its interval against the runner-up excludes 0)
    """
    means = {n: float(np.mean([v for v in vs.values() if v is not None and np.isfinite(v)]))
             if any(v is not None and np.isfinite(v) for v in vs.values()) else -np.inf for n, vs in values.items()}
    order = sorted(values, key=lambda n: -means[n])
    rows = []
    for i, name in enumerate(order):
        against = (order[1] if len(order) > 1 else None) if i == 0 else order[0]
        diff = paired_difference(values[name], values[against]) if against is not None else None
        rows.append({"name": name, "mean": means[name], "against": against, "difference": diff,
                     "best": i == 0 and diff is not None and diff.excludes_zero})
    return rows


def _p(p):
    return "" if p is None else ", p < 0.001" if p < 0.001 else f", p = {p:.3f}"


def versus(row: dict[str, Any], digits: int = 1) -> str:
    """A ranked method's comparison in words: the best's against the runner-up (``**best**`` only where the
    interval excludes 0, else ``tied with X``), the others' against the best (``tied with X`` where it holds 0).

    :param row: a row of :func:`rank`
    :param digits: decimals shown
    :returns: e.g. ``"**best**: +1.2 [0.3, 2.1] over `wflc`, p = 0.012"`` or
        ``"tied with `damping` (−0.4 [−1.2, 0.4], p = 0.31)"``; ``n/a`` with fewer than 2 pairs
    """
    diff, against = row["difference"], row["against"]
    if diff is None:
        return "the only one"
    if diff.low is None:
        return f"n/a ({diff.n} pair{'s' * (diff.n != 1)} with `{against}`)"
    words = f"{diff.interval(digits)}{_p(diff.p_value)}"
    if not diff.excludes_zero:
        return f"tied with `{against}` ({words})"
    return f"**best**: {words} over `{against}`" if row["best"] else words


def budget(controller: str, env_id: str) -> tuple[int | None, str]:
    """A method's budget in env steps on one env: a tuned controller's tuning card's ``budget_steps``, a learned
    policy's training steps (``training.control_steps`` of the shipped policy's card: env steps, its action
    repeat counted).

    :param controller: the controller's name
    :param env_id: the env id it ran on
    :returns: (env steps, ``"tuned"``); (env steps, ``"trained"``); (None, ``"untuned"``) where no card ships;
        (None, ``"no card"``) for a policy without a shipped card
    """
    if controller in POLICY_ALGOS:
        found = find_for(controller, env_id, {})
        if found is None:
            return None, "no card"
        training = found[1].get("training", {})
        steps = training.get("control_steps", training.get("steps"))
        return (int(steps), "trained") if isinstance(steps, (int, float)) else (None, "no card")
    if controller.startswith("policy:"):
        return None, "no card"
    try:
        card = read_card(controller, env_id, registry.tunable(controller))
    except (TuningCardError, ValueError):
        return None, "no card"
    return (None, "untuned") if card is None else (int(card["budget_steps"]), "tuned")


def _budget_cell(name, group):
    """The budget of ``name`` over the envs it ran on, per device where they differ."""
    per = {}
    for r in group:
        if r["controller"] == name:
            env_id = r.get("env_id") or f"WristGym/{r['scenario'].split(':')[0]}"
            per.setdefault(hardware(env_id), env_id)
    words = {}
    for device, env_id in per.items():
        steps, kind = budget(name, env_id)
        words[device] = kind if steps is None else f"{steps:,} ({kind})"
    if len(set(words.values())) <= 1:
        return next(iter(words.values()), "n/a")
    return "; ".join(f"{device}: {text}" for device, text in words.items())


def _paired_table(group, names):
    """Rows: scenario; the best (the highest mean of the suite score's part, :func:`.metrics.capped_reduction_db`)
    against the runner-up, each other controller against the best: the paired difference over seeds (dB), its
    95 % CI and signed-rank p-value."""
    scores = suite_score(group)
    lines = ["| device | motion | tremor | best | " + " | ".join(f"`{n}`" for n in names) + " |",
             "|---|---|---|---|" + "---|" * len(names)]
    for label, population, scenarios in _scenario_rows(group):
        first = next(r for r in group if r["scenario"] == scenarios[0])
        if first.get("tremor") == "none":
            continue
        ranked = rank({n: {k: v for k, v in scores[n]["episodes"].items() if k[0] in scenarios} for n in names
                       if n in scores and any(k[0] in scenarios for k in scores[n]["episodes"])})
        if not ranked:
            continue
        top = ranked[0]
        head = f"**`{top['name']}`**: " + versus(top).removeprefix("**best**: ") if top["best"] else (
            f"`{top['name']}`, " + versus(top))
        cells = {row["name"]: "best" if row is top else versus(row) for row in ranked}
        env = first.get("scenario_group", first["scenario"]).split(":")[0]
        lines.append(f"| {hardware(env)} | {REFERENCE_WORDS.get(first['reference'], first['reference'])} | "
                     f"{TREMOR_WORDS.get(first['tremor'], first['tremor'])} | {head} | "
                     + " | ".join(cells.get(n, "not run") for n in names) + " |")
    return "\n".join(lines)


def _reduction_table(group, names):
    """Rows: scenario; columns: the controllers; cells: reduction (dB), mean ± sample sd over seeds."""
    lines = ["| device | motion | tremor | " + " | ".join(f"`{n}`" for n in names) + " |",
             "|---|---|---|" + "---|" * len(names)]
    for label, population, scenarios in _scenario_rows(group):
        first = next(r for r in group if r["scenario"] == scenarios[0])
        if first.get("tremor") == "none":
            continue
        cells = []
        for name in names:
            rows = [r for r in group if r["scenario"] in scenarios and r["controller"] == name]
            early = sum(_ended_early(r) for r in rows)
            cell = _fmt([r["reduction_db"] for r in rows], 1) if rows else "not run"
            cells.append(cell + (f" ({early}/{len(rows)} ended early)" if early else ""))
        env = first.get("scenario_group", first["scenario"]).split(":")[0]
        lines.append(f"| {hardware(env)} | {REFERENCE_WORDS.get(first['reference'], first['reference'])} | "
                     f"{TREMOR_WORDS.get(first['tremor'], first['tremor'])} | " + " | ".join(cells) + " |")
    scores = suite_score(group)
    lines.append("| every device | every motion | suite score, within the caps | "
                 + " | ".join(f"{scores[n]['score_db']:.1f}" if n in scores else "not run" for n in names) + " |")
    return "\n".join(lines)


def _per_hardware(group, name, key):
    """{hardware: [each scenario's mean over seeds of ``key``]} over the scenarios with tremor."""
    out = {}
    for label, population, scenarios in _scenario_rows(group):
        rows = [r for r in group if r["scenario"] in scenarios and r["controller"] == name]
        values = [r[key] for r in rows if r.get(key) is not None]
        if not rows or rows[0].get("tremor") == "none":
            continue
        env = rows[0].get("scenario_group", rows[0]["scenario"]).split(":")[0]
        out.setdefault(hardware(env), []).append(float(np.mean(values)) if values else None)
    return out


def headline_markdown(settings: dict[str, Any], records: list[dict[str, Any]]) -> str:
    """The headline table of one results folder, the controllers ranked by their suite score
    (:func:`suite_score`): each one's budget (env steps, :func:`budget`), its suite score, its paired difference
    against the best (the best's against the runner-up; :func:`rank`, :func:`versus`), the tremor-power
    reduction per device averaged over the suite's motions with tremor (each motion's mean over seeds first) with
    the worst and best motion, the voluntary error and how many episodes ended early.

    :param settings: the folder's settings (:func:`load_results`)
    :param records: its records
    :returns: the markdown table and its caption
    """
    group = with_reduction(records)
    task = _task(group)
    scores = suite_score(group)
    ranked = rank({n: s["episodes"] for n, s in scores.items()})
    devices = list(dict.fromkeys(hardware(s["env_id"]) for s in settings["scenarios"]))
    error = "distortion_rmse_deg" if task == "suppress" else "tracking_rmse_deg"
    total = len({r["scenario"] for r in group if r.get("tremor") != "none"})
    lines = ["| controller | budget (env steps) | suite score (dB) | paired difference (dB) [95 % CI] | "
             + " | ".join(f"{d}: reduction (dB)" for d in devices)
             + f" | voluntary {'distortion' if task == 'suppress' else 'tracking error'} (deg) | ended early |",
             "|---|---|---|---|" + "---|" * (len(devices) + 2)]
    for row in ranked:
        name = row["name"]
        per = _per_hardware(group, name, "reduction_db")
        score = scores[name]
        cells = [_budget_cell(name, group),
                 f"{score['score_db']:.1f}" + (f" ({score['scenarios']}/{total} scenarios)"
                                               if score["scenarios"] < total else ""),
                 versus(row)]
        for device in devices:
            values = [v for v in per.get(device, []) if v is not None]
            missing = len(per.get(device, [])) - len(values)
            cells.append("n/a" if not values else f"{np.mean(values):.1f} [{min(values):.1f}, {max(values):.1f}]"
                         + (f" ({missing} n/a)" if missing else ""))
        mine = [r for r in group if r["controller"] == name]
        errors = [r[error] for r in mine if r.get(error) is not None]
        cells.append(f"{np.mean(errors):.2f}" if errors else "n/a")
        cells.append(f"{sum(_ended_early(r) for r in mine)}/{len(mine)}")
        shown = f"**`{name}`**" if row["best"] else f"`{name}`"
        lines.append(f"| {shown} | " + " | ".join(cells) + " |")
    motions = len({(s["reference"], s["tremor"]) for s in settings["scenarios"] if s["tremor"] != "none"})
    cost = ("distortion is at most {d:g}° and its resistance at most {r:g} N·m (the tuning caps)" if task == "suppress"
            else "tracking error is at most {d:g}° (the tuning caps' distortion cap)").format(
        d=SUITE_CAPS.distortion_deg, r=SUITE_CAPS.resistance_nm)
    caption = (f"*`{settings['suite']}` suite v{settings['version']} (content hash `{settings['hash']}`), "
               f"wrist-gym {settings['package_version']}, {_seeds_words(settings)}; ranked by the suite score: the "
               f"mean over every episode with tremor ({total} scenarios, hold and moving, × seeds) of its "
               f"tremor-power reduction against "
               f"{'the same person without a device' if task == 'suppress' else 'no control'}, counted where its "
               f"{cost}, a loss only where over a cap, 0 dB where it ended early. Paired "
               f"difference: against the best on the same scenario and seed (the best against the runner-up), "
               f"mean, 95 % t-interval and Wilcoxon signed-rank p; bold and **best** only where the interval "
               f"excludes 0, else tied. Budget: the tuning card's env steps (`wrist-gym tune`), a learned "
               f"policy's training env steps from its card, untuned where no card ships. Per device: the mean "
               f"over the {motions} motions with tremor of each motion's mean over seeds, [worst, best motion] "
               f"(n/a: every seed of a motion ended early). Voluntary error: mean over every episode. "
               f"Conditions: {conditions(settings)}.*")
    return "\n".join(lines) + "\n\n" + caption + "\n"


def _headline_figure(out, group, settings, fmt="svg"):
    """Tremor-power reduction per motion, one panel per device, a bar per controller with its 95 % CI."""
    plt = _plt()
    task = _task(group)
    names = [n for n in controller_order(r["controller"] for r in group) if n not in (INTENT, _baseline_name(task))]
    rows = [row for row in _scenario_rows(group)
            if next(r for r in group if r["scenario"] == row[2][0]).get("tremor") != "none"]
    devices = list(dict.fromkeys(_hardware_of(r) for r in group if r["controller"] in names))
    motions = list(dict.fromkeys((r["reference"], r["tremor"]) for row in rows for r in group
                                 if r["scenario"] == row[2][0]))
    if not names or not motions or not devices:
        return []
    width = 0.8 / len(names)
    fig, axes = plt.subplots(len(devices), 1, figsize=(max(6.5, 0.9 * len(motions) + 1.5), 2.4 * len(devices) + 1.4),
                             sharex=True, sharey=True, squeeze=False)
    early = False
    for ax, device in zip(axes[:, 0], devices):
        for j, name in enumerate(names):
            for i, motion in enumerate(motions):
                values = [r["reduction_db"] for row in rows for r in group
                          if r["scenario"] in row[2] and r["controller"] == name and _hardware_of(r) == device
                          and (r["reference"], r["tremor"]) == motion]
                mean, half = ci95(values)
                x = i - 0.4 + width * (j + 0.5)
                if not np.isfinite(mean):
                    if values:                                  # ran, and every seed ended early
                        ax.plot(x, 0, marker="x", ms=5, mew=1.2, color=colour(name), zorder=3)
                        early = True
                    continue
                ax.bar(x, mean, width * 0.9, color=colour(name), edgecolor="white", lw=0.3)
                if half > 0:
                    ax.errorbar(x, mean, yerr=half, color="black", lw=0.8, capsize=1.5)
        ax.set_title(device[0].upper() + device[1:])
        ax.set_ylabel("Tremor power\nreduction (dB)")
        ax.axhline(0, color="black", lw=0.5)
        ax.grid(axis="y", lw=0.3, alpha=0.5)
    labels = [_wrap(f"{REFERENCE_WORDS.get(ref, ref)}, {TREMOR_WORDS.get(tremor, tremor)}", 18)
              for ref, tremor in motions]
    axes[-1, 0].set_xticks(range(len(motions)), labels, fontsize=7)
    fig.suptitle(f"Suite {settings['suite']} v{settings['version']}: tremor power reduction per motion\n"
                 f"(mean over {_seeds_words(settings)}; whiskers: 95 % confidence interval, Student's t)")
    from matplotlib.lines import Line2D
    _legend(fig, names, patches=True, extra=[(Line2D([], [], color="black", marker="x", ls="none", mew=1.2),
                                              "every seed ended early")] if early else [])
    fig.tight_layout()
    path = out / f"headline.{fmt}"
    _save(fig, path)
    plt.close(fig)
    return [path]


def _figures(settings, records):
    """{file name: bytes} of a results folder's figures (SVG): bars, trade-off, headline."""
    import tempfile
    group = with_reduction(records)
    name = settings["suite"]
    with tempfile.TemporaryDirectory(prefix="wrist-gym-report-") as tmp:
        tmp = pathlib.Path(tmp)
        paths = (_headline_figure(tmp, group, settings) + _bars(tmp, group, "", "svg")
                 + _tradeoff(tmp, group, "", "svg"))
        return {f"{name}_{p.name}": p.read_bytes() for p in paths}


FIGURE_CAPTIONS = {
    "headline": "Tremor-power reduction per motion and device, the bar the mean over seeds, the whisker the 95 % "
                "confidence interval (Student's t, sample sd), a cross at 0 where every seed ended early",
    "bars": "Each metric per scenario, the bar the mean over seeds, the whisker the 95 % confidence interval "
            "(Student's t, sample sd)",
    "tradeoff": "Tremor-power reduction against the cost to voluntary motion, mean and 95 % confidence interval per "
                "controller, the Pareto front ringed and joined (up and left is better)",
}


def suite_page(settings: dict[str, Any], records: list[dict[str, Any]], figures: Iterable[str],
               folder: str) -> str:
    """The docs page of one results folder: provenance (command, suite name, version and hash, package version,
    seeds), the reduction table, every metric's table and the figures, each captioned with its conditions.

    :param settings: the folder's settings (:func:`load_results`)
    :param records: its records
    :param figures: the figures' file names, in ``figures/`` beside the page
    :param folder: the results folder as the page names it (e.g. ``results/suppress``)
    :returns: the markdown
    """
    group = with_reduction(records)
    task = _task(group)
    name = settings["suite"]
    shown = [n for n in controller_order(r["controller"] for r in group) if n not in (INTENT, _baseline_name(task))]
    ran = ", ".join(f"`{n}`" for n in settings["controllers"])
    seconds = sorted({s["episode_seconds"] for s in settings["scenarios"]})
    where = "the same person without a device" if task == "suppress" else "no control (`none`)"
    conds = conditions(settings)
    lines = [GENERATED, "", f"# Results: the `{name}` suite", "",
             f"**Conditions**: {conds}. Task: {TASK_WORDS.get(task, task)}. Episodes of "
             f"{' / '.join(f'{s:g}' for s in seconds)} s.", "",
             "| | |", "|---|---|",
             f"| command | `{settings['command']}`, then `wrist-gym report OUT --export {folder}` |",
             f"| suite | `{name}` v{settings['version']}, content hash `{settings['hash']}` (the file: "
             f"`{folder}/{RESULTS_SUITE}`) |",
             f"| package | wrist-gym {settings['package_version']} |",
             f"| seeds | {_seeds_words(settings)} per scenario"
             + (f" (the suite file's own count is {settings['suite_seeds']}: fewer here, as `make results` runs it "
                f"within about 20 minutes on 2 cores)" if len(settings["seeds"]) < settings.get("suite_seeds", 0)
                else "") + " |",
             f"| controllers | {ran} |",
             f"| scenarios | {len(settings['scenarios'])}: "
             f"{' and '.join(dict.fromkeys(hardware(s['env_id']) for s in settings['scenarios']))} × "
             f"{len(_motions(settings))} motions, each with its tremor (the rows below) |",
             f"| episodes | {settings['episodes']} ({settings['episode_wall_s'] / 60:.1f} min of episode wall time, "
             f"summed over the episodes) |", "",
             "## Ranking", "",
             headline_markdown(settings, records).rstrip(), "",
             "## Tremor-power reduction", "",
             _reduction_table(group, shown), "",
             f"*Tremor-power reduction (dB) against {where}, mean ± sample sd (ddof = 1) over "
             f"{_seeds_words(settings)}; n/a where an episode ended early (its spectrum is not comparable). "
             f"The last row: the suite score (the ranking's). Conditions: {conds}.*", "",
             "## Paired differences per motion", "",
             _paired_table(group, shown), "",
             f"*Per motion, ranked by the suite score's part (the tremor-power reduction where the episode kept "
             f"within the caps, a loss only where over one, 0 dB where it ended early): the best against the "
             f"runner-up, every other controller against the best, the paired difference (dB) on the same seeds, "
             f"mean, 95 % t-interval on the differences (n/a with fewer than 2 pairs) and Wilcoxon signed-rank p; "
             f"bold only where the interval excludes 0, else tied. "
             f"{_seeds_words(settings)}. Conditions: {conds}.*", "",
             "## Every metric", "",
             f"Mean ± sample sd (ddof = 1) over seeds. `{INTENT}` (the person's motion without tremor and without "
             f"a device, the reference of the voluntary metrics) is in no table." if task == "suppress"
             else "Mean ± sample sd (ddof = 1) over seeds.", "",
             summary_markdown(records, heading="###").rstrip(), "",
             "## Figures", ""]
    for number, figure in enumerate(figures, 1):
        kind = figure[len(name) + 1:].rsplit(".", 1)[0]
        lines += [f"![{FIGURE_CAPTIONS.get(kind, kind)}](figures/{figure})", "",
                  f"*Figure {number}. {FIGURE_CAPTIONS.get(kind, kind)}; `{name}` v{settings['version']}, "
                  f"{_seeds_words(settings)}. Conditions: {conds}.*", ""]
    return "\n".join(lines)


def _index_page(entries):
    lines = [GENERATED, "", "# Results", "",
             "Every table and figure of these pages is written by `wrist-gym report` from the results files in "
             "`results/` (one folder per suite: the records, the suite file and its settings); none is typed by "
             "hand. `make results` reruns the benches and regenerates the pages and the README's headline; "
             f"`{REGENERATE}` regenerates them from the stored results alone. Each method's budget (its "
             "tuning card or its training): [the budgets page](tuning.md).", "",
             "| suite | task | conditions | seeds | episodes | package |", "|---|---|---|---|---|---|"]
    for settings, page in entries:
        lines.append(f"| [`{settings['suite']}` v{settings['version']}]({page}) | {settings['task']} | "
                     f"{conditions(settings)} | {len(settings['seeds'])} | {settings['episodes']} | "
                     f"{settings['package_version']} |")
    return "\n".join(lines) + "\n"


def _number(value):
    return f"{value:.3g}" if isinstance(value, (int, float)) else str(value)


def tuning_page() -> str:
    """The page of every method's budget: each shipped tuning card (controller, env, parameters, trials, env
    steps, objective on its tuning suite against the defaults') and each shipped learned policy of the current
    envs (training env steps, wall time, its evaluation), from the cards alone.

    :returns: the markdown.
    """
    rows, suites_used = [], set()
    for name in shipped_cards():
        controller, _, env = name[:-5].partition("@")
        card = read_card(controller, env.replace("_", "/", 1), registry.tunable(controller))
        objective = card["objective"]
        defaults = objective.get("defaults", {}).get("value")
        params = ", ".join(f"{k} = {_number(v)}" for k, v in card["parameters"].items())
        suites_used.add(f"`{card['suite']['name']}` v{card['suite']['version']}")
        rows.append(f"| `{controller}` | `{card['env_id'].split('/')[-1]}` | {card['suite']['name']} | {params} | "
                    f"{card['trials']} | {card['steps_used']:,} / {card['budget_steps']:,} | "
                    f"{objective['value']:.1f} | {'—' if defaults is None else f'{defaults:.1f}'} | "
                    f"{objective.get('penalty_db', 0.0):.1f} |")
    lines = [GENERATED, "", "# Budgets: tuning cards and learned policies", "",
             "Every method of the headline tables gets one budget, **env steps**, counted the same way. A tuned "
             "controller's is its tuning card's (`wrist-gym tune CONTROLLER --env ENV --budget 120000`: the "
             "reference runs and every trial's episodes count, on the tuning suite, whose scenarios and seeds the "
             "benchmark never scores); a learned policy's is its training's env steps (`wrist-gym train CONFIG`). "
             "The objective is the tuning suite's (dB, maximised: the mean tremor-power reduction less the "
             "penalty beyond the caps; docs/benchmark.md, \"Tuning\"); it is not a benchmark result. Defaults: "
             "the study's first trial, the controller's class defaults (— where a default is not a number, e.g. "
             "band edges that follow the diagnosis).", "",
             "## Tuning cards", "",
             "| controller | env | tuning suite | tuned parameters | trials | env steps used / budget | "
             "objective (dB) | defaults' objective (dB) | penalty (dB) |",
             "|---|---|---|---|---|---|---|---|---|", *rows, "",
             f"*From the shipped cards (`controllers/tuned/`), tuning suites {', '.join(sorted(suites_used))}.*", "",
             "## Learned policies of the current envs", "",
             "| policy | env | config | env steps | wall time (s) | base controller | evaluation (dB) | base's (dB) |",
             "|---|---|---|---|---|---|---|---|"]
    current = _current_envs()
    for name, card in shipped_policies().items():
        training = card.get("training", {})
        config = training.get("config", {})
        env_id = config.get("env_id", "")
        if env_id not in current:
            continue
        evaluation = card.get("model_card", {}).get("evaluation", {})
        front = config.get("front_end", {})
        lines.append(f"| `{name}` | `{env_id.split('/')[-1]}` | `{config.get('name', '?')}` | "
                     f"{int(training.get('control_steps', training.get('steps', 0))):,} | "
                     f"{float(training.get('wall_s', 0.0)):.0f} | `{front.get('residual') or '—'}` (own defaults) | "
                     f"{_number(evaluation.get('reduction_db', '—'))} | "
                     f"{_number(evaluation.get('base_controller_reduction_db', '—'))} |")
    lines += ["", "*From the shipped policies' cards (`wrist_gym/policies/`); evaluation: the policy's own "
              "training-time evaluation scenario (hold + narrow-band Parkinsonian tremor, seeds 900–901), the "
              "base controller alone beside it. The benchmark's numbers are on the suites' pages.*", ""]
    return "\n".join(lines)


def _current_envs() -> set:
    """The current ids (``wrist_gym.CURRENT_IDS``: the envs of the headline suites, a test checks)."""
    return set(wrist_gym.CURRENT_IDS)


def _readme_block(settings, records, docs, readme):
    import posixpath
    base = posixpath.dirname(readme)
    page = posixpath.relpath(f"{docs}/{settings['suite']}.md", base or ".")
    figure = posixpath.relpath(f"{docs}/figures/{settings['suite']}_headline.svg", base or ".")
    index = posixpath.relpath(f"{docs}/index.md", base or ".")
    return (f"{README_BEGIN}\n{headline_markdown(settings, records)}\n"
            f"![Tremor-power reduction per motion and device, suite {settings['suite']}]({figure})\n\n"
            f"Every table and figure: [the `{settings['suite']}` page]({page}) and [the other suites]({index}). "
            f"Regenerated by `make results` (the benches, then `{REGENERATE}`).\n{README_END}")


def _splice(text, block, where):
    if (text.count(README_BEGIN) != 1 or text.count(README_END) != 1
            or text.index(README_BEGIN) > text.index(README_END)):
        raise ValueError(f"readme: {where} must hold one {README_BEGIN} line, then one {README_END} line")
    head, rest = text.split(README_BEGIN)
    return head + block + rest.split(README_END, 1)[1]


def result_pages(results: Iterable[str], docs: str = "docs/results", readme: str | None = "README.md",
                 headline: str | None = None, root: str | os.PathLike[str] = ".") -> dict[str, bytes]:
    """Every generated file of the docs' result pages, from the results folders alone: ``<docs>/index.md``, a
    page per suite, ``<docs>/figures/<suite>_*.svg`` and the README with its headline block between
    :data:`README_BEGIN` and :data:`README_END` filled. The same results give the same bytes.

    :param results: results folders, or folders holding them (:func:`results_folders`), relative to ``root``
    :param docs: the docs folder of the pages, relative to ``root`` (the pages' links are relative to it)
    :param readme: the README to fill, relative to ``root`` (None: none)
    :param headline: the suite whose headline goes into the README (default: ``suppress`` where it is there,
        else the first)
    :param root: the repository root the paths are relative to
    :returns: {path relative to ``root``: content}
    :raises ValueError: for a missing or invalid results folder, an unknown ``headline`` suite, or a README
        without its marker lines
    """
    import posixpath
    root = pathlib.Path(root)
    docs = posixpath.normpath(pathlib.PurePath(docs).as_posix())
    folders = results_folders(root / p for p in results)
    loaded = [(folder, *load_results(folder)) for folder in folders]
    suites = [settings["suite"] for _, settings, _ in loaded]
    if len(set(suites)) != len(suites):
        raise ValueError(f"results: each suite once, got {suites}")
    pages, entries = {}, []
    for folder, settings, records in loaded:
        figures = _figures(settings, records)
        for name, data in figures.items():
            pages[f"{docs}/figures/{name}"] = data
        label = pathlib.Path(os.path.relpath(folder, root)).as_posix()
        pages[f"{docs}/{settings['suite']}.md"] = suite_page(settings, records, figures, label).encode()
        entries.append((settings, f"{settings['suite']}.md"))
    pages[f"{docs}/index.md"] = _index_page(entries).encode()
    pages[f"{docs}/tuning.md"] = tuning_page().encode()
    if readme is not None:
        chosen = headline or ("suppress" if "suppress" in suites else suites[0])
        if chosen not in suites:
            raise ValueError(f"headline: {chosen!r} is not among the results' suites; valid: {', '.join(suites)}")
        _, settings, records = loaded[suites.index(chosen)]
        readme = pathlib.PurePath(readme).as_posix()
        text = (root / readme).read_text()
        pages[readme] = _splice(text, _readme_block(settings, records, docs, readme), readme).encode()
    return pages


def write_pages(pages: dict[str, bytes], root: str | os.PathLike[str] = ".", check: bool = False) -> list[str]:
    """Write (or, with ``check``, compare) the files of :func:`result_pages` under ``root``.

    :param pages: {path relative to ``root``: content}
    :param root: where to write them
    :param check: compare only: write nothing
    :returns: the paths whose content differs from what was there (all written unless ``check``)
    """
    root = pathlib.Path(root)
    changed = []
    for name, data in sorted(pages.items()):
        path = root / name
        if path.is_file() and path.read_bytes() == data:
            continue
        changed.append(name)
        if not check:
            path.parent.mkdir(parents=True, exist_ok=True)
            _replace(path, lambda tmp, data=data: tmp.write_bytes(data))
    return changed
