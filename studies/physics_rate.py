"""mj_step rate of every wrist variant (default options), one core.

    python -m studies.physics_rate [--steps 20000]

The wrist is held by a PD torque (updated every 2 ms, as the environments do) so that the run stays in the
ROM; the rate counts physics steps only, with the controller's Python in a separate column.
"""
from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wrist_gym import JOINT_TYPES, Wrist

if TYPE_CHECKING:
    from collections.abc import Sequence


def physics_rate(joint: str, steps: int) -> dict:
    wrist = Wrist(joint)
    wrist.set_angles(0.3, -0.1, 1.0, 0.5)
    substeps = int(round(0.002 / wrist.timestep))
    physics = 0.0
    start = time.perf_counter()
    for _ in range(steps // substeps):
        q, dq = wrist.angles(), wrist.velocities()
        wrist.apply_torque(*(-5.0 * q - 0.2 * dq))
        t0 = time.perf_counter()
        mujoco.mj_step(wrist.model, wrist.data, nstep=substeps)
        physics += time.perf_counter() - t0
    total = time.perf_counter() - start
    n = (steps // substeps) * substeps
    return {"joint": joint, "nv": wrist.model.nv, "neq": wrist.model.neq, "steps_per_s": n / physics,
            "us_per_step": 1e6 * physics / n, "realtime_factor": n * wrist.timestep / physics,
            "loop_overhead": total / physics - 1.0}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args(argv)
    print(f"{'joint':18s} {'nv':>3s} {'neq':>4s} {'steps/s':>9s} {'us/step':>8s} {'x realtime':>10s}")
    for joint in JOINT_TYPES:
        r = physics_rate(joint, args.steps)
        print(f"{r['joint']:18s} {r['nv']:3d} {r['neq']:4d} {r['steps_per_s']:9.0f} {r['us_per_step']:8.1f} "
              f"{r['realtime_factor']:10.1f}")


if __name__ == "__main__":
    main()
