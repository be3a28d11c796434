"""Record episodes to rerun (``rerun-sdk``): the bodies in 3D, their poses every control step, time series.

    env = wrist_gym.RerunRecorder(gymnasium.make("WristGym/Wrist-v0"), "episode.rrd",
                                  properties={"controller": "mpc", "seed": 0})

Entities: ``world/<body>`` (a pose per control step) with its geoms as static children drawn from the compiled
MuJoCo model (boxes, capsules, cylinders, ellipsoids: the carpal ellipsoid, forearm, palm, focal rods, exo
links), ``plots/angles/{q1,q2,rho1,rho2}`` (rad), ``plots/error/{fe,rud}`` (rad), ``plots/tremor/{fe,rud}`` and
``plots/control/{fe,rud}`` (N·m). Time is the simulation time (timeline ``sim_time``, a duration in s).
Recording properties: everything passed in ``properties`` (scenario, controller, seed) plus ``env_id``,
``status`` (complete / aborted) and ``steps``. A blueprint puts the 3D view beside the plots.

Geometry is written from the compiled model rather than with ``rerun-loader-mjcf``: our models exist as
MjSpec edits of the MJCF (parameters, the attached exoskeleton), which a loader of MJCF files cannot see.

Writes are safe: the episode is buffered, written to ``<name>.partial`` and moved into place when the recording
is complete; an exception inside the episode still writes what was recorded, marked ``status = aborted``.
Poses and series are sent as columns (one ``send_columns`` per entity at the end), so recording costs the
episode little.
"""
from __future__ import annotations

import os
import pathlib

import gymnasium
import mujoco
import numpy as np

_SERIES = {"angles": ("q1", "q2", "rho1", "rho2"), "error": ("fe", "rud"), "tremor": ("fe", "rud"),
           "control": ("fe", "rud")}


def _geom_archetype(rr, model, geom):
    kind, size = model.geom_type[geom], model.geom_size[geom]
    color = (np.clip(model.geom_rgba[geom], 0, 1) * 255).astype(np.uint8)
    g = mujoco.mjtGeom
    if kind == g.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color])
    if kind == g.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color])
    if kind == g.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color])
    if kind == g.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
    if kind == g.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color])
    return None


class EpisodeRecording:
    """One rerun recording of one episode, written on close()."""

    def __init__(self, model: mujoco.MjModel, path, properties: dict | None = None):
        from .extras import require
        require("replay", "recording an episode (rerun)")
        import rerun as rr
        self.rr = rr
        self.model = model
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.properties = dict(properties or {})
        self.bodies = sorted({int(model.geom_bodyid[g]) for g in range(model.ngeom) if model.geom_bodyid[g] > 0})
        self.times, self.poses, self.series = [], [], {k: [] for k in _SERIES}
        self.closed = False

    def log_step(self, time, data, info):
        self.times.append(float(time))
        self.poses.append(np.concatenate([data.xpos[self.bodies].ravel(), data.xmat[self.bodies].ravel()]))
        self.series["angles"].append(np.concatenate([info["angles"], info["reference"]]))
        self.series["error"].append(info["angles"] - info["reference"])
        self.series["tremor"].append(info["tremor_torque"])
        self.series["control"].append(info["applied_torque"])

    def close(self, status="complete"):
        if self.closed:
            return self.path
        self.closed = True
        rr = self.rr
        import rerun.blueprint as rrb
        rec = rr.RecordingStream("wrist_gym", send_properties=True)
        blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="wrist"),
            rrb.Vertical(*(rrb.TimeSeriesView(origin=f"plots/{k}", name=k) for k in _SERIES))))
        rec.save(self.partial, default_blueprint=blueprint)
        for key, value in dict(self.properties, status=status, steps=len(self.times)).items():
            rec.send_property(key, rr.AnyValues(value=str(value)))
        m = self.model
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_X_UP, static=True)
        for geom in range(m.ngeom):
            archetype = _geom_archetype(rr, m, geom)
            if archetype is None or m.geom_group[geom] > 3:
                continue
            body = int(m.geom_bodyid[geom])
            name = m.geom(geom).name or f"geom{geom}"
            parent = "world/static" if body == 0 else f"world/{m.body(body).name}"
            quat = m.geom_quat[geom]
            rec.log(f"{parent}/{name}", rr.Transform3D(translation=m.geom_pos[geom],
                                                      quaternion=rr.Quaternion(xyzw=[*quat[1:], quat[0]])), static=True)
            rec.log(f"{parent}/{name}", archetype, static=True)
        if self.times:
            times = rr.TimeColumn("sim_time", duration=np.asarray(self.times))
            poses = np.asarray(self.poses)
            n = len(self.bodies)
            for i, body in enumerate(self.bodies):
                rec.send_columns(f"world/{m.body(body).name}", indexes=[times],
                                 columns=rr.Transform3D.columns(translation=poses[:, 3 * i:3 * i + 3],
                                                                mat3x3=poses[:, 3 * n + 9 * i:3 * n + 9 * i + 9]))
            for group, names in _SERIES.items():
                values = np.asarray(self.series[group])
                for j, name in enumerate(names):
                    rec.send_columns(f"plots/{group}/{name}", indexes=[times],
                                     columns=rr.Scalars.columns(scalars=values[:, j]))
        rec.flush()
        rec.disconnect()
        os.replace(self.partial, self.path)
        return self.path


class RerunRecorder(gymnasium.Wrapper):
    """A Gymnasium wrapper writing each episode to a rerun recording.

    The first episode goes to ``path``; later ones to ``<stem>-<n>.rrd`` beside it. Each recording is finished
    at the next reset, at close(), or when an exception escapes step() (then marked aborted and re-raised).
    """

    def __init__(self, env, path, properties: dict | None = None):
        super().__init__(env)
        self.base_path = pathlib.Path(path)
        self.properties = dict(properties or {})
        self.episode = 0
        self.recording = None
        self.paths = []

    def _path(self):
        if self.episode == 0:
            return self.base_path
        return self.base_path.with_name(f"{self.base_path.stem}-{self.episode}{self.base_path.suffix}")

    def _finish(self, status="complete"):
        if self.recording is not None:
            recording, self.recording = self.recording, None      # finished even if writing it fails
            self.episode += 1
            self.paths.append(recording.close(status))

    def reset(self, *, seed=None, options=None):
        self._finish()
        obs, info = self.env.reset(seed=seed, options=options)
        unwrapped = self.env.unwrapped
        props = dict(self.properties, env_id=unwrapped.spec.id if unwrapped.spec else type(unwrapped).__name__)
        if seed is not None:
            props.setdefault("seed", seed)
        self.recording = EpisodeRecording(unwrapped.wrist.model, self._path(), props)
        mujoco.mj_forward(unwrapped.wrist.model, unwrapped.wrist.data)
        self.recording.log_step(info["time"], unwrapped.wrist.data, info)
        return obs, info

    def step(self, action):
        if self.recording is None:                  # checked before stepping: the env is left untouched
            raise RuntimeError("RerunRecorder.step() without a recording in progress: the episode's recording was "
                               "finished (an earlier step raised, or close() was called); call reset() first")
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
            unwrapped = self.env.unwrapped
            mujoco.mj_kinematics(unwrapped.wrist.model, unwrapped.wrist.data)
            self.recording.log_step(info["time"], unwrapped.wrist.data, info)
        except BaseException:
            self._finish("aborted")
            raise
        return obs, reward, terminated, truncated, info

    def close(self):
        self._finish()
        super().close()
