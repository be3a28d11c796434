"""``WristGym/Wrist-v0``: a person's wrist following a voluntary motion while a tremor shakes it, and the
exoskeleton's torques on (FE, RUD) fighting the tremor without fighting the person.

## Action space

``Box(low=(-flexion, -ulnar), high=(extension, radial), dtype=float64)``, N·m, generalized torques on
(q1, q2). Defaults are the MPC paper's limits: flexion 12, extension 7, radial 11, ulnar 9.5 N·m (q1 < 0 is
flexion, q2 < 0 ulnar deviation). Out-of-range actions are clipped to the box (``info["applied_torque"]``
is what acted); a NaN or infinite action raises ``ValueError``.

| Num | Action                      | Min    | Max   | Unit |
|-----|-----------------------------|--------|-------|------|
| 0   | exoskeleton torque on FE q1 | -12.0  | 7.0   | N·m  |
| 1   | exoskeleton torque on RUD q2| -9.5   | 11.0  | N·m  |

## Observation space

``Box(-inf, inf, (8,), float64)``; angles and velocities carry ``obs_noise`` (Gaussian, std in rad and rad/s).

| Num | Observation                       | Unit  |
|-----|-----------------------------------|-------|
| 0   | q1, FE angle (extension > 0)      | rad   |
| 1   | q2, RUD angle (radial > 0)        | rad   |
| 2   | q̇1                               | rad/s |
| 3   | q̇2                               | rad/s |
| 4   | ρ1, voluntary FE reference        | rad   |
| 5   | ρ2, voluntary RUD reference       | rad   |
| 6   | ρ̇1                               | rad/s |
| 7   | ρ̇2                               | rad/s |

## Rewards

The MPC paper's stage cost, negated, on the true (noise-free) state after the step:
``reward_tracking = −Σ Q_i e_i²`` with e = (q − ρ, q̇ − ρ̇), Q = ``tracking_weights`` = (200, 1000, 0.1, 0.1);
``reward_effort = −Σ R_i u_i²`` with u the applied torque, R = ``effort_weights`` = (0.4, 0.4).
``reward = reward_tracking + reward_effort``.

## Episode end

Truncation after ``episode_seconds``; termination when q leaves the ROM (FE ±75°, RUD −45°..25°) by more than
``termination_margin`` rad; a diverging simulation (MuJoCo's bad-acceleration/velocity/position warnings, its
bad-control warning (an input above 1e10 that MuJoCo zeroes), a non-finite state, or a constraint residual
above 1 mm) truncates with ``info["unstable"] = True``.

## Info

``reward_tracking``, ``reward_effort``, ``tremor_torque`` (the true tremor, for metrics only),
``reference``, ``reference_velocity``, ``applied_torque`` (all (2,) in (FE, RUD) order), ``angles`` and
``velocities`` (true state), ``limit_violation`` (state outside the ROM or |q̇| > 270°/s), ``unstable``, ``time``.

## Arguments

``joint``, ``hand`` and model parameters (``c0``, ``kc``, ``l0``, ``m``, ``phi0``, ``kphi``, ``com``,
``inertia``, ``gravity``) go to :class:`wrist_gym.Wrist`; ``tremor`` / ``tremor_kwargs``
(:mod:`wrist_gym.tremor`), ``reference`` / ``reference_kwargs`` (:mod:`wrist_gym.voluntary`),
``control_hz`` (500), ``sim_dt`` (0.001 s, must divide the control period), ``episode_seconds`` (10),
``torque_limits`` (dict: flexion, extension, radial, ulnar), ``obs_noise`` (std, a number or
(angle, velocity)), ``tracking_weights``, ``effort_weights``, ``reset_noise_scale`` (uniform noise on the initial
angles, rad), ``termination_margin``, ``render_mode``, ``width``, ``height``, ``camera_name``.

Every numeric setting is checked at construction (finite, in range; the ``ValueError`` names it), and every
size is bounded: at most ``MAX_FRAME_SKIP`` = 1000 physics steps per control step, ``width`` and ``height`` at
most ``MAX_RENDER_SIZE`` = 8192, and the bounds of the device models (:mod:`wrist_gym.devices`), the person
(:mod:`wrist_gym.person`), tremor and reference (``n_components``).
Tremor and reference are evaluated in blocks of ``BLOCK_STEPS`` control steps as the episode runs, so reset
time and memory do not depend on ``episode_seconds``. The env survives ``copy.deepcopy`` and pickling
(views into MjData are re-bound), e.g. ``SubprocVecEnv([lambda: env])`` with a pre-built env.
"""
from __future__ import annotations

