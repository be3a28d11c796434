"""Record episodes to rerun (``rerun-sdk``): the bodies in 3D, their poses every control step, time series.

    env = wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v1"), "episode.rrd",
                                  properties={"controller": "mpc", "seed": 0})
    ctrl = controllers.make("mpc-bmflc", env)
    env.attach_controller(ctrl)          # optional: also log its tremor estimate and its QP iterations

Geometry is logged by ``rerun-loader-mjcf`` (``MJCFLogger``) from the *compiled* ``MjModel``, so the MjSpec
edits (the person's parameters, the attached TAWE exoskeleton) are what is drawn: ``world/visual_geometries/
<body>/<geom>`` (static, with the materials' colours) attached to ``world/bodies/<body>`` (a pose per control
step, sent as columns by the loader's ``MJCFRecorder``).

Time series (timeline ``sim_time``, a duration in s), at the reset and after every step:
``plots/angles/{q1,q2,rho1,rho2}`` (rad), ``plots/error/{fe,rud}`` (rad), ``plots/tremor/{fe,rud}`` (the true
tremor torque, N·m) and ``plots/control/{fe,rud}`` (N·m). After every step only (no row at the reset):
``plots/reward/total`` and one ``plots/reward/<term>`` per ``reward_<term>`` of the info;
``plots/tremor/{fe_estimate,rud_estimate}`` (N·m) beside the true tremor where the attached controller estimates
it (:meth:`~wrist_gym.controllers.base.Controller.tremor_estimate`: the BMFLC-based ones); ``plots/qp/iterations``
where it solves a QP per step (the MPC controllers' ``iterations``). A row after a step describes that step: the
true tremor that acted over it and the estimate the controller acted on.

Recording properties: everything passed in ``properties`` (scenario, controller, seed) plus ``env_id``,
``status`` (complete / aborted) and ``steps``. A blueprint puts the 3D view beside the plots.

Writes are safe: the episode is buffered, written to ``<name>.partial`` and moved into place when the recording
is complete; an exception inside the episode still writes what was recorded, marked ``status = aborted``.
Poses and series are sent as columns (one ``send_columns`` per entity at the end), so recording costs the
episode little.
"""
from __future__ import annotations

import os
import pathlib
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium
import mujoco
import numpy as np

if TYPE_CHECKING:
    from collections.abc import Mapping

    from .controllers.base import Controller

#: series logged at the reset and after every step: group -> the names of its columns
_SERIES = {"angles": ("q1", "q2", "rho1", "rho2"), "error": ("fe", "rud"), "tremor": ("fe", "rud"),
           "control": ("fe", "rud")}
#: the plot panels of the blueprint
_PANELS = ("angles", "error", "tremor", "control", "reward", "qp")


class EpisodeRecording:
    """One rerun recording of one episode, written on close()."""

    def __init__(self, model: mujoco.MjModel, path: str | os.PathLike[str],
                 properties: Mapping[str, Any] | None = None) -> None:
        from .extras import require
        require("replay", "recording an episode (rerun)")
        import rerun as rr
        from rerun_loader_mjcf import MJCFLogger, MJCFRecorder
        self.rr = rr
        self.model = model
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.properties = dict(properties or {})
        self.geometry = MJCFLogger(model, entity_path_prefix="world")
        self.poses = MJCFRecorder(self.geometry, timeline_name="sim_time")     # its stream is set on close()
        self.times: list[float] = []
        self.series: dict[str, list[np.ndarray]] = {k: [] for k in _SERIES}
        self.step_times: list[float] = []
        self.rewards: dict[str, list[float]] = {}
        self.estimates: list[np.ndarray] = []
        self.iterations: list[float] = []
        self.closed = False

    def log_step(self, time: float, data: mujoco.MjData, info: Mapping[str, Any], reward: float | None = None,
                 tremor_estimate: np.ndarray | None = None, qp_iterations: int | None = None) -> None:
        """Buffer one row: the poses of ``data`` (kinematics computed) and the series of ``info``; ``reward``
        (and the info's ``reward_*`` terms), the controller's ``tremor_estimate`` and ``qp_iterations`` for a
        row after a step (``reward=None``: the reset's row)."""
        time = float(time)
        self.times.append(time)
        self.poses.record(data, duration=time)
        self.series["angles"].append(np.concatenate([info["angles"], info["reference"]]))
        self.series["error"].append(info["angles"] - info["reference"])
        self.series["tremor"].append(info["tremor_torque"])
        self.series["control"].append(info["applied_torque"])
        if reward is None:
            return
        n = len(self.step_times)
        self.step_times.append(time)
        terms = {"total": float(reward)}
        terms.update((key[len("reward_"):], float(value)) for key, value in info.items() if key.startswith("reward_"))
        for key, value in terms.items():
            self.rewards.setdefault(key, [np.nan] * n).append(value)
        for column in self.rewards.values():            # a term missing from this step's info: a gap
            if len(column) == n:
                column.append(np.nan)
        if tremor_estimate is not None or self.estimates:
            self.estimates.extend([np.full(2, np.nan)] * (n - len(self.estimates)))
            self.estimates.append(np.full(2, np.nan) if tremor_estimate is None else np.asarray(tremor_estimate, float))
        if qp_iterations is not None or self.iterations:
            self.iterations.extend([np.nan] * (n - len(self.iterations)))
            self.iterations.append(np.nan if qp_iterations is None else float(qp_iterations))

    def close(self, status: str = "complete") -> pathlib.Path:
        """Write the recording (``status``: complete or aborted) and move it into place; returns its path."""
        if self.closed:
            return self.path
        self.closed = True
        rr = self.rr
        import rerun.blueprint as rrb
        rec = rr.RecordingStream("wrist_gym", send_properties=True)
        blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="wrist"),
            rrb.Vertical(*(rrb.TimeSeriesView(origin=f"plots/{k}", name=k) for k in _PANELS))))
        rec.save(self.partial, default_blueprint=blueprint)
        for key, value in dict(self.properties, status=status, steps=len(self.times)).items():
            rec.send_property(key, rr.AnyValues(value=str(value)))
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_X_UP, static=True)
        if self.times:
            rec.set_time("sim_time", duration=self.times[0])
        self.geometry.log_model(recording=rec)          # static geometry (+ the model's qpos0 pose at t0)
        self.poses.recording = rec
        self.poses.flush()                              # the recorded poses (the reset's row overrides qpos0's)
        if self.times:
            times = rr.TimeColumn("sim_time", duration=np.asarray(self.times))
            for group, names in _SERIES.items():
                values = np.asarray(self.series[group])
                for j, name in enumerate(names):
                    rec.send_columns(f"plots/{group}/{name}", indexes=[times],
                                     columns=rr.Scalars.columns(scalars=values[:, j]))
        if self.step_times:
            steps = rr.TimeColumn("sim_time", duration=np.asarray(self.step_times))
            for key, values in self.rewards.items():
                rec.send_columns(f"plots/reward/{key}", indexes=[steps], columns=rr.Scalars.columns(scalars=values))
            if self.estimates:
                estimates = np.asarray(self.estimates)
                for j, name in enumerate(("fe", "rud")):
                    rec.send_columns(f"plots/tremor/{name}_estimate", indexes=[steps],
                                     columns=rr.Scalars.columns(scalars=estimates[:, j]))
            if self.iterations:
                rec.send_columns("plots/qp/iterations", indexes=[steps],
                                 columns=rr.Scalars.columns(scalars=np.asarray(self.iterations)))
        rec.flush()
        rec.disconnect()
        os.replace(self.partial, self.path)
        return self.path


