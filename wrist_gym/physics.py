"""The plant of the wrist environments (dm_control's Physics half of its Physics/Task split).

:class:`WristPhysics` holds the :class:`wrist_gym.Wrist` (MuJoCo model and data), the tremor and voluntary
reference streams, the device chain (:mod:`wrist_gym.devices`: sensors, actuator, cuff), the state, the
torques, and the divergence check. :class:`TawePhysics` is the same plant inside the TAWE exoskeleton, driven
by its motors through the input Jacobian J_u. A task (:mod:`wrist_gym.tasks`) reads the plant only through
the public API below; the env (:mod:`wrist_gym.envs.wrist`) owns the action rule, the seeding and the info
layout.

One control step::

    physics.before_step(u1, u2)          # clip to the box, device chain, torques into MuJoCo
    physics.apply_muscle_torque(m1, m2)   # the task's muscle torque (tremor, the person's command)
    physics.advance()                     # frame_skip physics steps
    physics.after_step()                  # state, divergence (``unstable``), step index

Public state (read it, never write it): ``state`` (q1, q2, q̇1, q̇2) after the last step, ``applied_torque``
(the clipped command), ``delivered_torque`` (after the actuator model), ``step_index``, ``unstable``; and
accessors in domain coordinates: :meth:`angles`, :meth:`velocities`, :meth:`reference_sample`,
:meth:`tremor_at`, :meth:`wrist_torque`, :meth:`sensed_state`, :meth:`limit_violation`, :attr:`time`.

:class:`PhysicsBatch` steps N physics objects together (one MjData each, on a thread pool): the same
operations over arrays with a leading N axis, bitwise those of the N objects stepped alone (the vector env,
:mod:`wrist_gym.vector`, is a batch plus the tasks' batched methods).
"""
from __future__ import annotations

import itertools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from . import checks
from .devices import Actuator, Cuff, DeviceBatch, Sensors

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    from .wrist import Wrist

ROM_LOW = np.radians([-75.0, -45.0])        # flexion, ulnar (MPC paper)
ROM_HIGH = np.radians([75.0, 25.0])         # extension, radial
VELOCITY_LIMIT = 1.5 * math.pi              # 270 °/s
DEFAULT_TORQUE_LIMITS = {"flexion": 12.0, "extension": 7.0, "radial": 11.0, "ulnar": 9.5}
CONSTRAINT_DIVERGENCE = 1e-3                # m or rad: an equality residual this large means the solver broke
#: below this Σ r² of the equality residuals no |r| exceeds CONSTRAINT_DIVERGENCE (1 % short of C²: rounding aside)
_CONSTRAINT_DIVERGENCE_SQUARED = 0.99 * CONSTRAINT_DIVERGENCE ** 2
_BAD_WARNINGS = [int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQVEL),
                 int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADCTRL)]
#: control steps of tremor and reference evaluated at a time (16 s at 500 Hz)
BLOCK_STEPS = 8192
#: the first block of an episode (then doubling up to BLOCK_STEPS): a reset evaluates 0.13 s, not 16 s
FIRST_BLOCK_STEPS = 64

_ROM_LOW, _ROM_HIGH = ROM_LOW.tolist(), ROM_HIGH.tolist()


