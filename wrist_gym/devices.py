"""What the device really senses and does: sensor, actuator and cuff models between the controller and the wrist.

Each is a seeded, documented, overridable model with presets ``"ideal"`` (the default: the controller reads the
simulation's state and its torque acts instantly and rigidly, as before) and ``"realistic"``; a dict overrides
single values (``sensors={"latency_steps": 2}`` starts from ``realistic``). Env kwargs: ``sensors=``,
``actuator=``, ``cuff=``.

Sensors (the wrist angles a controller gets are an *estimate*, never the simulation's state):

| device | realistic model | values (source / reasoning) |
|---|---|---|
| Wrist-v1: IMUs on forearm and hand | relative orientation of a forearm and a hand IMU: white noise + a bias that drifts (random walk); rates from the gyros: white noise + a constant bias | angle noise 0.1° sd (fused 9-axis IMUs, static accuracy 0.1–0.5°), bias random walk 0.02°/√s (drift of fused heading/tilt), gyro noise 0.3 °/s sd and bias U(±0.2) °/s (MEMS gyros) |
| TAWE-v1: joint encoders | the six 14-bit joint encoders J1..J6, quantised, through the exoskeleton's own forward kinematics (assets/tawe.xml alone) to the cuff's, hence the hand's, orientation; rates by backward difference | quantum 2π/2¹⁴ = 3.8e-4 rad per joint; the cuff strapped on at neutral (its orientation on the hand known); the nominal (ellipsoidal) joint's (q1, q2) = (θy, θx) of R = Rz Ry Rx; rates by backward difference low-passed at 50 Hz |
| both | sample and latency | 500 Hz (the control rate); 1 control period (2 ms: acquisition + bus) |

Simplification (documented): the IMUs' relative-orientation error is expressed directly as (FE, RUD) angle
errors. ``forward_kinematics=0`` quantises the wrist angles themselves instead of solving the TAWE's forward
kinematics (faster, for studies).

Actuator: transport delay ``delay_steps`` control periods, rate limit ``rate_limit`` N·m/s, then the motor's
current loop as a first-order lag of time constant ``time_constant`` (realistic: 1 step = 2 ms CAN bus,
200 N·m/s, 5 ms ≈ 30 Hz torque bandwidth of a geared wearable drive); saturation is the env's action box.

Cuff: the soft tissue and strap between device and hand as a torsional spring–damper in the wrist's (FE, RUD)
coordinates, between a motor-side inertia and the hand: τ_hand = k(θ_m − q) + b(θ̇_m − q̇),
J θ̈_m = τ_device − τ_hand (realistic: k = 20 N·m/rad, b = 0.2 N·m·s/rad, J = 2e-4 kg·m² reflected; soft
tissue under a cuff is 1–10 kN/m, i.e. 10–60 N·m/rad about the wrist at 5–8 cm lever arms). On TAWE-v1 the
exoskeleton's links stay on the hand side of the spring (the weld is kept; documented simplification).

Bounds, checked at construction (a ``ValueError`` names the option, its value and the valid range): every
option is a finite number >= 0; ``latency_steps`` and ``delay_steps`` are integers in 0..``MAX_DELAY_STEPS``
(1000 control periods, 2 s at 500 Hz: each is a buffer entry), ``substeps`` an integer in
1..``MAX_CUFF_SUBSTEPS`` (1000), ``forward_kinematics`` 0 or 1, the cuff's ``inertia`` > 0 (it divides), and
the cuff's integration must be stable at the control period (h²k/J + 2hb/J < 4 with h = dt/substeps; the error
gives the substeps needed); ``kind`` is ``"imu"`` or ``"encoder"`` (a dict with ``kind`` starts from that
kind's realistic preset).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .exoskeleton import tawe_model

if TYPE_CHECKING:
    from collections.abc import Mapping
    from typing import Any

SENSOR_PRESETS = {
    "ideal": None,
    "realistic-imu": {"kind": "imu", "angle_noise": math.radians(0.1), "bias_walk": math.radians(0.02),
                      "rate_noise": math.radians(0.3), "rate_bias": math.radians(0.2), "latency_steps": 1},
    "realistic-encoder": {"kind": "encoder", "quantum": 2 * math.pi / 2**14, "rate_cutoff_hz": 50.0,
                          "latency_steps": 1, "forward_kinematics": 1},
}
#: the sensors of the identification's calibration record (:mod:`wrist_gym.identification`), the same devices
#: as :data:`SENSOR_PRESETS` read at the control rate: the encoders' 14-bit quantum with ±1 count of jitter and a
#: 0.05° zero offset left after a zero-pose calibration; the IMUs' angle noise of ``realistic-imu``, plus the
#: constant mounting error of each IMU on its segment (0.5°, drawn per run: a calibration sees the mounting,
#: which the relative-orientation drift of ``realistic-imu`` does not model); the motor-current torque estimate
#: with 0.02 N·m of white noise and a 2 % torque-constant error. ``imu_rate`` 0: every control step.
CALIBRATION_SENSOR_PRESETS = {
    "ideal": {"encoder_bits": 0, "encoder_noise": 0.0, "encoder_bias": 0.0, "imu_noise": 0.0, "imu_bias": 0.0,
              "imu_rate": 0.0, "torque_noise": 0.0, "torque_scale": 0.0},
    "realistic": {"encoder_bits": 14, "encoder_noise": SENSOR_PRESETS["realistic-encoder"]["quantum"],
                  "encoder_bias": math.radians(0.05), "imu_noise": SENSOR_PRESETS["realistic-imu"]["angle_noise"],
                  "imu_bias": math.radians(0.5), "imu_rate": 0.0, "torque_noise": 0.02, "torque_scale": 0.02},
}
ACTUATOR_PRESETS = {"ideal": None, "realistic": {"delay_steps": 1, "rate_limit": 200.0, "time_constant": 0.005}}
CUFF_PRESETS = {"ideal": None, "realistic": {"stiffness": 20.0, "damping": 0.2, "inertia": 2e-4, "substeps": 8}}
PRESET_NAMES = ("ideal", "realistic")
SENSOR_KINDS = ("imu", "encoder")
#: the longest sensor latency (``latency_steps``) and actuator transport delay (``delay_steps``), in control
#: periods (2 s at 500 Hz); each period is an entry of a buffer
MAX_DELAY_STEPS = 1000
#: the most cuff integration steps per control period (``substeps``)
MAX_CUFF_SUBSTEPS = 1000
#: integer options: name -> (low, high)
_INTEGER_OPTIONS = {"latency_steps": (0, MAX_DELAY_STEPS), "delay_steps": (0, MAX_DELAY_STEPS),
                    "substeps": (1, MAX_CUFF_SUBSTEPS), "forward_kinematics": (0, 1)}
#: options that divide: finite and > 0
_POSITIVE_OPTIONS = ("inertia",)


def _spec(value, presets, name, default_realistic):
    """None for ideal, else a dict of the realistic preset updated with the user's values (checked)."""
    if value is None or value == "ideal":
        return None
    if value == "realistic":
        return dict(presets[default_realistic])
    if isinstance(value, dict):
        if "kind" in value:                       # the sensors' kind: start from that kind's preset
            if value["kind"] not in SENSOR_KINDS:
                raise ValueError(f"{name} option 'kind' must be one of {', '.join(SENSOR_KINDS)}, got "
                                 f"{value['kind']!r}")
            default_realistic = f"realistic-{value['kind']}"
        spec = dict(presets[default_realistic])
        unknown = sorted(set(value) - set(spec))
        if unknown:
            raise ValueError(f"unknown {name} option(s) {unknown}; valid: {', '.join(sorted(spec))}")
        spec.update(value)
        for key, v in spec.items():
            if key == "kind":
                continue
            if key in _INTEGER_OPTIONS:
                low, high = _INTEGER_OPTIONS[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v != int(v) \
                        or not low <= v <= high:
                    raise ValueError(f"{name} option {key!r} must be an integer in {low}..{high}, got {v!r}")
                spec[key] = int(v)
            elif not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} option {key!r} must be a non-negative finite number, got {v!r}")
            elif key in _POSITIVE_OPTIONS and not v > 0:
                raise ValueError(f"{name} option {key!r} must be finite and > 0 (it divides), got {v!r}")
        return spec
    raise ValueError(f"{name} must be one of {', '.join(PRESET_NAMES)} or a dict of options, got {value!r}")


