"""From ideal to realistic, one factor at a time: what each controller loses to each imperfection.

    python -m studies.degradation [--seconds 4] [--seeds 0 1] [--jobs 2] [--out studies/figures]

For both envs and both tasks, hold at (0, 0), each controller's tremor-power reduction (dB, against no control
/ no device with the same tremor and seed; ``wrist_gym.benchmarks.metrics``) under:

* ``ideal``: the papers' idealisation — the multisine Parkinsonian tremor on BMFLC's grid (``spacing="grid"``),
  ideal sensors, actuator and cuff, the controllers built on the patient's true model;
* one factor made realistic at a time: ``tremor`` (narrow-band stochastic Parkinsonian), ``sensors``,
  ``actuator``, ``cuff`` (``wrist_gym.devices`` realistic presets), ``model`` (the nominal population model);
* ``all`` of them together (the suppress suite's conditions).

Prints the markdown table and writes ``degradation.png`` (grouped bars).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import pathlib
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping, Sequence
    from typing import Any

CONDITIONS = ("ideal", "tremor", "sensors", "actuator", "cuff", "model", "all")
ASSIST = ("pd", "pd-bmflc", "computed-torque", "mpc", "mpc-bmflc", "smc")
SUPPRESS = ("damping", "bmflc", "pd-lowpass", "mpc-bmflc")
#: the current ids (wrist_gym.CURRENT_IDS), by (task, device)
ENVS = {("assist", "Wrist"): "WristGym/Wrist-v2", ("assist", "TAWE"): "WristGym/TAWE-v2",
        ("suppress", "Wrist"): "WristGym/WristSuppress-v1", ("suppress", "TAWE"): "WristGym/TAWESuppress-v1"}


def condition_kwargs(condition: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(env kwargs, controller kwargs) of a condition."""
    realistic = {"tremor", "sensors", "actuator", "cuff", "model"} if condition == "all" else {condition}
    env = {"tremor": "narrowband-parkinsonian"} if "tremor" in realistic else \
        {"tremor": "parkinsonian", "tremor_kwargs": {"spacing": "grid"}}
    for part in ("sensors", "actuator", "cuff"):
        if part in realistic:
            env[part] = "realistic"
    return env, ({"plant_model": "nominal"} if "model" in realistic else {})


def episode(task: tuple[Any, ...]) -> tuple[tuple[Any, ...], float, bool]:
    import gymnasium

    import wrist_gym
    from wrist_gym import controllers
    from wrist_gym.controllers.rollout import rollout

    from wrist_gym.benchmarks.metrics import band_power, tremor_band
    env_id, controller, condition, seed, seconds = task
    env_kwargs, ctrl_kwargs = condition_kwargs(condition)
    if controller == "none":                    # the reference: no device at all
        env_kwargs = {k: v for k, v in env_kwargs.items() if k not in ("sensors", "actuator", "cuff")}
        ctrl_kwargs = {}
    env = gymnasium.make(env_id, reference="hold", episode_seconds=seconds, **env_kwargs)
    ctrl = controllers.make(controller, env, **ctrl_kwargs)
    run = rollout(env, ctrl, seed=seed, fields={"angles": "angles"}, name=controller)
    angles, ended = run.log["angles"], run.ended_early
    fs = 1.0 / env.unwrapped.control_dt
    power = band_power(angles[int(fs):], fs, tremor_band(env_kwargs["tremor"])) if len(angles) > 2 * fs else np.nan
    return task, power, ended


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="episode length (s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", default="studies/figures", help="folder for degradation.png")
    args = parser.parse_args(argv)
    tasks = []
    for (task_name, env_name), env_id in ENVS.items():
        names = ASSIST if task_name == "assist" else SUPPRESS
        for seed in args.seeds:
            for condition in CONDITIONS:
                tasks += [(env_id, name, condition, seed, args.seconds) for name in ("none",) + names]
    from tqdm import tqdm
    results = {}
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        for task, power, ended in tqdm(pool.map(episode, tasks), total=len(tasks), desc="degradation"):
            results[task[:4]] = (power, ended)
    rows = {}
    for (task_name, env_name), env_id in ENVS.items():
        for name in ASSIST if task_name == "assist" else SUPPRESS:
            values = []
            for condition in CONDITIONS:
                dbs = []
                for seed in args.seeds:
                    power, ended = results[(env_id, name, condition, seed)]
                    base, _ = results[(env_id, "none", condition, seed)]
                    dbs.append(np.nan if ended else 10 * np.log10(base / power))
                values.append(float(np.mean(dbs)))
            rows[(task_name, env_name, name)] = values
    print("| task | env | controller | " + " | ".join(CONDITIONS) + " |")
    print("|---|---|---|" + "---|" * len(CONDITIONS))
    for (task_name, env_name, name), values in rows.items():
        cells = " | ".join("ended early" if np.isnan(v) else f"{v:.1f}" for v in values)
        print(f"| {task_name} | {env_name} | {name} | {cells} |")
    plot(rows, pathlib.Path(args.out))


def plot(rows: Mapping[tuple[str, str, str], Sequence[float]], out: str | os.PathLike[str]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    palette = ["#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00"]   # Okabe-Ito
    panels = sorted({(t, e) for t, e, _ in rows}, key=lambda p: (p[0] != "assist", p[1]))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.6 * len(panels)), sharey=True)
    for ax, (task_name, env_name) in zip(np.atleast_1d(axes), panels):
        names = [n for t, e, n in rows if (t, e) == (task_name, env_name)]
        width = 0.8 / len(CONDITIONS)
        for c, condition in enumerate(CONDITIONS):
            values = [rows[(task_name, env_name, n)][c] for n in names]
            x = np.arange(len(names)) + (c - len(CONDITIONS) / 2 + 0.5) * width
            ax.bar(x, np.nan_to_num(values), width, color=palette[c],
                   label=condition if ax is np.atleast_1d(axes)[0] else None)
            for xi, v in zip(x, values):        # an episode that ended early has no spectrum: marked ×
                if np.isnan(v):
                    ax.plot(xi, 1.0, marker="x", color=palette[c], ms=7, mew=2)
        ax.set_xticks(np.arange(len(names)), names)
        ax.set_ylabel("tremor reduction [dB]")
        ax.set_title(f"{task_name} task, {env_name}: hold under Parkinsonian tremor", fontsize=10)
        ax.axhline(0, color="k", lw=0.5)
    fig.legend(title="made realistic\n(× ended early)", loc="center right", fontsize=8)
    fig.tight_layout(rect=(0, 0, 0.87, 1))
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "degradation.png", dpi=110)
    plt.close(fig)
    import json
    (out / "degradation.json").write_text(json.dumps({"conditions": CONDITIONS, "rows": [
        {"task": t, "env": e, "controller": n, "reduction_db": v} for (t, e, n), v in rows.items()]}, indent=1))
    print(f"figure: {(out / 'degradation.png').resolve()}")


if __name__ == "__main__":
    main()
