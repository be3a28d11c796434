"""``wrist-gym view``: MuJoCo's passive viewer on a running env, where a display exists.

The env steps at its control rate with a controller (default ``none``: zero torque, the person's tremor and
passive impedance only), paced to wall-clock time; the viewer shows the model MuJoCo simulates (for TAWE-v*
the exoskeleton too). Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``) :func:`view` raises
``RuntimeError`` with what to do instead (``wrist-gym export-mjcf`` and a desktop's MuJoCo viewer, or
``render_mode="rgb_array"``).
"""
from __future__ import annotations

import time
from typing import Any

from . import controllers
from .display import NO_DISPLAY, has_display
from .tasks import device_info


def view(env: Any, seconds: float | None = None, controller: str = "none") -> None:
    """Run ``env`` (a wrist-gym env) in MuJoCo's passive viewer until the window closes or ``seconds``."""
    if not has_display():
        raise RuntimeError(NO_DISPLAY)
    import mujoco.viewer
    base = env.unwrapped
    ctrl = controllers.make(controller, env)
    obs, info = env.reset(seed=0)
    ctrl.reset()
    suppress = base.task.name == "suppress"
    with mujoco.viewer.launch_passive(base.model, base.data) as handle:
        start = time.perf_counter()
        while handle.is_running() and (seconds is None or base.physics.step_index * base.dt < seconds):
            obs, _, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info) if suppress else info))
            if terminated or truncated:
                obs, info = env.reset()
                ctrl.reset()
                start = time.perf_counter()
            handle.sync()
            lag = base.physics.step_index * base.dt - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