class Sensors:
    """The device's estimate of (q1, q2, q̇1, q̇2) from its sensors; ``measure(state)`` once per control step.

    IMUs (the default on the bare wrist) add white noise and a drifting bias to the angles and noise and a
    constant bias to the rates; encoders (the default on the TAWE) quantise the joint angles and differentiate
    them; either delivers its estimate ``latency_steps`` control periods late (see the module docstring).

    :param value: ``"ideal"`` (or None: the state itself), ``"realistic"``, or a dict of options over the
        realistic preset of the kind (``"kind"``: ``"imu"`` or ``"encoder"``).
    :param exo: the exoskeleton (``"tawe"``: encoders by default) or None (IMUs by default).
    :param dt: the control period, s.
    :raises ValueError: for an unknown preset, kind or option, or an option out of its range.
    """

    def __init__(self, value: str | Mapping[str, Any] | None, exo: str | None, dt: float) -> None:
        self.spec = _spec(value, SENSOR_PRESETS, "sensors", "realistic-encoder" if exo else "realistic-imu")
        self.dt = float(dt)
        self.ideal = self.spec is None
        self._buffer = []

    def reset(self, rng: np.random.Generator, state: np.ndarray, exo_angles: np.ndarray | None = None) -> None:
        """Start an episode at ``state`` (and the exo's joint angles, for an encoder on the TAWE).

        Draws the rate bias and fills the latency buffer with the first estimate.

        :param rng: the generator of the sensor noise and biases.
        :param state: the initial (q1, q2, q̇1, q̇2), rad and rad/s.
        :param exo_angles: the exoskeleton's six joint angles, rad (encoders on the TAWE; None otherwise).
        """
        if self.ideal:
            return
        s = self.spec
        self.rng = rng
        self._bias = (0.0, 0.0)
        self._rate_bias = (rng.uniform(-1, 1, 2) * s.get("rate_bias", 0.0) if s["kind"] == "imu" else np.zeros(2)).tolist()
        self._previous = None
        self._rate = np.zeros(2)
        n = int(s["latency_steps"]) + 1
        first = self._estimate(np.asarray(state, float), exo_angles)
        self._buffer = [first.copy() for _ in range(n)]
        self._head = 0

    def _estimate(self, state, exo_angles=None):
        s, rng = self.spec, self.rng
        q, dq = state[:2], state[2:]
        if s["kind"] == "imu":            # per axis in Python floats: the same IEEE operations as over arrays
            walk = s["bias_walk"] * math.sqrt(self.dt)
            w0, w1 = rng.standard_normal(2).tolist()
            self._bias = b0, b1 = (self._bias[0] + walk * w0, self._bias[1] + walk * w1)
            a0, a1 = rng.standard_normal(2).tolist()
            r0, r1 = rng.standard_normal(2).tolist()
            q0, q1, dq0, dq1 = (float(v) for v in state[:4])
            noise, rate_noise = s["angle_noise"], s["rate_noise"]
            return np.array([(q0 + b0) + noise * a0, (q1 + b1) + noise * a1,
                             (dq0 + self._rate_bias[0]) + rate_noise * r0, (dq1 + self._rate_bias[1]) + rate_noise * r1])
        quantum = s["quantum"]
        if s.get("forward_kinematics") and exo_angles is not None:
            encoders = np.round(exo_angles / quantum) * quantum if quantum > 0 else np.asarray(exo_angles, float)
            angles = self._forward_kinematics(encoders)
        else:
            angles = np.round(q / quantum) * quantum if quantum > 0 else q.copy()
        if self._previous is None:
            self._previous = angles
            self._rate = np.zeros(2)
        raw = (angles - self._previous) / self.dt
        alpha = 1.0 - math.exp(-2 * math.pi * s["rate_cutoff_hz"] * self.dt)
        self._rate = self._rate + alpha * (raw - self._rate)
        self._previous = angles
        return np.concatenate([angles, self._rate])

    def _forward_kinematics(self, encoders):
        """(q1, q2) from the six encoder angles: the exo's own model gives the cuff's orientation, the cuff's
        known mounting the hand's, and the nominal ellipsoidal joint (θy, θx) of R = Rz(θz) Ry(θy) Rx(θx)."""
        if getattr(self, "_exo", None) is None:
            self._exo = tawe_model()
            self._mount = self._exo.neutral[0].T                 # hand = cuff · (cuff at neutral)ᵀ
        rotation = self._exo.cuff_pose(encoders)[0] @ self._mount
        return np.array([-math.asin(max(-1.0, min(1.0, rotation[2, 0]))), math.atan2(rotation[2, 1], rotation[2, 2])])

    def measure(self, state: np.ndarray, exo_angles: np.ndarray | None = None) -> np.ndarray:
        """The estimate available now: the one made ``latency_steps`` control periods ago.

        Makes this step's estimate (the noise advances: once per control step).

        :param state: the true (q1, q2, q̇1, q̇2) now, rad and rad/s.
        :param exo_angles: the exoskeleton's six joint angles now, rad (encoders on the TAWE; None otherwise).
        :returns: the (4,) estimate (``state`` itself with ideal sensors).
        """
        if self.ideal:
            return state
        n = len(self._buffer)
        self._buffer[self._head] = self._estimate(np.asarray(state, float), exo_angles)
        self._head = (self._head + 1) % n
        return self._buffer[self._head].copy()          # the oldest entry


