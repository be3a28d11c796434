"""The wrist environments ``WristGym/Wrist-v0``, ``Wrist-v1`` and ``WristSuppress-v0``: :class:`WristEnv` (its
docstring is the env's documentation page)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from .. import checks, patient
from ..display import has_display
from ..physics import WristPhysics
from ..tasks import make_task
from ..tremor import make_tremor
from ..voluntary import Onset, make_reference
from ..wrist import Wrist
from .config import EnvConfig

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from ..devices import Actuator, Cuff, Sensors

#: the free camera's view when ``camera_name=None`` and ``camera_id=None`` (Gymnasium v5's default_camera_config)
DEFAULT_CAMERA_CONFIG = {"distance": 0.6, "azimuth": 90.0, "elevation": -15.0, "lookat": np.array([0.0, 0.0, 0.06])}
#: the most physics steps per control step (``1 / (control_hz · sim_dt)``)
MAX_FRAME_SKIP = 1000
#: the largest render ``width`` and ``height``, pixels
MAX_RENDER_SIZE = 8192
#: keys of ``reset(options=...)``; the seeds are the suppress task's
RESET_OPTIONS = ("angles", "velocities", "tremor_seed", "intent_seed")


RENDER_MODES = ("human", "rgb_array", "depth_array")


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The named cameras of a model (what ``camera_name`` accepts).

    :param model: the MuJoCo model.
    :returns: the cameras' names in id order (``"<unnamed i>"`` for a camera without one).
    """
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"<unnamed {i}>" for i in range(model.ncam)]