class RerunRecorder(gymnasium.Wrapper):
    """A Gymnasium wrapper writing each episode to a rerun recording.

    The first episode goes to ``path``; later ones to ``<stem>-<n>.rrd`` beside it. Each recording is finished
    at the next reset, at close(), or when an exception escapes step() (then marked aborted and re-raised).
    ``controller`` (or :meth:`attach_controller`, since a controller is usually made on the wrapped env): the
    controller acting on this env, whose tremor estimate and QP iterations are logged beside the env's series.
    """

    def __init__(self, env: gymnasium.Env, path: str | os.PathLike[str],
                 properties: Mapping[str, Any] | None = None, controller: Controller | None = None) -> None:
        super().__init__(env)
        self.base_path = pathlib.Path(path)
        self.properties = dict(properties or {})
        self.controller = controller
        self.episode = 0
        self.recording: EpisodeRecording | None = None
        self.paths: list[pathlib.Path] = []

    def attach_controller(self, controller: Controller | None) -> None:
        """Log ``controller``'s tremor estimate (where it has one) and QP iterations (MPC) from the next step on."""
        self.controller = controller

    def _path(self) -> pathlib.Path:
        if self.episode == 0:
            return self.base_path
        return self.base_path.with_name(f"{self.base_path.stem}-{self.episode}{self.base_path.suffix}")

    def _finish(self, status: str = "complete") -> None:
        if self.recording is not None:
            recording, self.recording = self.recording, None      # finished even if writing it fails
            self.episode += 1
            self.paths.append(recording.close(status))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        self._finish()
        obs, info = self.env.reset(seed=seed, options=options)
        unwrapped = self.env.unwrapped
        props = dict(self.properties, env_id=unwrapped.spec.id if unwrapped.spec else type(unwrapped).__name__)
        if seed is not None:
            props.setdefault("seed", seed)
        if self.controller is not None:
            props.setdefault("controller", self.controller.name)
        self.recording = EpisodeRecording(unwrapped.model, self._path(), props)
        mujoco.mj_kinematics(unwrapped.model, unwrapped.data)
        self.recording.log_step(info["time"], unwrapped.data, info)
        return obs, info

    def _controller_terms(self) -> tuple[np.ndarray | None, int | None]:
        """The attached controller's tremor estimate and QP iterations for the action about to be applied."""
        ctrl = self.controller
        if ctrl is None:
            return None, None
        iterations = getattr(ctrl, "iterations", None)
        return ctrl.tremor_estimate(), (int(iterations[-1]) if iterations else None)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self.recording is None:                  # checked before stepping: the env is left untouched
            raise RuntimeError("RerunRecorder.step() without a recording in progress: the episode's recording was "
                               "finished (an earlier step raised, or close() was called); call reset() first")
        try:
            estimate, iterations = self._controller_terms()
            obs, reward, terminated, truncated, info = self.env.step(action)
            unwrapped = self.env.unwrapped
            mujoco.mj_kinematics(unwrapped.model, unwrapped.data)
            self.recording.log_step(info["time"], unwrapped.data, info, reward=float(reward),
                                    tremor_estimate=estimate, qp_iterations=iterations)
        except BaseException:
            self._finish("aborted")
            raise
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        self._finish()
        super().close()