class Actuator:
    """Delay, rate limit and current-loop lag between the commanded and the delivered motor torque.

    Calling it with the command of a control step returns the torque delivered over that step.

    :param value: ``"ideal"`` (or None: the command acts at once), ``"realistic"``, or a dict of options over the
        realistic preset (``delay_steps``, ``rate_limit``, ``time_constant``).
    :param dt: the control period, s.
    :raises ValueError: for an unknown preset or option, or an option out of its range.
    """

    def __init__(self, value: str | Mapping[str, Any] | None, dt: float) -> None:
        self.spec = _spec(value, ACTUATOR_PRESETS, "actuator", "realistic")
        self.dt = float(dt)
        self.ideal = self.spec is None

    def reset(self) -> None:
        """Start an episode: the delay line, the rate limiter and the lag at zero torque."""
        if self.ideal:
            return
        self._queue = [(0.0, 0.0) for _ in range(int(self.spec["delay_steps"]) + 1)]
        self._head = 0
        self._limited = (0.0, 0.0)
        self._output = (0.0, 0.0)
        tau = self.spec["time_constant"]
        self._alpha = 1.0 - math.exp(-self.dt / tau) if tau > 0 else 1.0

    def __call__(self, command):
        if self.ideal:
            return command
        # per axis in Python floats: the same IEEE operations as over (2,) arrays (np.clip is min(max(x, lo), hi))
        n = len(self._queue)
        c0, c1 = (float(v) for v in command)
        self._queue[self._head] = (c0, c1)
        self._head = (self._head + 1) % n
        d0, d1 = self._queue[self._head]
        l0, l1 = self._limited
        if self.spec["rate_limit"] > 0:
            step = self.spec["rate_limit"] * self.dt
            l0 = l0 + min(max(d0 - l0, -step), step)
            l1 = l1 + min(max(d1 - l1, -step), step)
        else:
            l0, l1 = d0, d1
        self._limited = (l0, l1)
        o0, o1 = self._output
        alpha = self._alpha
        self._output = (o0 + alpha * (l0 - o0), o1 + alpha * (l1 - o1))
        return np.array(self._output)