import math

from typing import Any
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from .. import validation
from ..devices import Actuator, Cuff, Sensors
from ..display import has_display
from ..tasks import make_task
from ..tremor import make_tremor
from ..voluntary import Onset, make_reference
from ..wrist import Wrist

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

ROM_LOW = np.radians([-75.0, -45.0])        # flexion, ulnar (MPC paper)
ROM_HIGH = np.radians([75.0, 25.0])         # extension, radial
VELOCITY_LIMIT = 1.5 * math.pi              # 270 °/s
DEFAULT_TORQUE_LIMITS = {"flexion": 12.0, "extension": 7.0, "radial": 11.0, "ulnar": 9.5}
CONSTRAINT_DIVERGENCE = 1e-3                # m or rad: an equality residual this large means the solver broke
_BAD_WARNINGS = [int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQVEL),
                 int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADCTRL)]
#: control steps of tremor and reference evaluated at a time (16 s at 500 Hz)
BLOCK_STEPS = 8192
#: the first block of an episode (then doubling up to BLOCK_STEPS): a reset evaluates 0.13 s, not 16 s
FIRST_BLOCK_STEPS = 64
#: the free camera's view when ``camera_name=None`` and ``camera_id=None`` (Gymnasium v5's default_camera_config)
DEFAULT_CAMERA_CONFIG = {"distance": 0.6, "azimuth": 90.0, "elevation": -15.0, "lookat": np.array([0.0, 0.0, 0.06])}
#: the most physics steps per control step (``1 / (control_hz · sim_dt)``)
MAX_FRAME_SKIP = 1000
#: the largest render ``width`` and ``height``, pixels
MAX_RENDER_SIZE = 8192
#: keys of ``reset(options=...)``; the seeds are the suppress task's
RESET_OPTIONS = ("angles", "velocities", "tremor_seed", "intent_seed")


def torque_box(limits: dict | None) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the action box from magnitudes {flexion, extension, radial, ulnar} in N·m."""
    limits = dict(DEFAULT_TORQUE_LIMITS, **(limits or {}))
    unknown = sorted(set(limits) - set(DEFAULT_TORQUE_LIMITS))
    if unknown:
        raise ValueError(f"unknown torque limit(s) {unknown}; valid: {', '.join(DEFAULT_TORQUE_LIMITS)}")
    for key, value in limits.items():
        validation.number(f"torque_limits[{key!r}]", value, low=0.0, low_open=True, unit="a magnitude in N·m")
    return (np.array([-limits["flexion"], -limits["ulnar"]]), np.array([limits["extension"], limits["radial"]]))


RENDER_MODES = ("human", "rgb_array", "depth_array")


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The named cameras of a model (what ``camera_name`` accepts)."""
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"<unnamed {i}>" for i in range(model.ncam)]