def torque_box(limits: dict | None) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the action box from magnitudes {flexion, extension, radial, ulnar} in N·m.

    Missing limits take the MPC paper's (``DEFAULT_TORQUE_LIMITS``); flexion and ulnar deviation are the
    negative directions of q1 and q2.

    :param limits: torque magnitudes by direction, N·m (None: all the defaults).
    :returns: ``low = (−flexion, −ulnar)`` and ``high = (extension, radial)``, N·m.
    :raises ValueError: for an unknown direction or a limit that is not a positive finite number.
    """
    limits = dict(DEFAULT_TORQUE_LIMITS, **(limits or {}))
    unknown = sorted(set(limits) - set(DEFAULT_TORQUE_LIMITS))
    if unknown:
        raise ValueError(f"unknown torque limit(s) {unknown}; valid: {', '.join(DEFAULT_TORQUE_LIMITS)}")
    for key, value in limits.items():
        checks.number(f"torque_limits[{key!r}]", value, low=0.0, low_open=True, unit="a magnitude in N·m")
    return (np.array([-limits["flexion"], -limits["ulnar"]]), np.array([limits["extension"], limits["radial"]]))


class WristPhysics:
    """The forearm-wrist-hand plant driven by generalized torques on (FE, RUD); see the module docstring.

    ``tremor`` and ``reference`` are the streams of :mod:`wrist_gym.tremor` and :mod:`wrist_gym.voluntary`;
    ``sensors`` / ``actuator`` / ``cuff`` the specs of :mod:`wrist_gym.devices`; ``torque_limits`` as
    :func:`torque_box`.

    :param wrist: the MuJoCo model and data of the wrist.
    :param tremor: the tremor stream (:func:`wrist_gym.tremor.make_tremor`).
    :param reference: the voluntary reference (:func:`wrist_gym.voluntary.make_reference`).
    :param control_dt: the control period, s.
    :param substeps: MuJoCo steps per control step.
    :param episode_steps: control steps per episode (then :meth:`truncated`).
    :param torque_limits: the action box's magnitudes, N·m (None: the MPC paper's).
    :param sensors: the sensor model: a preset name or a spec (:class:`wrist_gym.devices.Sensors`).
    :param actuator: the actuator model: a preset name or a spec (:class:`wrist_gym.devices.Actuator`).
    :param cuff: the cuff model: a preset name or a spec (:class:`wrist_gym.devices.Cuff`).
    :raises ValueError: for bad torque limits or device specs.
    """

    exo = None

    def __init__(self, wrist: Wrist, tremor: Any, reference: Any, *, control_dt: float, substeps: int,
                 episode_steps: int, torque_limits: dict | None = None,
                 sensors: str | Mapping[str, Any] | None = "ideal", actuator: str | Mapping[str, Any] | None = "ideal",
                 cuff: str | Mapping[str, Any] | None = "ideal") -> None:
        self.wrist = wrist
        self.tremor = tremor
        self.reference = reference
        self.control_dt = float(control_dt)
        self.substeps = int(substeps)
        self.episode_steps = int(episode_steps)
        low, high = self._action_bounds(torque_limits)
        self.action_low, self.action_high = np.asarray(low, float), np.asarray(high, float)
        self._low, self._high = self.action_low.tolist(), self.action_high.tolist()
        # what the device senses and does; all "ideal" = the simulation's state and a rigid, instantaneous torque
        self.sensors = Sensors(sensors, self.exo, self.control_dt)
        self.actuator = Actuator(actuator, self.control_dt)
        self.cuff = Cuff(cuff, self.control_dt)
        self._device_models_on = not (self.sensors.ideal and self.actuator.ideal and self.cuff.ideal)
        self.state = np.zeros(4)
        self.applied_torque = np.zeros(2)
        self.delivered_torque = np.zeros(2)
        self.step_index = 0
        self.unstable = False
        self._previous = np.zeros(4)
        self._device_torque = np.zeros(2)
        # tremor and reference samples _block_start .. _block_start + _block_length − 1, filled as the episode runs
        self._block_start, self._block_length = 0, 0
        self._warnings = 0
        self._bind_views()
        # equality rows come first in MuJoCo's constraint list; their count is fixed for this model
        mujoco.mj_forward(self._model, self._data)
        self.equality_rows = int((self._data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY).sum())

    # --- construction hooks (TawePhysics overrides them) ---------------------------------------------------
    def _action_bounds(self, torque_limits):
        return torque_box(torque_limits)

    def _apply(self, applied):
        self.wrist.apply_torque(applied[0], applied[1])

    # --- copies and pickling ---------------------------------------------------------------------------
    _VIEWS = ("_model", "_data", "_efc_pos", "_warning_numbers")

    def _bind_views(self):
        """Cached views into MjData (valid for the data's lifetime) keep pybind lookups off the hot path;
        re-bound after a copy or unpickling, whose MjData is a new one."""
        self._model, self._data = self.wrist.model, self.wrist.data
        self._efc_pos, self._warning_numbers = self._data.efc_pos, self._data.warning.number

    def __getstate__(self):
        state = self.__dict__.copy()
        for key in self._VIEWS:
            state.pop(key, None)
        for key in ("state", "applied_torque", "delivered_torque"):     # (a batch's row views: own copies)
            state[key] = np.array(state[key])
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind_views()

    # --- the streams -------------------------------------------------------------------------------------
    @property
    def tremor(self) -> Any:
        """The tremor stream (replaceable between episodes, e.g. by :mod:`wrist_gym.randomization`)."""
        return self._tremor

    @tremor.setter
    def tremor(self, value: Any) -> None:
        """Replace the tremor stream (it takes effect at the next reset).

        :param value: the new tremor stream.
        """
        self._tremor = value
        self._stateful_tremor = bool(getattr(value, "stateful", False))

    @property
    def device_models(self) -> bool:
        """Whether any device model (sensors, actuator, cuff) is not ideal."""
        return self._device_models_on

    @property
    def stateful_tremor(self) -> bool:
        """Whether the tremor reacts to the limb (one oscillator step per control step)."""
        return self._stateful_tremor

    def _load_block(self, start, length=BLOCK_STEPS):
        """Tremor and reference at samples start .. start + length − 1 (t = k·control_dt)."""
        stop = start + length
        self._tremor_torque = np.asarray(self._tremor.block(start, stop), float)
        self._rho, self._drho, _ = self.reference.evaluate(np.arange(start, stop) * self.control_dt)
        self._rho_list, self._drho_list = self._rho.tolist(), self._drho.tolist()
        self._tremor_list = self._tremor_torque.tolist()
        self._block_start, self._block_length = start, stop - start

    # --- episode -----------------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, tremor_rng: np.random.Generator, intent_rng: np.random.Generator,
              reset_noise_scale: float, angles: Sequence[float] | None = None,
              velocities: Sequence[float] | None = None) -> None:
        """Start an episode: tremor (``tremor_rng``) and reference (``intent_rng``) streams, the posture (the
        reference's start plus uniform noise of ``reset_noise_scale`` from ``rng``, drawn even when ``angles``
        is given), and the device models (their own stream spawned from ``rng``).

        :param rng: the generator of the initial-state noise and the device models' stream.
        :param tremor_rng: the generator of the tremor.
        :param intent_rng: the generator of the voluntary reference.
        :param reset_noise_scale: the half-width of the uniform noise on the initial angles, rad.
        :param angles: the initial (q1, q2), rad (None: the reference's start plus the noise).
        :param velocities: the initial (q̇1, q̇2), rad/s (None: the reference's).
        """
        self._tremor.start(tremor_rng, self.episode_steps, self.control_dt)
        #: the person's own stream (their motor noise), spawned from the tremor's: spawning draws nothing
        self.person_rng = tremor_rng.spawn(1)[0]
        self.reference.reset(intent_rng)
        self._load_block(0, FIRST_BLOCK_STEPS)
        q0 = self._rho[0] + rng.uniform(-reset_noise_scale, reset_noise_scale, 2)
        dq0 = self._drho[0]
        q0 = q0 if angles is None else angles
        dq0 = dq0 if velocities is None else velocities
        mujoco.mj_resetData(self._model, self._data)
        self.wrist.set_angles(q0[0], q0[1], dq0[0], dq0[1])
        self.step_index = 0
        self.unstable = False
        self._warnings = self._warning_count()
        self.wrist.read_state(self.state)
        if self._device_models_on:          # their own stream: the ideal path's draws are untouched
            device_rng = rng.spawn(1)[0]
            self.sensors.reset(device_rng, self.state, self.wrist.exo_angles() if self.exo else None)
            self.actuator.reset()
            self.cuff.reset(self.state)
        self.delivered_torque[:] = 0.0
        self._device_torque[:] = 0.0

    # --- one control step --------------------------------------------------------------------------------
    def before_step(self, u1: float, u2: float) -> None:
        """The command (u1, u2) clipped to the box into ``applied_torque``, through the device chain into
        MuJoCo; the streams' samples of this step and the next are loaded.

        :param u1: the commanded torque on FE (TAWE: motor J1), N·m.
        :param u2: the commanded torque on RUD (TAWE: motor J2), N·m.
        """
        low, high = self._low, self._high
        applied = self.applied_torque
        applied[0] = min(max(u1, low[0]), high[0])
        applied[1] = min(max(u2, low[1]), high[1])
        k = self.step_index
        if k + 1 - self._block_start >= self._block_length:    # samples k and k + 1 must be in the block
            self._load_block(k, min(BLOCK_STEPS, 2 * self._block_length))
        if self._device_models_on:
            self._deliver(applied)
        else:
            self._apply(applied)
            delivered = self.delivered_torque
            delivered[0], delivered[1] = applied[0], applied[1]
        if self._stateful_tremor:        # a tremor that reacts to the limb: one oscillator step per control step
            j = k - self._block_start
            value = self._tremor.step(self.control_dt, self.state[:2], self.state[2:])
            self._tremor_torque[j] = value
            self._tremor_list[j] = [float(value[0]), float(value[1])]
        self._previous = self.state.tolist()          # (a list: after_step writes it back only if the step diverged)

    def apply_muscle_torque(self, m1: float, m2: float) -> None:
        """The person's muscle torques on (q1, q2) for this step, N·m.

        :param m1: the muscle torque on FE, N·m.
        :param m2: the muscle torque on RUD, N·m.
        """
        self.wrist.apply_muscle_torque(m1, m2)

    def advance(self) -> None:
        """``substeps`` MuJoCo steps."""
        mujoco.mj_step(self._model, self._data, nstep=self.substeps)

    def after_step(self) -> None:
        """State, divergence and step index after :meth:`advance`; a diverged step keeps the last finite state."""
        wrist = self.wrist
        wrist.kinematics_changed()
        self.step_index += 1
        values = wrist.state_values()
        unstable = self._diverged(values)
        if unstable:
            self.state[:] = self._previous             # report the last finite state, never the reset one
        else:
            self.state[:] = values
        self.unstable = unstable

    def truncated(self) -> bool:
        """The episode is over without a terminal state: diverged, or ``episode_steps`` taken.

        :returns: whether the episode is truncated.
        """
        return self.unstable or self.step_index >= self.episode_steps

    def _warning_count(self):
        numbers = self._warning_numbers.tolist()
        a, b, c, d = _BAD_WARNINGS
        return numbers[a] + numbers[b] + numbers[c] + numbers[d]

    def _diverged(self, values):
        """MuJoCo's bad-state warnings (it resets the data itself), a non-finite state (``values``: the 4 state
        entries just read), or broken constraints."""
        count = self._warning_count()
        bad = count != self._warnings
        self._warnings = count
        if not bad:                 # numpy's sum of 4 entries: the first plus the rest from −0.0
            bad = not math.isfinite(values[0] + (((-0.0 + values[1]) + values[2]) + values[3]))
        if not bad and self.equality_rows:
            residual = self._efc_pos[: self.equality_rows]
            # Σ r² < C² bounds every |r| by C (one dot product); beyond it, or NaN, the largest |r| decides
            if not residual.dot(residual) <= _CONSTRAINT_DIVERGENCE_SQUARED:
                bad = max(map(abs, residual.tolist())) > CONSTRAINT_DIVERGENCE
        return bad

    def _deliver(self, command):
        """The commanded torque through the actuator model and the cuff to the hand."""
        delivered = self.actuator(command)
        self.delivered_torque[:] = delivered
        self._device_torque[:] = self.cuff(delivered, self.state)
        self.wrist.apply_torque(self._device_torque[0], self._device_torque[1])

    # --- accessors (domain coordinates) --------------------------------------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model (``self.wrist.model``)."""
        return self.wrist.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (``self.wrist.data``)."""
        return self.wrist.data

    @property
    def time(self) -> float:
        """Seconds since the reset: ``step_index · control_dt``."""
        return self.step_index * self.control_dt

    def angles(self) -> np.ndarray:
        """(q1, q2) after the last step, rad (a copy).

        :returns: the (2,) angles.
        """
        return self.state[:2].copy()

    def velocities(self) -> np.ndarray:
        """(q̇1, q̇2) after the last step, rad/s (a copy).

        :returns: the (2,) velocities.
        """
        return self.state[2:].copy()

    def reference_sample(self, k: int | None = None) -> tuple[list[float], list[float]]:
        """(ρ, ρ̇) of the voluntary reference at control step ``k`` (default: now, ``step_index``) as lists
        [FE, RUD]; k must be in the loaded block (this step or the next, or back to the block's start).

        :param k: the control step (None: ``step_index``).
        :returns: ρ in rad and ρ̇ in rad/s, each a list [FE, RUD].
        """
        j = (self.step_index if k is None else k) - self._block_start
        return self._rho_list[j], self._drho_list[j]

    def tremor_at(self, k: int) -> list[float]:
        """The tremor torque [FE, RUD] of control step ``k`` (in the loaded block, as :meth:`reference_sample`).

        :param k: the control step.
        :returns: the tremor torque, N·m, a list [FE, RUD].
        """
        return self._tremor_list[k - self._block_start]

    def tremor_block(self) -> tuple[int, np.ndarray]:
        """(first step, (n, 2) tremor torques) of the samples loaded now (a copy).

        :returns: the block's first control step and its tremor torques, N·m.
        """
        return self._block_start, self._tremor_torque.copy()

    def wrist_torque(self) -> np.ndarray:
        """The device's generalized torque on (FE, RUD) in the step just taken (TAWE: J_uᵀ u).

        :returns: the (2,) torque, N·m (the plant's own array, not a copy).
        """
        return self._device_torque if self._device_models_on else self.applied_torque

    def sensed_state(self) -> np.ndarray:
        """The device's estimate of (q1, q2, q̇1, q̇2) now (``state`` itself with ideal sensors); call once per
        step (a sensor model advances).

        :returns: the (4,) sensed state, rad and rad/s (with ideal sensors the plant's own ``state``).
        """
        if self.sensors.ideal:
            return self.state
        return self.sensors.measure(self.state, self.wrist.exo_angles() if self.exo else None)

    def limit_violation(self) -> bool:
        """The state is outside the ROM or a speed above ``VELOCITY_LIMIT``.

        :returns: whether the limits are violated now.
        """
        q1, q2, v1, v2 = self.state.tolist()
        return not (_ROM_LOW[0] <= q1 <= _ROM_HIGH[0] and _ROM_LOW[1] <= q2 <= _ROM_HIGH[1]
                    and abs(v1) <= VELOCITY_LIMIT and abs(v2) <= VELOCITY_LIMIT)

    def info(self, head: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The plant's part of the env's ``info`` (copies), after the items of ``head`` (the task's).

        :param head: the items to put first (the task's reward terms and info).
        :returns: ``head``'s items, then ``tremor_torque`` (of the step just taken), ``reference``,
            ``reference_velocity``, ``applied_torque``, ``delivered_torque``, ``device_torque``, ``angles``,
            ``velocities``, ``limit_violation``, ``unstable`` and ``time``.
        """
        k = self.step_index
        j = k - self._block_start
        previous = max(k - 1, 0) - self._block_start
        # the eight (2,) entries as the rows of one new array (each row its own values: a copy of the plant's),
        # from one flat list of floats (numpy builds it faster than from a list of lists and arrays)
        rows = np.array(self._tremor_list[previous] + self._rho_list[j] + self._drho_list[j]
                        + self.applied_torque.tolist() + self.delivered_torque.tolist() + self.wrist_torque().tolist()
                        + self.state.tolist(), float).reshape(8, 2)
        return {
            **(head or {}),
            "tremor_torque": rows[0],
            "reference": rows[1],
            "reference_velocity": rows[2],
            "applied_torque": rows[3],
            "delivered_torque": rows[4],
            "device_torque": rows[5],
            "angles": rows[6],
            "velocities": rows[7],
            "limit_violation": self.limit_violation(),
            "unstable": bool(self.unstable),
            "time": k * self.control_dt,
        }


class TawePhysics(WristPhysics):
    """The wrist inside the TAWE exoskeleton, driven by the motors at J1, J2 (N·m). The action box is the
    wrist-torque box mapped through J_u at neutral (see :mod:`wrist_gym.envs.tawe`); ``input_jacobian`` is
    J_u at the state where the last torque was applied (None before the first step).

    :param wrist: the wrist built with ``exo="tawe"``.
    :param args: the other arguments of :class:`WristPhysics`.
    :param kwargs: the keyword arguments of :class:`WristPhysics`.
    :raises ValueError: for a wrist without the TAWE, and as :class:`WristPhysics`.
    """

    exo = "tawe"

    def __init__(self, wrist: Wrist, *args: Any, **kwargs: Any) -> None:
        if wrist.loop is None:
            raise ValueError("TawePhysics needs Wrist(..., exo='tawe')")
        self.input_jacobian = None
        super().__init__(wrist, *args, **kwargs)

    def _action_bounds(self, torque_limits):
        low, high = torque_box(torque_limits)
        self.wrist.set_angles(0.0, 0.0)
        jacobian = self.wrist.input_jacobian()
        corners = np.array(list(itertools.product(*zip(low, high))))        # (4, 2) wrist torques
        motor = np.linalg.solve(jacobian.T, corners.T).T                   # u = J_u^{-T} τ
        self.neutral_input_jacobian = jacobian
        return motor.min(axis=0), motor.max(axis=0)

    def reset(self, *args: Any, **kwargs: Any) -> None:
        """:meth:`WristPhysics.reset`, and no input Jacobian until the first step.

        :param args: the arguments of :meth:`WristPhysics.reset`.
        :param kwargs: its keyword arguments.
        """
        self.input_jacobian = None
        super().reset(*args, **kwargs)

    def _apply(self, applied):
        self.input_jacobian = self.wrist.input_jacobian()
        self.wrist.apply_exo_torque(applied[0], applied[1])

    def wrist_torque(self) -> np.ndarray:
        """The motors' generalized torque J_uᵀ u on (FE, RUD) in the step just taken (after the device models).

        :returns: the (2,) torque, N·m (before the first step: the motor torque itself).
        """
        if self._device_models_on:
            return self._device_torque
        jacobian = self.input_jacobian
        return self.applied_torque if jacobian is None else jacobian.T @ self.applied_torque

    def _deliver(self, command):
        """Motor torques through the actuator; with a cuff, its torque on the hand (in wrist coordinates) is
        produced by the motors through J_u⁻ᵀ (the exo's links stay on the hand side of the spring)."""
        self.input_jacobian = jacobian = self.wrist.input_jacobian()
        delivered = self.actuator(command)
        self.delivered_torque[:] = delivered
        if self.cuff.ideal:
            self._device_torque[:] = jacobian.T @ delivered
            motor = delivered
        else:
            self._device_torque[:] = self.cuff(jacobian.T @ delivered, self.state)
            motor = np.linalg.solve(jacobian.T, self._device_torque)
        self.wrist.apply_exo_torque(float(motor[0]), float(motor[1]))

    def info(self, head: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """:meth:`WristPhysics.info` plus ``wrist_torque_equivalent``, the motors' J_uᵀ u on (FE, RUD).

        :param head: the items to put first (the task's reward terms and info).
        :returns: the plant's part of the env's ``info``.
        """
        info = super().info(head)
        # J_uᵀ u is the info's device torque already (wrist_torque(): the same product, or the cuff's torque)
        info["wrist_torque_equivalent"] = (np.zeros(2) if self.input_jacobian is None or self.step_index == 0
                                           else info["device_torque"].copy())
        return info


def _default_threads():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:            # not on Linux
        return os.cpu_count() or 1


class PhysicsBatch:
    """N physics objects of one model stepped together: :class:`WristPhysics`'s step over arrays with a
    leading N axis, bitwise the N objects' own steps.

    Each object keeps its own MjData, streams and devices; its ``state``, ``applied_torque`` and
    ``delivered_torque`` become rows of the batch's arrays (views: nothing is copied back per step). A step
    acts on the rows given to :meth:`before_step` (the others stay as they are)::

        batch.before_step(actions, rows)     # (N, 2) commands; rows: the env indices stepped
        batch.apply_muscle_torque(muscle)    # (len(rows), 2)
        batch.advance()                      # the physics on ``threads`` threads (mj_step releases the GIL)

    Rows with ideal devices and a tremor that does not react to the limb are vectorised; the others take
    their object's own :meth:`WristPhysics.before_step`. The state read, the divergence check and (TAWE) the
    J_u solve are vectorised for all rows. After :meth:`advance`, ``rows``/``sel`` name the rows stepped and
    ``state``, ``steps``, ``unstable``, ``applied``, ``reference`` (ρ, ρ̇ at the step's end), ``intended``
    (ρ, ρ̇ at its start) and ``tremor`` (the step's tremor torque) hold them.

    :param physics: the physics objects, of one model, action box and timing (envs of one id and kwargs).
    :param threads: the threads that step them (None: the usable CPUs; never more than the objects).
    :raises ValueError: for no physics, physics that differ in model, action box or timing, or a ``threads``
        that is not a positive integer.
    """

    def __init__(self, physics: Sequence[WristPhysics], threads: int | None = None) -> None:
        self.physics = list(physics)
        if not self.physics:
            raise ValueError("a PhysicsBatch needs at least one physics object")
        first = self.physics[0]
        wrist = first.wrist

        def signature(p):
            w = p.wrist
            return (type(p), p.action_low.tobytes(), p.action_high.tobytes(), p.substeps, p.control_dt,
                    p.episode_steps, p.equality_rows, [[i for i, _ in terms] for terms in w.angle_terms],
                    p.model.nu, p.model.nq, p.model.nv, w.torque_actuators, w.muscle_actuators,
                    w.n_equality_rows if p.exo else None)
        reference = signature(first)
        for i, p in enumerate(self.physics[1:], 1):
            if signature(p) != reference:
                raise ValueError(f"physics {i} differs from physics 0 in its model, action box or timing: a batch "
                                 f"steps envs of one id and kwargs")
        if threads is not None and not (isinstance(threads, (int, np.integer)) and threads >= 1):
            raise ValueError(f"threads must be a positive integer (or None: the usable CPUs), got {threads!r}")
        n = self.num = len(self.physics)
        self.threads = max(1, min(int(threads or _default_threads()), n))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self.tawe = first.exo == "tawe"
        self.control_dt, self.substeps, self.episode_steps = first.control_dt, first.substeps, first.episode_steps
        self._low, self._high = first.action_low.copy(), first.action_high.copy()
        self._motor_cols, self._muscle_cols = list(wrist.torque_actuators), list(wrist.muscle_actuators)
        model = first.model
        nu, nq, nv = model.nu, model.nq, model.nv
        self._nq = nq
        self._eq_rows = first.equality_rows
        self.state = np.zeros((n, 4))
        self.applied = np.zeros((n, 2))
        self.delivered = np.zeros((n, 2))
        for i, p in enumerate(self.physics):           # the objects' arrays become rows of the batch's
            self.state[i], self.applied[i], self.delivered[i] = p.state, p.applied_torque, p.delivered_torque
            p.state, p.applied_torque, p.delivered_torque = self.state[i], self.applied[i], self.delivered[i]
        # the device chain over arrays where every row has the same device models (DeviceBatch; on the TAWE
        # with J_u solved for all rows at once); otherwise each row with device models steps its own
        # (WristPhysics.before_step)
        self._devices = None
        models = ([p.sensors for p in self.physics], [p.actuator for p in self.physics],
                  [p.cuff for p in self.physics])
        if (all(p.device_models and not p.stateful_tremor for p in self.physics)
                and DeviceBatch.batchable(*models)):
            self._devices = DeviceBatch(*models)
            self.device_torque = np.zeros((n, 2))
            for i, p in enumerate(self.physics):
                self.device_torque[i] = p._device_torque
                p._device_torque = self.device_torque[i]
        self._control = np.zeros((n, nu))
        self._positions = np.zeros((n, nq + nv))
        self._warn_numbers = np.zeros((n, len(first._warning_numbers)), dtype=np.int64)
        self._efc = np.zeros((n, self._eq_rows))
        self._warnings = np.zeros(n, dtype=np.int64)
        self._previous = np.zeros((n, 4))
        self.steps = np.zeros(n, dtype=np.int64)
        self.unstable = np.zeros(n, dtype=bool)
        self.tremor = np.zeros((n, 2))
        self.reference = np.zeros((n, 4))
        self.intended = np.zeros((n, 4))
        self._simple = np.zeros(n, dtype=bool)
        #: every row's sensors are ideal (the sensed state is the state)
        self.ideal_sensors = all(p.sensors.ideal for p in self.physics)
        # Wrist.read_state's terms as (qpos/qvel column, coefficient) arrays over the 4 state entries, term by
        # term, one coefficient row per env
        terms = wrist.angle_terms
        self._state_terms = []
        for t in range(max(len(row) for row in terms)):
            if any(len(row) <= t for row in terms):        # (no joint variant has rows of unequal length)
                raise ValueError("the angle map's rows have unequal numbers of terms")
            columns = np.array([row[t][0] for row in terms] + [nq + row[t][0] for row in terms])
            coefficients = np.array([[row[t][1] for row in p.wrist.angle_terms] * 2 for p in self.physics])
            self._state_terms.append((columns, coefficients))
        self._kinematics_changed = [p.wrist.kinematics_changed for p in self.physics]
        if self.tawe:
            self._eq_jacobian = np.zeros((n, wrist.n_equality_rows, nv))
            self._input_jacobian = np.zeros((n, 2, 2))         # J_u of the vectorised rows' last step
            self._exo_qpos = np.asarray(wrist.loop.index)        # the six TAWE joints' qpos (the encoders)
        self._views = [(p._model, p._data, p._data.ctrl, p._data.qpos, p._data.qvel, p._warning_numbers,
                        p._efc_pos) for p in self.physics]
        self.rows, self.sel = [], slice(0, 0)
        for i in range(n):
            self.refresh(i)

    def refresh(self, i: int) -> None:
        """Take physics i's state after its reset (or any change made to it outside the batch).

        :param i: the physics' index in the batch.
        """
        p = self.physics[i]
        self._warnings[i] = p._warnings
        self.steps[i] = p.step_index
        self.unstable[i] = p.unstable
        self._control[i] = p.data.ctrl
        self._simple[i] = not p.device_models and not p.stateful_tremor
        if self._devices is not None:
            self._devices.load(i)

    def close(self) -> None:
        """Shut the thread pool down (the batch steps on the calling thread afterwards)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    # --- one control step --------------------------------------------------------------------------------
    def before_step(self, actions: np.ndarray, rows: Sequence[int]) -> None:
        """:meth:`WristPhysics.before_step` of the physics ``rows`` with the commands ``actions[rows]``.

        :param actions: the (N, 2) commands of all the envs, N·m (the rows not stepped are ignored).
        :param rows: the indices of the envs stepped (each once).
        """
        n = self.num
        self.rows = rows = list(rows)
        self.sel = sel = slice(None) if len(rows) == n else np.array(rows, dtype=np.intp)
        if not rows:
            return
        physics = self.physics
        applied = np.minimum(np.maximum(actions[sel], self._low), self._high)
        self._previous[sel] = self.state[sel]
        tremor, reference, intended = [], [], []
        block_steps = BLOCK_STEPS
        simple, control = self._simple, self._control
        (m0, m1) = self._motor_cols
        devices = self._devices
        for row, i in enumerate(rows):
            p = physics[i]
            if simple[i] or devices is not None:
                k = p.step_index
                j = k - p._block_start
                if j + 1 >= p._block_length:            # samples k and k + 1 must be in the block
                    p._load_block(k, min(block_steps, 2 * p._block_length))
                    j = 0
            else:                                        # its own before_step writes its MjData's controls
                p.before_step(float(actions[i, 0]), float(actions[i, 1]))
                control[i] = p._data.ctrl
                j = p.step_index - p._block_start
            tremor.append(p._tremor_list[j])
            intended.append(p._rho_list[j] + p._drho_list[j])             # (ρ1, ρ2, ρ̇1, ρ̇2) now
            reference.append(p._rho_list[j + 1] + p._drho_list[j + 1])     # and at the step's end
        self.tremor[sel], self.reference[sel], self.intended[sel] = tremor, reference, intended
        if devices is not None:               # WristPhysics._deliver of every row, over arrays
            index = np.asarray(rows, dtype=np.intp)
            if self.tawe:                     # TawePhysics._deliver: J_u now, the cuff on J_uᵀ u, motors J_u⁻ᵀ τ
                jacobian = self._jacobians_now(rows)
                transposed = np.swapaxes(jacobian, 1, 2)
                delivered = devices.actuate(index, applied)
                # ``jacobian.T @ delivered`` and ``np.linalg.solve(jacobian.T, torque)`` of each row, stacked (the
                # same products and LAPACK solves per row: the same bits, tested)
                equivalent = np.matmul(transposed, delivered[:, :, None])[:, :, 0]
                if devices.ideal_cuff:
                    torque, motor = equivalent, delivered
                else:
                    torque = devices.couple(index, equivalent, self.state[sel])
                    motor = np.linalg.solve(transposed, torque[:, :, None])[:, :, 0]
                for row, i in enumerate(rows):
                    physics[i].input_jacobian = jacobian[row]
            else:
                delivered, torque = devices.deliver(index, applied, self.state[sel])
                motor = torque
            bad = ~np.isfinite(motor).all(axis=1)
            if bad.any():                     # the apply_torque error, for the first row concerned
                tau = motor[int(np.flatnonzero(bad)[0])]
                raise ValueError(f"torques must be finite, got ({tau[0]}, {tau[1]})")
            self.applied[sel], self.delivered[sel], self.device_torque[sel] = applied, delivered, torque
            control[sel, m0], control[sel, m1] = motor[:, 0], motor[:, 1]
            return
        mask = simple[sel]
        if mask.all():
            self.applied[sel] = self.delivered[sel] = applied
            control[sel, m0], control[sel, m1] = applied[:, 0], applied[:, 1]
        elif mask.any():
            idx = np.asarray(rows)[mask]
            self.applied[idx] = self.delivered[idx] = applied[mask]
            control[idx, m0], control[idx, m1] = applied[mask, 0], applied[mask, 1]

    def apply_muscle_torque(self, muscle: np.ndarray) -> None:
        """The muscle torques (len(rows), 2) of the rows stepped.

        :param muscle: the (len(rows), 2) muscle torques on (FE, RUD), N·m.
        """
        if self.rows:
            t0, t1 = self._muscle_cols
            sel = self.sel
            self._control[sel, t0], self._control[sel, t1] = muscle[:, 0], muscle[:, 1]

    def advance(self) -> None:
        """The physics of the rows stepped (on the thread pool), then state, divergence and step index."""
        rows = self.rows
        if not rows:
            return
        self._run_threaded(self._physics, rows)
        self._after_step()

    def _jacobians_now(self, rows):
        """J_u (len(rows), 2, 2) of ``rows`` at their current positions (``TawePhysics._deliver``'s
        ``input_jacobian``): their equality Jacobians after ``mj_fwdPosition`` (on the thread pool), solved at
        once."""
        self._run_threaded(self._equality_jacobians, rows)
        return self.physics[rows[0]].wrist.input_jacobians(self._eq_jacobian[rows])

    def _equality_jacobians(self, rows):
        """Thread body: ``mj_fwdPosition`` of some rows and a copy of their equality Jacobians (into
        ``_eq_jacobian``)."""
        views, fwd_position = self._views, mujoco.mj_fwdPosition
        jac_out = self._eq_jacobian.reshape(self.num, -1)
        jac_size = jac_out.shape[1]
        for i in rows:
            model, data = views[i][:2]
            fwd_position(model, data)
            jac_out[i] = data.efc_J[:jac_size]

    def _run_threaded(self, body, rows):
        """``body(share)`` of ``rows`` split over the threads (the calling thread takes the first share)."""
        if self._pool is None or len(rows) < 2 * self.threads:     # too few envs to pay for the hand-over
            body(rows)
            return
        bounds = np.linspace(0, len(rows), self.threads + 1).round().astype(int).tolist()
        futures = [self._pool.submit(body, rows[a:b]) for a, b in zip(bounds[1:-1], bounds[2:])]
        try:
            body(rows[:bounds[1]])
        finally:
            for future in futures:
                future.result()     # re-raises a thread's exception

    def _physics(self, rows):
        """Thread body: the physics of some rows (the GIL is held only for the copies)."""
        views, control = self._views, self._control
        positions_out, warn_out, efc_out = self._positions, self._warn_numbers, self._efc
        nq, eq_rows, simple = self._nq, self._eq_rows, self._simple
        if self.tawe:                  # the equality Jacobians at the state the torque is applied in (J_u)
            self._equality_jacobians([i for i in rows if simple[i]])
        substeps = self.substeps
        step = mujoco.mj_step
        for i in rows:
            model, data, ctrl, qpos, qvel, warnings, efc_pos = views[i]
            ctrl[:] = control[i]
            step(model, data, nstep=substeps)
            out = positions_out[i]
            out[:nq] = qpos
            out[nq:] = qvel
            warn_out[i] = warnings
            if eq_rows:
                efc_out[i] = efc_pos[:eq_rows]

    def _after_step(self):
        """:meth:`WristPhysics.after_step` of the rows stepped, over arrays."""
        sel = self.sel
        positions = self._positions[sel]                       # (qpos, qvel) of each env
        state = 0.0                                            # Wrist.read_state: sum(c * qpos[i]), from 0
        for columns, coefficients in self._state_terms:
            state = state + coefficients[sel] * positions[:, columns]
        count = self._warn_numbers[sel][:, _BAD_WARNINGS].sum(axis=1)
        unstable = count != self._warnings[sel]
        self._warnings[sel] = count
        unstable |= ~np.isfinite(state.sum(axis=1))
        if self._eq_rows:
            unstable |= np.abs(self._efc[sel]).max(axis=1) > CONSTRAINT_DIVERGENCE
        if unstable.any():                                    # the last finite state, never the reset one
            state[unstable] = self._previous[sel][unstable]
        self.state[sel] = state
        self.unstable[sel] = unstable
        steps = self.steps[sel] + 1
        self.steps[sel] = steps
        physics, stale = self.physics, self._kinematics_changed
        for i, k, w, u in zip(self.rows, steps.tolist(), count.tolist(), unstable.tolist()):
            p = physics[i]
            p.step_index, p._warnings, p.unstable = k, w, u
            stale[i]()
        if self.tawe:
            self._input_jacobians()

    def _input_jacobians(self):
        """J_u of the vectorised rows from their equality Jacobians, solved at once (as TawePhysics._apply)."""
        rows = [i for i in self.rows if self._simple[i]]
        if not rows:
            return
        jacobians = self.physics[rows[0]].wrist.input_jacobians(self._eq_jacobian[rows])
        self._input_jacobian[rows] = jacobians
        physics = self.physics
        for row, i in enumerate(rows):
            physics[i].input_jacobian = jacobians[row]

    def truncated(self) -> np.ndarray:
        """:meth:`WristPhysics.truncated` of the rows stepped.

        :returns: a (len(rows),) bool array.
        """
        return self.unstable[self.sel] | (self.steps[self.sel] >= self.episode_steps)

    def wrist_torque(self) -> np.ndarray:
        """:meth:`WristPhysics.wrist_torque` (len(rows), 2) of the rows stepped.

        :returns: a (len(rows), 2) array, N·m.
        """
        sel, physics = self.sel, self.physics
        u = self.applied[sel]
        if self._devices is not None:
            return self.device_torque[sel].copy()
        if not self.tawe and self._simple[sel].all():
            return u.copy()
        if self.tawe and self._simple[sel].all():
            # J_uᵀ u as ``jacobian.T @ applied``: one stacked matmul runs the same product per env (the same
            # bits, tested; an elementwise a*b + c*d would not be: BLAS fuses the multiply-adds)
            return np.matmul(np.swapaxes(self._input_jacobian[sel], 1, 2), u[:, :, None])[:, :, 0]
        return np.array([physics[i].wrist_torque() for i in self.rows], float).reshape(len(self.rows), 2)

    def sensed_state(self) -> np.ndarray:
        """:meth:`WristPhysics.sensed_state` of the rows stepped (once per step: a sensor model advances).

        :returns: a (len(rows), 4) array, rad and rad/s.
        """
        sel, rows = self.sel, self.rows
        if self.ideal_sensors:
            return self.state[sel].copy()
        if self._devices is not None:
            exo_angles = self._positions[sel][:, self._exo_qpos] if self.tawe else None
            return self._devices.sense(np.asarray(rows, dtype=np.intp), self.state[sel], exo_angles)
        return np.array([self.physics[i].sensed_state() for i in rows], float).reshape(len(rows), 4)

    def info(self) -> dict[str, np.ndarray]:
        """:meth:`WristPhysics.info` of the rows stepped, as arrays (the same keys, order and bits).

        :returns: each key's values over the rows stepped, a leading axis of len(rows).
        """
        sel = self.sel
        state, u = self.state[sel], self.applied[sel]
        reference = self.reference[sel]
        q = state[:, :2]
        violation = ~(((ROM_LOW <= q) & (q <= ROM_HIGH)).all(axis=1)
                      & (np.abs(state[:, 2:]) <= VELOCITY_LIMIT).all(axis=1))
        torque = self.wrist_torque()
        info = {"tremor_torque": self.tremor[sel].copy(), "reference": reference[:, :2].copy(),
                "reference_velocity": reference[:, 2:].copy(), "applied_torque": u,
                "delivered_torque": self.delivered[sel].copy(), "device_torque": torque,
                "angles": q.copy(), "velocities": state[:, 2:].copy(), "limit_violation": violation,
                "unstable": self.unstable[sel].copy(), "time": self.steps[sel] * self.control_dt}
        if self.tawe:
            info["wrist_torque_equivalent"] = torque.copy()
        return info