class Cuff:
    """Torsional spring–damper between a motor-side inertia and the hand, in (FE, RUD) coordinates.

    Calling it with the device's torque and the hand's state returns the torque on the hand over the next
    control step (semi-implicit Euler in ``substeps`` steps).

    :param value: ``"ideal"`` (or None: a rigid cuff), ``"realistic"``, or a dict of options over the realistic
        preset (``stiffness``, ``damping``, ``inertia``, ``substeps``).
    :param dt: the control period, s.
    :raises ValueError: for an unknown preset or option, an option out of its range, or an integration that is
        unstable at ``dt`` (the message gives the substeps needed).
    """

    def __init__(self, value: str | Mapping[str, Any] | None, dt: float) -> None:
        self.spec = _spec(value, CUFF_PRESETS, "cuff", "realistic")
        self.dt = float(dt)
        self.ideal = self.spec is None
        if not self.ideal:
            self._check_stable()

    def _check_stable(self):
        """Semi-implicit Euler on the spring–damper–inertia is stable iff h²k/J + 2hb/J < 4 (h = dt/substeps)."""
        s = self.spec
        k, b, inertia, n = s["stiffness"], s["damping"], s["inertia"], s["substeps"]
        h = self.dt / n
        if h * h * k / inertia + 2 * h * b / inertia < 4:
            return
        # the largest stable step: k h² + 2 b h − 4 J < 0
        h_max = ((-2 * b + math.sqrt(4 * b * b + 16 * k * inertia)) / (2 * k)) if k > 0 else 2 * inertia / b
        needed = math.floor(self.dt / h_max) + 1
        raise ValueError(f"cuff options inertia={inertia!r}, stiffness={k!r}, damping={b!r}, substeps={n!r} make "
                         f"its integration unstable at the control period {self.dt:g} s (needs h²k/J + 2hb/J < 4, "
                         f"h = dt/substeps): raise 'substeps' to >= {needed}"
                         f"{f' (at most {MAX_CUFF_SUBSTEPS})' if needed <= MAX_CUFF_SUBSTEPS else ''} or 'inertia'")

    def reset(self, state: np.ndarray) -> None:
        """Start an episode: the motor side at the hand's angles and velocities, the spring relaxed.

        :param state: the initial (q1, q2, q̇1, q̇2), rad and rad/s.
        """
        if self.ideal:
            return
        self.theta = np.array(state[:2], float)
        self.omega = np.array(state[2:], float)
        self.torque = np.zeros(2)

    def __call__(self, device_torque, state):
        """The torque on the hand over the next control step, given the device's torque and the hand's state."""
        if self.ideal:
            return device_torque
        s = self.spec
        k, b, inertia = s["stiffness"], s["damping"], s["inertia"]
        n = s["substeps"]
        h = self.dt / n
        q0, q1, dq0, dq1 = (float(v) for v in state[:4])
        u0, u1 = (float(v) for v in device_torque)
        theta0, theta1 = self.theta.tolist()
        omega0, omega1 = self.omega.tolist()
        sum0 = sum1 = 0.0
        # semi-implicit Euler; the hand's motion over the step extrapolated. Per axis in Python floats: the same
        # IEEE operations in the same order as over (2,) arrays (the same bits), without a ufunc call each
        for i in range(n):
            t = i * h
            tau0 = k * (theta0 - (q0 + dq0 * t)) + b * (omega0 - dq0)
            tau1 = k * (theta1 - (q1 + dq1 * t)) + b * (omega1 - dq1)
            omega0 = omega0 + h * (u0 - tau0) / inertia
            omega1 = omega1 + h * (u1 - tau1) / inertia
            theta0 = theta0 + h * omega0
            theta1 = theta1 + h * omega1
            sum0 += tau0
            sum1 += tau1
        self.theta = np.array([theta0, theta1])
        self.omega = np.array([omega0, omega1])
        self.torque = np.array([sum0 / n, sum1 / n])
        return self.torque.copy()