class WristEnv(gymnasium.Env, EzPickle):
    """``WristGym/Wrist-v1`` (and ``Wrist-v0``, ``WristSuppress-v0``): a person's wrist following a voluntary motion
    while a tremor shakes it, and the exoskeleton's torques on (FE, RUD) fighting the tremor without fighting the
    person. The plant is ``self.physics`` (:class:`wrist_gym.physics.WristPhysics`), the observation, reward and
    termination ``self.task`` (:mod:`wrist_gym.tasks`).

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

    ``config``: an :class:`wrist_gym.envs.EnvConfig` (:func:`wrist_gym.envs.default_config`), six sections:
    plant (``joint``, ``hand``, the wrist's model parameters, ``patient``, ``control_hz``, ``sim_dt``,
    ``torque_limits``), tremor, reference, devices, task and render. The flat keyword arguments are sugar for its
    fields, applied on top of it (:data:`wrist_gym.envs.config.FLAT_FIELDS`):

    | kwarg | section | default |
    |---|---|---|
    | ``joint``, ``hand`` | plant | ``"ellipsoidal"``, ``"paper"`` |
    | ``c0``, ``kc``, ``l0``, ``m``, ``phi0``, ``kphi``, ``com``, ``inertia``, ``gravity``, ``stiffness``, ``damping`` | plant (model parameters of :class:`wrist_gym.Wrist`) | the hand preset's |
    | ``patient`` | plant: patient parameters by name (:data:`wrist_gym.patient.PATIENT_PARAMETERS`) | None |
    | ``control_hz``, ``sim_dt`` | plant | 500 Hz, 0.001 s (must divide the control period) |
    | ``torque_limits`` | plant: dict of flexion, extension, radial, ulnar (N·m) | the MPC paper's |
    | ``tremor``, ``tremor_kwargs`` | tremor (:mod:`wrist_gym.tremor`) | ``"parkinsonian"`` |
    | ``reference``, ``reference_kwargs``, ``intent_onset`` | reference (:mod:`wrist_gym.voluntary`) | ``"hold"``, 1 s |
    | ``sensors``, ``actuator``, ``cuff`` | devices (:mod:`wrist_gym.devices`) | ``"ideal"`` |
    | ``task``, ``episode_seconds`` | task | ``"assist"``, 10 s |
    | ``obs_noise`` | task: std, a number or (angle, velocity) | 0 |
    | ``tracking_weights``, ``effort_weights``, ``tremor_weights``, ``resistance_weights`` | task | see Rewards |
    | ``person_kwargs`` | task: options of :class:`wrist_gym.person.Person` (suppress) | None |
    | ``reset_noise_scale``, ``termination_margin`` | task: rad | 0.01, 0.2 |
    | ``render_mode``, ``width``, ``height``, ``camera_name``, ``camera_id``, ``default_camera_config`` | render | None, 640, 480, ``"side"`` |

    Every numeric setting is checked at construction (finite, in range; the ``ValueError`` names it), and every
    size is bounded: at most ``MAX_FRAME_SKIP`` = 1000 physics steps per control step, ``width`` and ``height`` at
    most ``MAX_RENDER_SIZE`` = 8192, and the bounds of the device models (:mod:`wrist_gym.devices`), the person
    (:mod:`wrist_gym.person`), tremor and reference (``n_components``).
    Tremor and reference are evaluated in blocks of ``BLOCK_STEPS`` control steps as the episode runs, so reset
    time and memory do not depend on ``episode_seconds``. The env survives ``copy.deepcopy`` and pickling
    (views into MjData are re-bound), e.g. ``SubprocVecEnv([lambda: env])`` with a pre-built env.

    ## Version History

    * ``Wrist-v2``: ``Wrist-v1`` on the human hand (``hand="human"``: de Leva's anthropometrics, ``body_mass`` 73 kg,
      ``hand_length`` 0.19 m) with the passive impedance's FE–RUD coupling in MuJoCo
      (``wrist_gym.COUPLED_PASSIVE_IMPEDANCE``).
    * ``WristSuppress-v1``: ``WristSuppress-v0`` on the human hand with the coupled impedance and the person tuned
      for it (``wrist_gym.person.PERSON_PRESETS["human"]``; ``info["muscle_effort"]``).
    * ``Wrist-v1``: ``Wrist-v0`` with the person's passive impedance (``wrist_gym.PASSIVE_IMPEDANCE``: stiffness FE
      0.992, RUD 2.920 N·m/rad; damping 0.028, 0.082 N·m·s/rad), as the benchmark's assist scenarios use; with zero
      torque the hand stays in the ROM. Everything else is v0's.
    * ``Wrist-v0``: the MPC paper's assist task on a free hinge (no passive impedance: with zero torque the hand
      leaves the ROM in 0.22 s); kept bit for bit (golden trajectories in the tests).
    * ``WristSuppress-v0``: ``task="suppress"`` with the passive impedance: the person moves by their own muscles
      (:class:`wrist_gym.person.Person`) towards an intent the device does not see, the tremor is in their motor
      command; observation (q, q̇) as a worn device senses it (4), reward minus the tremor-band motion, the effort
      and the resistance (:class:`wrist_gym.tasks.SuppressTask`).

    :param config: the env's settings (None: the defaults, ``EnvConfig()``; for a registered id's settings
        :func:`wrist_gym.envs.default_config`).
    :param kwargs: flat settings applied on top of ``config`` (the table under Arguments).
    :raises ValueError: for a ``config`` that is not an :class:`wrist_gym.envs.EnvConfig`, an unknown setting, or
        a setting out of its range (the message names it).
    """

    #: "human" is declared only where a window can open (check_env renders every declared mode; without a
    #: display GLFW aborts the process): see :func:`wrist_gym.display.has_display`
    metadata = {"render_modes": (["human"] if has_display() else []) + ["rgb_array", "depth_array"],
                "render_fps": 500}
    exo = None
    #: the plant (TAWE-v0: wrist_gym.physics.TawePhysics)
    physics_class = WristPhysics

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        if config is not None and not isinstance(config, EnvConfig):
            raise ValueError(f"config must be a wrist_gym.envs.EnvConfig (see wrist_gym.envs.default_config), got "
                             f"{type(config).__name__}")
        config = (config or EnvConfig()).replace(**kwargs)
        EzPickle.__init__(self, **config.flat())         # the flat kwargs rebuild the same config
        #: everything this env is built from (wrist_gym.envs.config)
        self.config = config
        plant, devices, task_config, render = config.plant, config.devices, config.task, config.render
        joint, hand, control_hz, sim_dt = plant.joint, plant.hand, plant.control_hz, plant.sim_dt
        torque_limits, episode_seconds = plant.torque_limits, task_config.episode_seconds
        tremor, tremor_kwargs = config.tremor.name, config.tremor.kwargs
        reference, reference_kwargs = config.reference.name, config.reference.kwargs
        task, obs_noise = task_config.name, task_config.obs_noise
        tracking_weights, effort_weights = task_config.tracking_weights, task_config.effort_weights
        reset_noise_scale, termination_margin = task_config.reset_noise_scale, task_config.termination_margin
        render_mode, width, height = render.mode, render.width, render.height
        camera_name, camera_id = render.camera_name, render.camera_id
        if plant.patient is not None and not isinstance(plant.patient, dict):
            raise ValueError(f"patient must be a dict of patient parameters ({', '.join(patient.PATIENT_PARAMETERS)}), got "
                             f"{plant.patient!r}")
        if tremor_kwargs is not None and not isinstance(tremor_kwargs, dict):
            raise ValueError(f"tremor_kwargs must be a dict (or None), got {tremor_kwargs!r}")
        patient_kwargs = patient.apply_all({"joint": joint, "hand": hand, "tremor": tremor,
                                            **({"tremor_kwargs": tremor_kwargs} if tremor_kwargs else {}),
                                            **plant.params}, plant.patient, tremor)
        tremor_kwargs = patient_kwargs.pop("tremor_kwargs", None)
        model_params = {k: v for k, v in patient_kwargs.items() if k not in ("joint", "hand", "tremor")}
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {', '.join(RENDER_MODES)} (human needs a "
                             f"display)")
        checks.number("control_hz", control_hz, low=0.0, low_open=True, unit="Hz")
        checks.number("sim_dt", sim_dt, low=0.0, low_open=True, unit="s")
        substeps = round(1.0 / (control_hz * sim_dt))
        if substeps < 1 or abs(substeps * sim_dt * control_hz - 1.0) > 1e-9:
            raise ValueError(f"sim_dt={sim_dt} s must divide the control period 1/control_hz={1 / control_hz} s")
        if substeps > MAX_FRAME_SKIP:
            raise ValueError(f"sim_dt={sim_dt} s gives {substeps} physics steps per control period "
                             f"1/control_hz={1 / control_hz:g} s; at most {MAX_FRAME_SKIP} (MAX_FRAME_SKIP): raise "
                             f"sim_dt or control_hz")
        checks.number("episode_seconds", episode_seconds, low=0.0, low_open=True, unit="s")
        if round(episode_seconds * control_hz) < 1:
            raise ValueError(f"episode_seconds={episode_seconds!r} is shorter than one control step "
                             f"(1/control_hz = {1 / control_hz:g} s); valid: episode_seconds >= {1 / control_hz:g}")
        for name, value in (("width", width), ("height", height)):
            checks.integer(name, value, low=1, high=MAX_RENDER_SIZE)
        tracking_weights = checks.array("tracking_weights", tracking_weights, (4,), low=0.0)
        effort_weights = checks.array("effort_weights", effort_weights, (2,), low=0.0)
        obs_noise = checks.array("obs_noise", obs_noise, (2,), low=0.0, unit="std: angle rad, velocity rad/s")
        checks.number("reset_noise_scale", reset_noise_scale, low=0.0, unit="rad")
        checks.number("termination_margin", termination_margin, low=0.0, unit="rad")
        for name, value in (("tremor_kwargs", tremor_kwargs), ("reference_kwargs", reference_kwargs),
                            ("torque_limits", torque_limits)):
            if value is not None and not isinstance(value, dict):
                raise ValueError(f"{name} must be a dict (or None), got {value!r}")
        #: what a controller needs to build its nominal copy of the plant (same MJCF, no tremor)
        self.plant_kwargs = dict(joint=joint, hand=hand, **model_params)
        wrist = Wrist(joint=joint, hand=hand, timestep=sim_dt, exo=self.exo, **model_params)
        tremor = make_tremor(tremor, hand=hand, **(tremor_kwargs or {}))
        reference = make_reference(reference, **(reference_kwargs or {}))
        if task == "suppress":            # the person's intent starts from rest (see voluntary.Onset)
            reference = Onset(reference, config.reference.intent_onset)
        self.control_dt = 1.0 / control_hz
        self.substeps = int(substeps)
        self.episode_steps = int(round(episode_seconds * control_hz))
        #: the plant: model and data, tremor and reference, devices, state (wrist_gym.physics)
        self.physics = self.physics_class(wrist, tremor, reference, control_dt=self.control_dt,
                                          substeps=self.substeps, episode_steps=self.episode_steps,
                                          torque_limits=torque_limits, sensors=devices.sensors,
                                          actuator=devices.actuator, cuff=devices.cuff)
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=int(round(control_hz)))
        self.action_space = spaces.Box(low=self.physics.action_low, high=self.physics.action_high, dtype=np.float64)
        noise = np.broadcast_to(np.asarray(obs_noise, float), (2,))
        #: what is observed and rewarded (wrist_gym.tasks), from the physics' public API
        self.task = make_task(task, tracking_weights=tracking_weights, effort_weights=effort_weights,
                              tremor_weights=task_config.tremor_weights,
                              resistance_weights=task_config.resistance_weights,
                              person_kwargs=task_config.person, obs_noise=np.repeat(noise, 2),
                              termination_margin=termination_margin)
        self.observation_space = self.task.observation_space()
        self.tracking_weights = np.asarray(tracking_weights, float)
        self.effort_weights = np.asarray(effort_weights, float)
        self.reset_noise_scale = float(reset_noise_scale)
        self.termination_margin = float(termination_margin)
        self._renderer = None
        self._camera_name, self._camera_id = self._check_camera(camera_name, camera_id)
        self._width, self._height = int(width), int(height)
        default_camera_config = render.default_camera_config
        if default_camera_config is not None and not isinstance(default_camera_config, dict):
            raise ValueError(f"default_camera_config must be a dict (MujocoRenderer's default_cam_config: distance, "
                             f"azimuth, elevation, lookat), got {default_camera_config!r}")
        self.default_camera_config = dict(DEFAULT_CAMERA_CONFIG, **(default_camera_config or {}))
        self.task.bind(self.physics)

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

    # --- the plant's parts, as attributes of the env (they live in self.physics) ----------------------
    @property
    def wrist(self) -> Wrist:
        """The :class:`wrist_gym.Wrist` (MuJoCo model and data) of the physics."""
        return self.physics.wrist

    @property
    def tremor(self) -> Any:
        """The tremor stream (replaceable between episodes)."""
        return self.physics.tremor

    @tremor.setter
    def tremor(self, value: Any) -> None:
        """Replace the tremor stream (from the next reset).

        :param value: the new tremor stream (:func:`wrist_gym.tremor.make_tremor`).
        """
        self.physics.tremor = value

    @property
    def reference(self) -> Any:
        """The voluntary reference (the intent in the suppress task; replaceable between episodes)."""
        return self.physics.reference

    @reference.setter
    def reference(self, value: Any) -> None:
        """Replace the voluntary reference (from the next reset).

        :param value: the new reference (:func:`wrist_gym.voluntary.make_reference`).
        """
        self.physics.reference = value

    @property
    def sensors(self) -> Sensors:
        """The device's sensor model (:mod:`wrist_gym.devices`)."""
        return self.physics.sensors

    @property
    def actuator(self) -> Actuator:
        """The device's actuator model."""
        return self.physics.actuator

    @property
    def cuff(self) -> Cuff:
        """The cuff between the device and the hand."""
        return self.physics.cuff

    @property
    def obs_noise(self) -> np.ndarray:
        """Observation noise std of (q1, q2, q̇1, q̇2) (the task's)."""
        return self.task.obs_noise

    @obs_noise.setter
    def obs_noise(self, value: np.ndarray) -> None:
        """Set the observation noise.

        :param value: the std of (q1, q2, q̇1, q̇2), rad and rad/s (a number: all four).
        """
        self.task.obs_noise = value

    def __getstate__(self):          # the state itself (not EzPickle's rebuild from the kwargs)
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    # --- Gymnasium API -----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode. ``seed`` fixes tremor, reference and initial-state noise.

        ``options`` (all optional): ``"angles"`` (q1, q2) the initial posture in rad (default: the reference's
        start plus uniform noise of ``reset_noise_scale``), ``"velocities"`` (q̇1, q̇2) in rad/s (default: the
        reference's); suppress task only: ``"tremor_seed"``, ``"intent_seed"`` (ints) re-draw the tremor or the
        intent alone. The noise is drawn whether or not ``angles`` is given, so the other draws do not move.

        :param seed: the seed of the env's generator (None: keep the current stream).
        :param options: the reset options above (None: none).
        :returns: the first observation and the info (reward terms at zero).
        :raises ValueError: for an unknown option, angles or velocities that are not 2 finite numbers, or a seed
            option of the wrong task or type.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {', '.join(RESET_OPTIONS)}")
        start = {}
        for key in ("angles", "velocities"):
            if options.get(key) is not None:
                start[key] = checks.array(f"options[{key!r}]", options[key], (2,),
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
        self.physics.reset(rng, tremor_rng, intent_rng, self.reset_noise_scale, start.get("angles"),
                           start.get("velocities"))
        self.task.reset(self.physics)
        return self._observe(), self._info(self.task.zero_reward_terms())

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One control period: clip the action to the box, apply it and the tremor, ``frame_skip`` physics steps.

        :param action: the torques on (FE, RUD) (TaweEnv: the motor torques at J1, J2), N·m.
        :returns: observation, reward, terminated, truncated, info (Gymnasium's step tuple).
        :raises ValueError: for an action of another shape than (2,), or a NaN or infinite one.
        """
        action = np.asarray(action, dtype=float)
        if action.shape != (2,):
            raise ValueError(f"action must have shape (2,) (FE, RUD torques in N·m), got {action.shape}")
        a0, a1 = float(action[0]), float(action[1])
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be finite (FE, RUD torques in N·m; NaN and ±inf are refused), got {action}")
        physics, task = self.physics, self.task
        physics.before_step(a0, a1)
        muscle = task.muscle_torque(physics)
        physics.apply_muscle_torque(muscle[0], muscle[1])
        physics.advance()
        physics.after_step()
        reward, terms = task.reward(physics)
        terminated = task.terminated(physics)
        truncated = physics.truncated()
        observation = task.observe(physics, self.np_random)
        info = self._info(terms)
        if self.render_mode == "human":
            self.render()
        return observation, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: (height, width, 3) uint8; ``depth_array``: (height, width) float32 (metres);
        ``human``: a window (needs a display). Camera: ``camera_name`` / ``camera_id``, else the free camera at
        ``default_camera_config``.

        :returns: the frame (``rgb_array``, ``depth_array``), or None (``human``, or no render mode: a warning).
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array', "
                                  "'depth_array' or 'human'")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer
            self._renderer = MujocoRenderer(self.model, self.data, default_cam_config=self.default_camera_config,
                                            width=self._width, height=self._height, camera_id=self._camera_id,
                                            camera_name=self._camera_name)
        mujoco.mj_forward(self.model, self.data)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        """Close the renderer (and its window), if one was opened."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def sensed_state(self) -> np.ndarray:
        """The device's estimate of (q1, q2, q̇1, q̇2) now (the state itself with ideal sensors); call once per step.

        :returns: the (4,) estimate, rad and rad/s.
        """
        return self.physics.sensed_state()

    def _observe(self):
        return self.task.observe(self.physics, self.np_random)

    def _info(self, terms):
        physics = self.physics
        return physics.info({**terms, **self.task.info(physics)})
