"""Demo: the ellipsoidal wrist tracking Eq. 33 under the computed-torque law of Eq. 25 (paper Figs. 6-7).

    python -m wrist_gym.demo --out out/demo [--seconds 4] [--joint ellipsoidal]

Writes ``fig6_tracking.png`` (q against the reference, θz and q_d over time) and ``fig7_fixed_points.png``
(the maps of θz and q_d over (q1, q2) of Eq. 28, with the reference path) into ``--out``.
"""
from __future__ import annotations

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import JOINT_TYPES, Wrist, kinematics  # noqa: E402
from .controllers.computed_torque import computed_torque  # noqa: E402
from .voluntary import Eq33Reference  # noqa: E402

CONTROL_DT = 0.002


def track_eq33(joint: str, seconds: float):
    """Simulate the paper's control test; returns a dict of time series (SI units)."""
    wrist = Wrist(joint, gravity=False)            # the paper's simulation has no gravity
    model = wrist.reference_model()
    reference = Eq33Reference()
    substeps = int(round(CONTROL_DT / wrist.timestep))
    steps = int(round(seconds / CONTROL_DT))
    rho0, drho0, _ = reference(0.0)
    wrist.set_angles(*rho0, *drho0)                # start on the reference, as the paper's Fig. 6
    log = {k: np.empty((steps, n)) for k, n in (("q", 2), ("rho", 2), ("theta_z", 1), ("q_d", 3), ("u", 2))}
    log["t"] = np.arange(steps) * CONTROL_DT
    for i, t in enumerate(log["t"]):
        q, dq = wrist.angles(), wrist.velocities()
        rho, drho, ddrho = reference(t)
        u = computed_torque(model, q, dq, rho, drho, ddrho, kp=1.0, kd=1.0, gravity_compensation=False)
        log["q"][i], log["rho"][i], log["u"][i] = q, rho, u
        log["theta_z"][i], log["q_d"][i] = wrist.twist(), wrist.centre()
        wrist.apply_torque(*u)
        wrist.step(substeps)
    return log


def plot_tracking(log, path):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    labels = ("$q_1$ (FE)", "$q_2$ (RUD)")
    for k in range(2):
        ax = axes[0, k]
        ax.plot(log["t"], np.degrees(log["q"][:, k]), label="wrist")
        ax.plot(log["t"], np.degrees(log["rho"][:, k]), "--", label="reference (Eq. 33)")
        ax.set_ylabel(f"{labels[k]} [deg]")
        ax.legend(loc="upper right", fontsize=8)
    axes[1, 0].plot(log["t"], np.degrees(log["theta_z"][:, 0]))
    axes[1, 0].set_ylabel(r"$\theta_z$ [deg]")
    for k, name in enumerate("xyz"):
        axes[1, 1].plot(log["t"], 1e3 * log["q_d"][:, k], label=f"$q_{name}$")
    axes[1, 1].set_ylabel("$q_d$ [mm]")
    axes[1, 1].legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Ellipsoidal wrist tracking Eq. 33 with Eq. 25 (Kp = Kd = I) — paper Fig. 6")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fixed_points(log, semi_axes, c0, kc, path):
    q1, q2 = np.meshgrid(np.radians(np.linspace(-75, 75, 121)), np.radians(np.linspace(-45, 25, 81)))
    theta_z = kinematics.twist_eq5(q1, q2)
    centre = kinematics.centre_eq28(q1, q2, c0, kc)
    maps = [(np.degrees(theta_z), r"$\theta_{z,0}$ [deg]")] + \
        [(1e3 * centre[k], f"$q_{{d,{n}}}$ [mm]") for k, n in enumerate("xyz")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, (values, title) in zip(axes.ravel(), maps):
        mesh = ax.pcolormesh(np.degrees(q1), np.degrees(q2), values, shading="auto", cmap="viridis")
        fig.colorbar(mesh, ax=ax)
        ax.plot(np.degrees(log["rho"][:, 0]), np.degrees(log["rho"][:, 1]), "r-", lw=1)
        ax.set_title(title)
        ax.set_xlabel(r"$q_1 = \theta_y$ [deg]")
        ax.set_ylabel(r"$q_2 = \theta_x$ [deg]")
    fig.suptitle("Fixed points of Eq. 28 over the ROM, reference path in red — paper Fig. 7")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/demo", help="output folder for the PNGs (created)")
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated time (s)")
    parser.add_argument("--joint", default="ellipsoidal", choices=JOINT_TYPES)
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = track_eq33(args.joint, args.seconds)
    wrist = Wrist(args.joint)
    figures = [out / "fig6_tracking.png", out / "fig7_fixed_points.png"]
    plot_tracking(log, figures[0])
    plot_fixed_points(log, wrist.params.semi_axes, wrist.params.c0, wrist.params.kc, figures[1])
    after_1s = log["t"] >= 1.0
    error = np.degrees(np.abs(log["q"][after_1s] - log["rho"][after_1s]).max())
    print(f"{args.joint}: tracked Eq. 33 for {args.seconds:g} s; max |q - rho| after 1 s = {error:.2f} deg; "
          f"max |theta_z| = {np.degrees(np.abs(log['theta_z']).max()):.2f} deg")
    for path in figures:
        print(f"wrote {path.resolve()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