class DeviceBatch:
    """The device chain (actuator, cuff, IMU or encoder sensors) of N envs over arrays, for
    :class:`wrist_gym.physics.PhysicsBatch`: the same IEEE operations per element as the scalar models, so the
    same bits (tested against single envs). On the TAWE the encoders' forward kinematics stays each row's own
    (:meth:`Sensors._forward_kinematics`, the exo's model), the quantisation, rates and latency are batched.

    It holds the device state of its rows between resets: :meth:`load` copies a row's state from its scalar
    models after the env's reset (the scalar models make the reset's own draws), and the batch steps it from
    there (the scalar models keep the state of their reset).

    :param sensors: every row's :class:`Sensors` (one spec for all).
    :param actuators: every row's :class:`Actuator` (one spec for all).
    :param cuffs: every row's :class:`Cuff` (one spec for all).
    :raises ValueError: for rows of different specs (use each row's own models).
    """

    def __init__(self, sensors: list[Sensors], actuators: list[Actuator], cuffs: list[Cuff]) -> None:
        if not self.batchable(sensors, actuators, cuffs):
            raise ValueError("a DeviceBatch needs rows of one sensors, actuator and cuff spec")
        n = len(sensors)
        self.sensors, self.actuators, self.cuffs = sensors, actuators, cuffs
        s, a, c = sensors[0], actuators[0], cuffs[0]
        self.ideal_sensors, self.ideal_actuator, self.ideal_cuff = s.ideal, a.ideal, c.ideal
        self.dt = a.dt
        if not a.ideal:
            self._queue = np.zeros((n, int(a.spec["delay_steps"]) + 1, 2))
            self._act_head = np.zeros(n, dtype=np.intp)
            self._limited, self._output = np.zeros((n, 2)), np.zeros((n, 2))
            self._rate_limit = a.spec["rate_limit"]
            tau = a.spec["time_constant"]
            self._alpha = 1.0 - math.exp(-a.dt / tau) if tau > 0 else 1.0
        if not c.ideal:
            self._theta, self._omega = np.zeros((n, 2)), np.zeros((n, 2))
        self.encoders = not s.ideal and s.spec["kind"] == "encoder"
        if not s.ideal:
            self._buffer = np.zeros((n, int(s.spec["latency_steps"]) + 1, 4))
            self._sense_head = np.zeros(n, dtype=np.intp)
            self._bias, self._rate_bias = np.zeros((n, 2)), np.zeros((n, 2))
            self._previous, self._rate = np.zeros((n, 2)), np.zeros((n, 2))

    @staticmethod
    def batchable(sensors: list[Sensors], actuators: list[Actuator], cuffs: list[Cuff]) -> bool:
        """Whether rows with these models can be stepped as one batch.

        :param sensors: every row's sensors.
        :param actuators: every row's actuator.
        :param cuffs: every row's cuff.
        :returns: one spec per model for all rows.
        """
        return bool(sensors) and not (any(s.spec != sensors[0].spec for s in sensors)
                                      or any(a.spec != actuators[0].spec for a in actuators)
                                      or any(c.spec != cuffs[0].spec for c in cuffs))

    def load(self, i: int) -> None:
        """Take row i's device state from its scalar models (after its env's reset).

        :param i: the row (a row whose models were never reset keeps zeros: its env's reset loads it).
        """
        if not self.ideal_actuator and hasattr(self.actuators[i], "_queue"):
            a = self.actuators[i]
            self._queue[i] = a._queue
            self._act_head[i] = a._head
            self._limited[i], self._output[i] = a._limited, a._output
        if not self.ideal_cuff and hasattr(self.cuffs[i], "theta"):
            self._theta[i], self._omega[i] = self.cuffs[i].theta, self.cuffs[i].omega
        if not self.ideal_sensors and hasattr(self.sensors[i], "rng"):
            s = self.sensors[i]
            self._buffer[i] = s._buffer
            self._sense_head[i] = s._head
            self._bias[i], self._rate_bias[i] = s._bias, s._rate_bias
            if self.encoders:
                self._previous[i], self._rate[i] = s._previous, s._rate

    def deliver(self, rows: np.ndarray, command: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`Actuator.__call__` then :meth:`Cuff.__call__` of ``rows`` (the bare wrist's chain).

        :param rows: the rows' indices.
        :param command: their (len(rows), 2) clipped commands, N·m.
        :param state: their (len(rows), 4) states (q, q̇) now.
        :returns: (the delivered motor torques, the torques on the hand), each (len(rows), 2).
        """
        delivered = self.actuate(rows, command)
        return delivered, self.couple(rows, delivered, state)

    def actuate(self, rows: np.ndarray, command: np.ndarray) -> np.ndarray:
        """:meth:`Actuator.__call__` of ``rows``.

        :param rows: the rows' indices.
        :param command: their (len(rows), 2) clipped commands, N·m.
        :returns: the delivered motor torques, (len(rows), 2) (a new array).
        """
        if self.ideal_actuator:
            return command.copy()
        queue, head = self._queue, self._act_head
        queue[rows, head[rows]] = command
        head[rows] = (head[rows] + 1) % queue.shape[1]
        delayed = queue[rows, head[rows]]
        limited = self._limited[rows]
        if self._rate_limit > 0:
            step = self._rate_limit * self.dt
            limited = limited + np.minimum(np.maximum(delayed - limited, -step), step)
        else:
            limited = delayed
        output = self._output[rows]
        output = output + self._alpha * (limited - output)
        self._limited[rows], self._output[rows] = limited, output
        return output

    def couple(self, rows: np.ndarray, torque: np.ndarray, state: np.ndarray) -> np.ndarray:
        """:meth:`Cuff.__call__` of ``rows``: the torque on the hand over the next step.

        :param rows: the rows' indices.
        :param torque: the device's (len(rows), 2) torques on (FE, RUD), N·m.
        :param state: their (len(rows), 4) states (q, q̇) now.
        :returns: the torques on the hand, (len(rows), 2) (a new array).
        """
        if self.ideal_cuff:
            return torque.copy()
        spec = self.cuffs[0].spec
        k, b, inertia, n = spec["stiffness"], spec["damping"], spec["inertia"], spec["substeps"]
        h = self.dt / n
        q, dq = state[:, :2], state[:, 2:]
        theta, omega = self._theta[rows], self._omega[rows]
        total = np.zeros((len(rows), 2))
        for i in range(n):                  # Cuff.__call__'s operations, elementwise over the rows
            t = i * h
            tau = k * (theta - (q + dq * t)) + b * (omega - dq)
            omega = omega + h * (torque - tau) / inertia
            theta = theta + h * omega
            total += tau
        self._theta[rows], self._omega[rows] = theta, omega
        return total / n

    def sense(self, rows: np.ndarray, state: np.ndarray, exo_angles: np.ndarray | None = None) -> np.ndarray:
        """:meth:`Sensors.measure` of ``rows`` (each row's draws from its own generator, in the scalar order).

        :param rows: the rows' indices.
        :param state: their (len(rows), 4) true states.
        :param exo_angles: their (len(rows), 6) exoskeleton joint angles (encoders on the TAWE; None otherwise).
        :returns: the (len(rows), 4) estimates available now.
        """
        if self.ideal_sensors:
            return state.copy()
        spec = self.sensors[0].spec
        estimate = np.empty((len(rows), 4))
        if self.encoders:                    # Sensors._estimate's encoder branch, elementwise over the rows
            quantum = spec["quantum"]
            if spec.get("forward_kinematics") and exo_angles is not None:
                encoders = np.round(exo_angles / quantum) * quantum if quantum > 0 else np.asarray(exo_angles, float)
                sensors = self.sensors
                angles = np.array([sensors[i]._forward_kinematics(e) for i, e in zip(rows.tolist(), encoders)],
                                  float).reshape(len(rows), 2)
            else:
                q = state[:, :2]
                angles = np.round(q / quantum) * quantum if quantum > 0 else q.copy()
            raw = (angles - self._previous[rows]) / self.dt
            alpha = 1.0 - math.exp(-2 * math.pi * spec["rate_cutoff_hz"] * self.dt)
            rate = self._rate[rows]
            rate = rate + alpha * (raw - rate)
            self._rate[rows], self._previous[rows] = rate, angles
            estimate[:, :2], estimate[:, 2:] = angles, rate
        else:
            draws = np.empty((len(rows), 3, 2))
            sensors = self.sensors
            for row, i in enumerate(rows.tolist()):
                rng = sensors[i].rng
                draws[row, 0], draws[row, 1], draws[row, 2] = (rng.standard_normal(2), rng.standard_normal(2),
                                                               rng.standard_normal(2))
            bias = self._bias[rows] + spec["bias_walk"] * math.sqrt(self.dt) * draws[:, 0]
            self._bias[rows] = bias
            estimate[:, :2] = (state[:, :2] + bias) + spec["angle_noise"] * draws[:, 1]
            estimate[:, 2:] = (state[:, 2:] + self._rate_bias[rows]) + spec["rate_noise"] * draws[:, 2]
        buffer, head = self._buffer, self._sense_head
        buffer[rows, head[rows]] = estimate
        head[rows] = (head[rows] + 1) % buffer.shape[1]
        return buffer[rows, head[rows]]
