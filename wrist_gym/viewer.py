"""``wrist-gym view``: MuJoCo's passive viewer on a running env, where a display exists.

The env steps at its control rate with a controller (default ``none``: zero torque, the person's tremor and
passive impedance only), paced to wall-clock time; the viewer shows the model MuJoCo simulates (for TAWE-v*
the exoskeleton too). Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``) :func:`view` raises
``RuntimeError`` with what to do instead (``wrist-gym export-mjcf`` and a desktop's MuJoCo viewer, or
``render_mode="rgb_array"``).
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any


def has_display() -> bool:
    """Whether a window can be opened here (an X11 or Wayland display; macOS and Windows always)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


NO_DISPLAY = ("wrist-gym view needs a display (DISPLAY or WAYLAND_DISPLAY is not set here). On a headless "
              "machine: `wrist-gym export-mjcf --env ID --out model.xml` and open the file with "
              "`python -m mujoco.viewer --mjcf model.xml` on a desktop, or render frames with "
              "gymnasium.make(ID, render_mode='rgb_array') and MUJOCO_GL=egl.")


def view(env: Any, seconds: float | None = None, controller: str = "none") -> None:
    """Run ``env`` (a wrist-gym env) in MuJoCo's passive viewer until the window closes or ``seconds``."""
    if not has_display():
        raise RuntimeError(NO_DISPLAY)
    import mujoco.viewer

    from . import controllers
    from .tasks import device_info
    base = env.unwrapped
    ctrl = controllers.make(controller, env)
    obs, info = env.reset(seed=0)
    ctrl.reset()
    suppress = base.task.name == "suppress"
    with mujoco.viewer.launch_passive(base.model, base.data) as handle:
        start = time.perf_counter()
        while handle.is_running() and (seconds is None or base._step_index * base.dt < seconds):
            obs, _, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info) if suppress else info))
            if terminated or truncated:
                obs, info = env.reset()
                ctrl.reset()
                start = time.perf_counter()
            handle.sync()
            lag = base._step_index * base.dt - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