class WristEnv(gymnasium.Env, EzPickle):
    """The forearm-wrist-hand under a tremor, with the exoskeleton's torques on (FE, RUD) as the action (see the
    module docstring for spaces, reward, episode end and kwargs)."""

    #: "human" is declared only where a window can open (check_env renders every declared mode; without a
    #: display GLFW aborts the process): see :func:`wrist_gym.display.has_display`
    metadata = {"render_modes": (["human"] if has_display() else []) + ["rgb_array", "depth_array"],
                "render_fps": 500}
    exo = None

    def __init__(self, joint: str = "ellipsoidal", hand: str = "paper", tremor: str = "parkinsonian",
                 tremor_kwargs: dict | None = None, reference: str = "hold", reference_kwargs: dict | None = None,
                 control_hz: float = 500.0, sim_dt: float = 0.001, episode_seconds: float = 10.0,
                 torque_limits: dict | None = None, obs_noise: float = 0.0,
                 tracking_weights: Sequence[float] = (200.0, 1000.0, 0.1, 0.1),
                 effort_weights: Sequence[float] = (0.4, 0.4), reset_noise_scale: float = 0.01,
                 termination_margin: float = 0.2, render_mode: str | None = None, width: int = 640, height: int = 480,
                 camera_name: str | None = "side", task: str = "assist",
                 tremor_weights: Sequence[float] = (1000.0, 1000.0), resistance_weights: Sequence[float] = (4.0, 4.0),
                 person_kwargs: dict | None = None, intent_onset: float = 1.0,
                 sensors: str | Mapping[str, Any] | None = "ideal", actuator: str | Mapping[str, Any] | None = "ideal",
                 cuff: str | Mapping[str, Any] | None = "ideal", camera_id: int | None = None,
                 default_camera_config: dict | None = None, **model_params: Any) -> None:
        EzPickle.__init__(self, joint=joint, hand=hand, tremor=tremor, tremor_kwargs=tremor_kwargs,
                          reference=reference, reference_kwargs=reference_kwargs, control_hz=control_hz,
                          sim_dt=sim_dt, episode_seconds=episode_seconds, torque_limits=torque_limits,
                          obs_noise=obs_noise, tracking_weights=tracking_weights, effort_weights=effort_weights,
                          reset_noise_scale=reset_noise_scale, termination_margin=termination_margin,
                          render_mode=render_mode, width=width, height=height, camera_name=camera_name, task=task,
                          tremor_weights=tremor_weights, resistance_weights=resistance_weights,
                          person_kwargs=person_kwargs, intent_onset=intent_onset, sensors=sensors,
                          actuator=actuator, cuff=cuff, camera_id=camera_id,
                          default_camera_config=default_camera_config, **model_params)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {', '.join(RENDER_MODES)} (human needs a "
                             f"display)")
        validation.number("control_hz", control_hz, low=0.0, low_open=True, unit="Hz")
        validation.number("sim_dt", sim_dt, low=0.0, low_open=True, unit="s")
        substeps = round(1.0 / (control_hz * sim_dt))
        if substeps < 1 or abs(substeps * sim_dt * control_hz - 1.0) > 1e-9:
            raise ValueError(f"sim_dt={sim_dt} s must divide the control period 1/control_hz={1 / control_hz} s")
        if substeps > MAX_FRAME_SKIP:
            raise ValueError(f"sim_dt={sim_dt} s gives {substeps} physics steps per control period "
                             f"1/control_hz={1 / control_hz:g} s; at most {MAX_FRAME_SKIP} (MAX_FRAME_SKIP): raise "
                             f"sim_dt or control_hz")
        validation.number("episode_seconds", episode_seconds, low=0.0, low_open=True, unit="s")
        if round(episode_seconds * control_hz) < 1:
            raise ValueError(f"episode_seconds={episode_seconds!r} is shorter than one control step "
                             f"(1/control_hz = {1 / control_hz:g} s); valid: episode_seconds >= {1 / control_hz:g}")
        for name, value in (("width", width), ("height", height)):
            validation.integer(name, value, low=1, high=MAX_RENDER_SIZE)
        tracking_weights = validation.array("tracking_weights", tracking_weights, (4,), low=0.0)
        effort_weights = validation.array("effort_weights", effort_weights, (2,), low=0.0)
        obs_noise = validation.array("obs_noise", obs_noise, (2,), low=0.0, unit="std: angle rad, velocity rad/s")
        validation.number("reset_noise_scale", reset_noise_scale, low=0.0, unit="rad")
        validation.number("termination_margin", termination_margin, low=0.0, unit="rad")
        for name, value in (("tremor_kwargs", tremor_kwargs), ("reference_kwargs", reference_kwargs),
                            ("torque_limits", torque_limits)):
            if value is not None and not isinstance(value, dict):
                raise ValueError(f"{name} must be a dict (or None), got {value!r}")
        #: what a controller needs to build its nominal copy of the plant (same MJCF, no tremor)
        self.plant_kwargs = dict(joint=joint, hand=hand, **model_params)
        self.wrist = self._make_plant(joint=joint, hand=hand, timestep=sim_dt, **model_params)
        self.tremor = make_tremor(tremor, **(tremor_kwargs or {}))
        self.reference = make_reference(reference, **(reference_kwargs or {}))
        if task == "suppress":            # the person's intent starts from rest (see voluntary.Onset)
            self.reference = Onset(self.reference, intent_onset)
        self.control_dt = 1.0 / control_hz
        self.substeps = int(substeps)
        self.episode_steps = int(round(episode_seconds * control_hz))
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=int(round(control_hz)))

        low, high = self._action_bounds(torque_limits)
        self.action_space = spaces.Box(low=low, high=high, dtype=np.float64)
        self.task = make_task(task, tracking_weights=tracking_weights, effort_weights=effort_weights,
                              tremor_weights=tremor_weights, resistance_weights=resistance_weights,
                              person_kwargs=person_kwargs)
        self.observation_space = self.task.observation_space()
        self.tracking_weights = np.asarray(tracking_weights, float)
        self.effort_weights = np.asarray(effort_weights, float)
        noise = np.broadcast_to(np.asarray(obs_noise, float), (2,))
        if np.any(noise < 0):
            raise ValueError(f"obs_noise must be non-negative, got {obs_noise!r}")
        self.obs_noise = np.repeat(noise, 2)               # (q1, q2, q̇1, q̇2) standard deviations
        self.reset_noise_scale = float(reset_noise_scale)
        self.termination_margin = float(termination_margin)

        # Per-episode blocks of tremor and reference (samples _block_start.., filled as the episode runs)
        # and per-step preallocations.
        self._block_start, self._block_length = 0, 0
        self._step_index = 0
        self._state = np.zeros(4)
        self._applied = np.zeros(2)
        self._observation = np.zeros(8)
        self._bind_views()
        # equality rows come first in MuJoCo's constraint list; their count is fixed for this model
        mujoco.mj_forward(self._model, self._data)
        self._equality_rows = int((self._data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY).sum())
        self._low, self._high = self.action_space.low.tolist(), self.action_space.high.tolist()
        self._rom_low, self._rom_high = ROM_LOW.tolist(), ROM_HIGH.tolist()
        self._camera_name, self._camera_id = self._check_camera(camera_name, camera_id)
        self._width, self._height = int(width), int(height)
        if default_camera_config is not None and not isinstance(default_camera_config, dict):
            raise ValueError(f"default_camera_config must be a dict (MujocoRenderer's default_cam_config: distance, "
                             f"azimuth, elevation, lookat), got {default_camera_config!r}")
        self.default_camera_config = dict(DEFAULT_CAMERA_CONFIG, **(default_camera_config or {}))
        self._stateful_tremor = bool(getattr(self.tremor, "stateful", False))
        # what the device senses and does (wrist_gym.devices); all "ideal" = the simulation's state and a rigid,
        # instantaneous torque, exactly as before
        self.sensors = Sensors(sensors, self.exo, self.control_dt)
        self.actuator = Actuator(actuator, self.control_dt)
        self.cuff = Cuff(cuff, self.control_dt)
        self._device_models = not (self.sensors.ideal and self.actuator.ideal and self.cuff.ideal)
        self._delivered = np.zeros(2)
        self._device_torque = np.zeros(2)
        if hasattr(self.task, "bind"):
            self.task.bind(self)

    def _check_camera(self, camera_name, camera_id):
        """Validate ``camera_name`` / ``camera_id`` against the model's cameras (both None: the free camera)."""
        names = camera_names(self.wrist.model)
        if camera_id is not None and camera_name == "side":      # the default name gives way to a given id
            camera_name = None
        if camera_name is not None and camera_id is not None:
            raise ValueError(f"give camera_name or camera_id, not both (camera_name={camera_name!r}, "
                             f"camera_id={camera_id!r})")
        if camera_name is not None and camera_name not in names:
            raise ValueError(f"unknown camera_name {camera_name!r}; valid cameras: {', '.join(names) or 'none'} "
                             f"(or camera_name=None and camera_id=None for the free camera)")
        if camera_id is not None:
            if isinstance(camera_id, bool) or not isinstance(camera_id, (int, np.integer)) \
                    or not -1 <= camera_id < len(names):
                raise ValueError(f"camera_id must be an int in -1..{len(names) - 1} (-1: the free camera), got "
                                 f"{camera_id!r}; cameras: {', '.join(names) or 'none'}")
            camera_id = int(camera_id)
        return camera_name, camera_id

    # --- Gymnasium v5 conventions ------------------------------------------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model (``env.unwrapped.model``, as in Gymnasium's MuJoCo envs); also ``self.wrist.model``."""
        return self.wrist.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (``env.unwrapped.data``); also ``self.wrist.data``."""
        return self.wrist.data

    @property
    def dt(self) -> float:
        """Seconds per ``step()`` (the control period; ``frame_skip`` physics steps of ``sim_dt``)."""
        return self.control_dt

    @property
    def frame_skip(self) -> int:
        """Physics steps per ``step()``."""
        return self.substeps

    def _bind_views(self):
        """Cached views into MjData (valid for the data's lifetime) keep pybind lookups off the hot path;
        re-bound after a copy or unpickling, whose MjData is a new one."""
        self._model, self._data = self.wrist.model, self.wrist.data
        self._efc_pos, self._warning_numbers = self._data.efc_pos, self._data.warning.number
        self._renderer = None

    _VIEWS = ("_model", "_data", "_efc_pos", "_warning_numbers", "_renderer")

    def __getstate__(self):
        state = self.__dict__.copy()
        for key in self._VIEWS:
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    # --- plant hooks (TAWE-v0 overrides these) -----------------------------------------------------------
    def _make_plant(self, **kwargs):
        return Wrist(**kwargs)

    def _action_bounds(self, torque_limits):
        return torque_box(torque_limits)

    def _apply_action(self, applied):
        self.wrist.apply_torque(applied[0], applied[1])

    # --- Gymnasium API -----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode. ``seed`` fixes tremor, reference and initial-state noise.

        ``options`` (all optional): ``"angles"`` (q1, q2) the initial posture in rad (default: the reference's
        start plus uniform noise of ``reset_noise_scale``), ``"velocities"`` (q̇1, q̇2) in rad/s (default: the
        reference's); suppress task only: ``"tremor_seed"``, ``"intent_seed"`` (ints) re-draw the tremor or the
        intent alone. The noise is drawn whether or not ``angles`` is given, so the other draws do not move.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {', '.join(RESET_OPTIONS)}")
        start = {}
        for key in ("angles", "velocities"):
            if options.get(key) is not None:
                start[key] = validation.array(f"options[{key!r}]", options[key], (2,),
                                              unit="rad" if key == "angles" else "rad/s")
        rng = self.np_random
        if self.task.name == "assist":        # one stream, in this order: the environments' historical draws
            tremor_rng = intent_rng = rng
            for key in ("tremor_seed", "intent_seed"):
                if key in options:
                    raise ValueError(f"options[{key!r}] is an option of the suppress task (task='suppress'); "
                                     f"this env's task is 'assist' (reset(seed=...) seeds everything)")
        else:                                 # independent streams: the intent never shifts the tremor
            tremor_rng, intent_rng, rng = rng.spawn(3)
            for key in ("tremor_seed", "intent_seed"):
                if key in options and not isinstance(options[key], (int, np.integer)):
                    raise ValueError(f"options[{key!r}] must be an int seed, got {options[key]!r}")
            if "tremor_seed" in options:
                tremor_rng = np.random.default_rng(options["tremor_seed"])
            if "intent_seed" in options:
                intent_rng = np.random.default_rng(options["intent_seed"])
        self.tremor.start(tremor_rng, self.episode_steps, self.control_dt)
        self.reference.reset(intent_rng)
        self._load_block(0, FIRST_BLOCK_STEPS)
        q0 = self._rho[0] + rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, 2)
        dq0 = self._drho[0]
        q0 = start.get("angles", q0)
        dq0 = start.get("velocities", dq0)
        mujoco.mj_resetData(self._model, self._data)
        self.wrist.set_angles(q0[0], q0[1], dq0[0], dq0[1])
        self._step_index = 0
        self._warnings = self._warning_count()
        self._read_state()
        if self._device_models:              # their own stream: the ideal path's draws are untouched
            device_rng = rng.spawn(1)[0]
            self.sensors._reset_exo = self.wrist.exo_angles() if self.exo else None
            self.sensors.reset(device_rng, self._state)
            self.actuator.reset()
            self.cuff.reset(self._state)
        self._delivered[:] = 0.0
        self._device_torque[:] = 0.0
        self.task.reset(self)
        return self._observe(), self._info(self.task.zero_reward_terms(), unstable=False)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One control period: clip the action to the box, apply it and the tremor, ``frame_skip`` physics steps."""
        previous = self._begin_step(action)
        mujoco.mj_step(self._model, self._data, nstep=self.substeps)
        return self._finish_step(previous)

    def _begin_step(self, action):
        """Everything of step() before the physics (the vector env steps the physics of all envs at once)."""
        action = np.asarray(action, dtype=float)
        if action.shape != (2,):
            raise ValueError(f"action must have shape (2,) (FE, RUD torques in N·m), got {action.shape}")
        a0, a1 = float(action[0]), float(action[1])
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite (FE, RUD torques in N·m; NaN and ±inf are refused), got {action}")
        low, high = self._low, self._high
        applied = self._applied
        applied[0] = min(max(a0, low[0]), high[0])
        applied[1] = min(max(a1, low[1]), high[1])
        k = self._step_index
        if k + 1 - self._block_start >= self._block_length:    # samples k and k + 1 must be in the block
            self._load_block(k, min(BLOCK_STEPS, 2 * self._block_length))
        if self._device_models:
            self._deliver(applied)
        else:
            self._apply_action(applied)
            self._delivered[:] = applied
        if self._stateful_tremor:        # a tremor that reacts to the limb: one oscillator step per control step
            j = k - self._block_start
            value = self.tremor.step(self.control_dt, self._state[:2], self._state[2:])
            self._tremor_torque[j] = value
            self._tremor_list[j] = [float(value[0]), float(value[1])]
        muscle = self.task.muscle_torque(self, k)
        self.wrist.apply_muscle_torque(muscle[0], muscle[1])
        return self._state.copy()

    def _finish_step(self, previous):
        """Everything of step() after the physics: state, divergence, reward, end, observation, info."""
        self.wrist._kinematics_current = False
        self._step_index += 1
        self._read_state()
        unstable = self._diverged()
        if unstable:
            self._state[:] = previous                   # report the last finite state, never the reset one
        reward, terms = self.task.reward(self)
        q1, q2 = float(self._state[0]), float(self._state[1])
        margin = self.termination_margin
        terminated = (not unstable) and not (self._rom_low[0] - margin <= q1 <= self._rom_high[0] + margin
                                             and self._rom_low[1] - margin <= q2 <= self._rom_high[1] + margin)
        truncated = unstable or self._step_index >= self.episode_steps
        observation = self._observe()
        info = self._info(terms, unstable)
        if self.render_mode == "human":
            self.render()
        return observation, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: (height, width, 3) uint8; ``depth_array``: (height, width) float32 (metres);
        ``human``: a window (needs a display). Camera: ``camera_name`` / ``camera_id``, else the free camera at
        ``default_camera_config``."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array', "
                                  "'depth_array' or 'human'")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer
            self._renderer = MujocoRenderer(self._model, self._data, default_cam_config=self.default_camera_config,
                                            width=self._width, height=self._height, camera_id=self._camera_id,
                                            camera_name=self._camera_name)
        mujoco.mj_forward(self._model, self._data)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- internals ---------------------------------------------------------------------------------------
    def _load_block(self, start, length=BLOCK_STEPS):
        """Tremor and reference at samples start .. start + length − 1 (t = k·control_dt)."""
        stop = start + length
        self._tremor_torque = np.asarray(self.tremor.block(start, stop), float)
        self._rho, self._drho, _ = self.reference.evaluate(np.arange(start, stop) * self.control_dt)
        self._rho_list, self._drho_list = self._rho.tolist(), self._drho.tolist()
        self._tremor_list = self._tremor_torque.tolist()
        self._block_start, self._block_length = start, stop - start

    def _warning_count(self):
        numbers = self._warning_numbers
        return (int(numbers[_BAD_WARNINGS[0]]) + int(numbers[_BAD_WARNINGS[1]]) + int(numbers[_BAD_WARNINGS[2]])
                + int(numbers[_BAD_WARNINGS[3]]))

    def _diverged(self):
        """MuJoCo's bad-state warnings (it resets the data itself), a non-finite state, or broken constraints."""
        count = self._warning_count()
        bad = count != self._warnings
        self._warnings = count
        if not bad:
            bad = not math.isfinite(float(self._state.sum()))
        if not bad and self._equality_rows:
            bad = max(map(abs, self._efc_pos[: self._equality_rows].tolist())) > CONSTRAINT_DIVERGENCE
        return bad

    def _read_state(self):
        self.wrist.read_state(self._state)

    def _wrist_torque(self):
        """The device's generalized torque on (FE, RUD) in the step just taken (TAWE-v0: J_uᵀ u)."""
        return self._device_torque if self._device_models else self._applied

    def _deliver(self, command):
        """The commanded torque through the actuator model and the cuff to the hand."""
        delivered = self.actuator(command)
        self._delivered[:] = delivered
        self._device_torque[:] = self.cuff(delivered, self._state)
        self.wrist.apply_torque(self._device_torque[0], self._device_torque[1])

    def sensed_state(self) -> np.ndarray:
        """The device's estimate of (q1, q2, q̇1, q̇2) now (the state itself with ideal sensors); call once per step."""
        return self.sensors.measure(self._state, self.wrist.exo_angles() if self.exo else None)

    def _observe(self):
        return self.task.observe(self)

    def _info(self, terms, unstable):
        k = self._step_index
        j = k - self._block_start
        q, dq = self._state[:2], self._state[2:]
        violation = not (self._rom_low[0] <= q[0] <= self._rom_high[0] and self._rom_low[1] <= q[1] <= self._rom_high[1]
                         and abs(dq[0]) <= VELOCITY_LIMIT and abs(dq[1]) <= VELOCITY_LIMIT)
        previous = max(k - 1, 0) - self._block_start
        return {
            **terms,
            **self.task.info(self),
            "tremor_torque": self._tremor_torque[previous].copy(),
            "reference": self._rho[j].copy(),
            "reference_velocity": self._drho[j].copy(),
            "applied_torque": self._applied.copy(),
            "delivered_torque": self._delivered.copy(),
            "device_torque": np.array(self._wrist_torque(), float),
            "angles": q.copy(),
            "velocities": dq.copy(),
            "limit_violation": violation,
            "unstable": bool(unstable),
            "time": k * self.control_dt,
        }
