"""The person inside the simulation: a model of their motor control of the wrist.

In the ``suppress`` task (``task="suppress"``) the wrist moves by the person's own muscles towards an intended
motion ρ(t) that the exoskeleton does not see. :class:`Person` produces the muscle torque on (FE, RUD) from

* **feed-forward** from the person's internal model of their *own* wrist: the reduced model of
  :mod:`wrist_gym.reduced_model` with the person's hand and passive impedance, *without* the exoskeleton (a person
  does not know the device's inertia or weight). τ_ff = M(ρ) ρ̈ + C(ρ, ρ̇) ρ̇ − g(ρ) + K ρ + B ρ̇, evaluated
  ``feedforward_lead`` ahead (the CNS anticipates its own activation lag) at knots every ``feedforward_knot``
  seconds and interpolated linearly (ρ is slower than 2 Hz, so the interpolation error is negligible and the
  0.4 ms model evaluation stays off most steps);
* **delayed reflex feedback** on the error x − ρ between the sensed and the intended state: a short-latency
  (spinal stretch) loop of stiffness and damping after ``short_latency_delay``, a long-latency (transcortical)
  stiffness loop after ``long_latency_delay``, and a slow voluntary correction (integral of the error seen
  after ``voluntary_delay``, the visual/voluntary reaction time) that removes a steady error such as the
  unknown weight of a device within about a second;
* **muscle activation dynamics**: each axis is driven by an antagonist pair (extensor/flexor, radial/ulnar
  deviators). The net command τ_d is split into the pair's excitations e = max(±τ_d, 0)/T_max ∈ [0, 1]; each
  activation follows the first-order dynamics ȧ = (e − a)/τ with τ = ``activation_time`` when e > a and
  ``deactivation_time`` otherwise ([Thelen2003] / [Millard2013] style), discretised exactly at the control
  period; the net torque is T_ext a_ext − T_flex a_flex. The **strength limits** T_max are the MPC paper's
  ([Samal2023]) maximal isometric torques (flexion 12, extension 7, radial 11, ulnar 9.5 N·m; the means of
  [Delp1996]), so saturation is physical;
* the **passive impedance** is not part of this class: it is the MuJoCo model's tendon stiffness and damping
  (``Wrist(stiffness=..., damping=...)``), present with or without the person.

Where the tremor enters (decision). Parkinsonian and essential tremor are generated centrally (basal
ganglia–thalamo-cortical and olivo-cerebellar loops) and reach the wrist as an oscillation in the descending
motor command. So the tremor preset's signal is added to the neural command τ_d, *before* activation: it
passes through the activation low-pass (which attenuates an 8–12 Hz essential tremor more than a 4–6 Hz
Parkinsonian one), it saturates with the strength limits, and the reflex loops respond to the motion it causes
(they can damp or amplify it, as peripheral loops do in patients). The preset's amplitude is therefore the
amplitude of the command in torque units (N·m at full activation scale), not of the torque at the wrist; the
assist task keeps the old formulation (the preset torque added directly at the joint).

Sources of the defaults (keys of docs/references.md): activation 15 ms ([Thelen2003]; [Millard2013] uses
10 ms), deactivation 45 ms (between Millard's 40 and Thelen's 50 ms), short-latency reflex
25 ms (20–30 ms), long-latency 50 ms (50–80 ms), voluntary reaction 150 ms (150–200 ms). The reflex gains are
our choice (no single published value exists for a wrist in a tremor task): total reflex stiffness about
3 N·m/rad (wrist stiffness during posture is 1–10 N·m/rad, several times the passive 1–3 N·m/rad),
damping 0.05 N·m·s/rad, chosen as the stiffest loop that stays well damped with the delays (the hold test's
step response); the integral gain gives a 1 s correction time constant.

Bounds (checked when the parameters are made): the three delays in [0, ``MAX_DELAY``] = [0, 2] s (the history
kept is delay/dt control steps), the activation and deactivation times and the knot spacing in
(0, ``MAX_TIME``] = (0, 10] s, the lead in [0, 10] s, gains non-negative, strengths positive.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from .reduced_model import ReducedWristModel
from .voluntary import Reference

if TYPE_CHECKING:
    from typing import Any


DEFAULT_STRENGTH = {"flexion": 12.0, "extension": 7.0, "radial": 11.0, "ulnar": 9.5}
#: the longest reflex or voluntary delay, s (the person keeps a history of delay/dt control steps; a
#: voluntary reaction is 150–200 ms, a long-latency reflex 50–80 ms)
MAX_DELAY = 2.0
#: the longest time constant, lead and feed-forward knot spacing, s
MAX_TIME = 10.0
#: the largest intrinsic muscle stiffness per N·m of muscle torque, 1/rad
MAX_GAIN = 100.0
#: feed-forward knots evaluated at a time: the first chunk of an episode, and the largest (each chunk after the
#: first is twice the last)
FIRST_KNOT_CHUNK = 16
KNOT_CHUNK = 128
#: motor-noise draws taken from the person's generator at a time (control steps)
NOISE_CHUNK = 256
#: the person presets: ``paper`` (the person of the paper's-hand ids, the dataclass defaults) and ``human``
#: (tuned for the anthropometric hand of the human-hand ids; the reasons in docs/model.md)
#: the central physiological-tremor line: its centre is drawn per episode in this range (Hz), its width (Hz)
PHYSIOLOGICAL_CENTRE = (8.5, 11.5)
PHYSIOLOGICAL_WIDTH = 1.0
PERSON_PRESETS = {
    "paper": {},
    "human": {
        "short_latency_stiffness": (0.5, 0.5), "short_latency_damping": (0.03, 0.01),
        "long_latency_stiffness": (1.0, 1.0), "voluntary_integral_gain": (20.0, 25.0),
        "voluntary_stiffness": (1.0, 1.0), "cocontraction": (0.1, 0.07), "intrinsic_stiffness": 4.0,
        "intrinsic_damping": 0.02, "motor_noise": 0.02, "physiological_tremor": 0.012,
    },
}


def _pair(value, name, positive=False):
    try:
        pair = np.broadcast_to(np.asarray(value, dtype=float), (2,)).astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"person parameter {name!r} must be a number or an (FE, RUD) pair, got {value!r}") from None
    if not np.all(np.isfinite(pair)) or np.any(pair < 0) or (positive and np.any(pair <= 0)):
        raise ValueError(f"person parameter {name!r} must be {'positive' if positive else 'non-negative'} and "
                         f"finite (a number or an (FE, RUD) pair), got {value!r}")
    return tuple(pair.tolist())


@dataclasses.dataclass(frozen=True)
class PersonParameters:
    """The person's motor-control constants (s, N·m/rad, N·m·s/rad, N·m). Override any by keyword through
    ``person_kwargs={...}`` on the suppress environments.

    Checked at construction (bounds in the module docstring); a gain given as one number applies to both axes
    and is stored as an (FE, RUD) pair. Build one from a preset with :func:`make_person_parameters`.

    :ivar activation_time: activation time constant, s.
    :ivar deactivation_time: deactivation time constant, s.
    :ivar short_latency_delay: delay of the short-latency (spinal) reflex, s.
    :ivar short_latency_stiffness: its stiffness on the delayed error, N·m/rad, (FE, RUD).
    :ivar short_latency_damping: its damping on the delayed velocity error, N·m·s/rad, (FE, RUD).
    :ivar long_latency_delay: delay of the long-latency (transcortical) reflex, s.
    :ivar long_latency_stiffness: its stiffness, N·m/rad, (FE, RUD).
    :ivar voluntary_delay: the voluntary reaction time, s.
    :ivar voluntary_integral_gain: the slow correction's rate per unit of delayed error, N·m/(rad·s), (FE, RUD).
    :ivar feedforward_lead: how far ahead the feed-forward is evaluated, s (None: ``activation_time``).
    :ivar feedforward_knot: spacing of the feed-forward's interpolation knots, s.
    :ivar strength: maximal isometric torques by ``flexion``, ``extension``, ``radial``, ``ulnar``, N·m (keys
        not given keep :data:`DEFAULT_STRENGTH`).
    :ivar cocontraction: tonic torque of each muscle, a fraction of the pair's weaker muscle, (FE, RUD).
    :ivar intrinsic_stiffness: κ, muscle stiffness per N·m of muscle torque, 1/rad.
    :ivar intrinsic_damping: muscle damping over muscle stiffness, s.
    :ivar voluntary_stiffness: stiffness on the error seen after ``voluntary_delay``, N·m/rad, (FE, RUD).
    :ivar motor_noise: coefficient of variation of each muscle's excitation (signal-dependent noise,
        [Harris1998], [Jones2002]).
    :ivar physiological_tremor: the relative sd of each muscle's excitation modulation by a narrow-band central
        drive (1 Hz wide, centred on a frequency drawn per episode in 8.5–11.5 Hz): the central component of
        physiological tremor; signal-dependent as the motor noise.
    """

    activation_time: float = 0.015
    deactivation_time: float = 0.045
    short_latency_delay: float = 0.025
    short_latency_stiffness: tuple = (1.0, 1.0)
    short_latency_damping: tuple = (0.1, 0.1)
    long_latency_delay: float = 0.050
    long_latency_stiffness: tuple = (0.3, 0.3)
    voluntary_delay: float = 0.150
    voluntary_integral_gain: tuple = (1.0, 1.0)     # N·m/(rad·s): correction rate per unit of error
    feedforward_lead: float | None = None            # default: activation_time
    feedforward_knot: float = 0.02
    strength: dict = dataclasses.field(default_factory=lambda: dict(DEFAULT_STRENGTH))
    cocontraction: tuple = (0.0, 0.0)                # tonic torque of each muscle, fraction of the pair's weaker
    intrinsic_stiffness: float = 0.0                 # κ, 1/rad: muscle stiffness per N·m of muscle torque
    intrinsic_damping: float = 0.0                   # s: muscle damping / muscle stiffness
    voluntary_stiffness: tuple = (0.0, 0.0)          # N·m/rad on the error seen after voluntary_delay
    motor_noise: float = 0.0                         # coefficient of variation of each muscle's excitation
    physiological_tremor: float = 0.0                # relative sd of each excitation's 8–12 Hz central modulation

    def __post_init__(self):
        def real(value):
            return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

        for name in ("activation_time", "deactivation_time", "feedforward_knot"):
            value = getattr(self, name)
            if not (real(value) and 0 < value <= MAX_TIME):
                raise ValueError(f"person parameter {name!r} must be a time in s in (0, {MAX_TIME:g}], got {value!r}")
        for name in ("short_latency_delay", "long_latency_delay", "voluntary_delay"):
            value = getattr(self, name)
            if not (real(value) and 0 <= value <= MAX_DELAY):
                raise ValueError(f"person parameter {name!r} must be a delay in s in [0, {MAX_DELAY:g}], got {value!r}")
        lead = self.feedforward_lead
        if lead is not None and not (real(lead) and 0 <= lead <= MAX_TIME):
            raise ValueError(f"person parameter 'feedforward_lead' must be a time in s in [0, {MAX_TIME:g}], got "
                             f"{lead!r}")
        object.__setattr__(self, "cocontraction", _pair(self.cocontraction, "cocontraction"))
        if max(self.cocontraction) > 1.0:
            raise ValueError(f"person parameter 'cocontraction' must be in [0, 1] (a fraction of the weaker muscle's "
                             f"strength, a number or an (FE, RUD) pair), got {self.cocontraction!r}")
        for name, high in (("intrinsic_stiffness", MAX_GAIN), ("intrinsic_damping", MAX_TIME),
                           ("motor_noise", 1.0), ("physiological_tremor", 1.0)):
            value = getattr(self, name)
            if not (real(value) and 0 <= value <= high):
                raise ValueError(f"person parameter {name!r} must be a number in [0, {high:g}], got {value!r}")
        for name in ("short_latency_stiffness", "short_latency_damping", "long_latency_stiffness",
                     "voluntary_integral_gain", "voluntary_stiffness"):
            object.__setattr__(self, name, _pair(getattr(self, name), name))
        if self.strength is not None and not isinstance(self.strength, dict):
            raise ValueError(f"person parameter 'strength' must be a dict of {', '.join(DEFAULT_STRENGTH)} (N·m), got "
                             f"{self.strength!r}")
        strength = dict(DEFAULT_STRENGTH, **(self.strength or {}))
        unknown = sorted(set(strength) - set(DEFAULT_STRENGTH))
        if unknown:
            raise ValueError(f"unknown strength key(s) {unknown}; valid: {', '.join(DEFAULT_STRENGTH)}")
        for key, value in strength.items():
            if not (real(value) and value > 0):
                raise ValueError(f"person strength {key!r} must be a positive torque in N·m, got {value!r}")
        object.__setattr__(self, "strength", strength)

    @property
    def lead(self) -> float:
        """The feed-forward lead in use, s: ``feedforward_lead``, or ``activation_time`` where it is None."""
        return self.activation_time if self.feedforward_lead is None else float(self.feedforward_lead)


def make_person_parameters(preset: str = "paper", **kwargs: Any) -> PersonParameters:
    """The person's constants: a preset of :data:`PERSON_PRESETS` with overrides.

    Every delay is at most :data:`MAX_DELAY` s, every other time at most :data:`MAX_TIME` s.

    :param preset: ``"paper"`` (the dataclass defaults) or ``"human"`` (tuned for the anthropometric hand).
    :param kwargs: fields of :class:`PersonParameters` replacing the preset's.
    :returns: the checked parameters.
    :raises ValueError: for an unknown preset or field, or a value out of its bounds (naming the parameter).
    """
    if preset not in PERSON_PRESETS:
        raise ValueError(f"unknown person preset {preset!r}; valid: {', '.join(PERSON_PRESETS)}")
    valid = {f.name for f in dataclasses.fields(PersonParameters)}
    unknown = sorted(set(kwargs) - valid)
    if unknown:
        raise ValueError(f"unknown person parameter(s) {unknown}; valid: preset, {', '.join(sorted(valid))}")
    return PersonParameters(**{**PERSON_PRESETS[preset], **kwargs})


class Person:
    """The person's motor control at the control period ``dt``; see the module docstring.

    ``reset(state, rho, drho, rho_fn)`` puts the muscles in the steady state that holds the initial posture;
    ``step(k, state, drive)`` takes the sensed state (q1, q2, q̇1, q̇2) at step k, the intended state at step k
    and the tremor drive (N·m, in the command) and returns the net muscle torque (FE, RUD) to hold over the
    step. Python scalars on the hot path; one reduced-model evaluation per feed-forward knot.

    :param internal_model: the person's model of their own wrist (their hand and passive impedance, no device).
    :param dt: the control period, s; the delays are rounded to whole steps of it.
    :param params: the motor-control constants (None: :class:`PersonParameters` defaults).
    """

    def __init__(self, internal_model: ReducedWristModel, dt: float, params: PersonParameters | None = None) -> None:
        self.params = params or PersonParameters()
        self.model = internal_model
        self.dt = float(dt)
        p = self.params
        self.delays = {name: max(0, int(round(getattr(p, name) / self.dt)))
                       for name in ("short_latency_delay", "long_latency_delay", "voluntary_delay")}
        self._history = max(self.delays.values()) + 1
        self._d_short, self._d_long, self._d_slow = (self.delays[n] for n in
                                                     ("short_latency_delay", "long_latency_delay", "voluntary_delay"))
        self._rise = 1.0 - math.exp(-self.dt / p.activation_time)
        self._fall = 1.0 - math.exp(-self.dt / p.deactivation_time)
        s = p.strength
        self._positive = (s["extension"], s["radial"])          # torque of the muscle pulling q > 0
        self._negative = (s["flexion"], s["ulnar"])
        self._knot_steps = max(1, int(round(p.feedforward_knot / self.dt)))
        self._lead = p.lead
        self._ks, self._bs = p.short_latency_stiffness, p.short_latency_damping
        self._kl, self._ki = p.long_latency_stiffness, p.voluntary_integral_gain
        self.torque = np.zeros(2)
        self.command = np.zeros(2)
        #: co-contraction: a tonic torque of each muscle, both of a pair, split push-pull around it
        self._tonic = tuple(p.cocontraction[i] * min(self._positive[i], self._negative[i]) for i in range(2))
        self._push_pull = any(p.cocontraction)
        self._kappa, self._beta = p.intrinsic_stiffness, p.intrinsic_damping
        self._kv = p.voluntary_stiffness
        #: per control step, the excitation noise sd per unit excitation (the coefficient of variation referred
        #: to 2 ms samples, so that its spectral density does not depend on the control period)
        self._noise = p.motor_noise * math.sqrt(0.002 / self.dt)
        #: the central 8–12 Hz modulation: one AR(2) resonator per muscle (its coefficients drawn at reset)
        self._central = p.physiological_tremor
        self._resonators = [[0.0, 0.0] for _ in range(4)]
        self._ar = (0.0, 0.0, 0.0)
        #: the draws per step: 4 for the motor noise, 4 for the central modulation, each where it is on
        self._width = 4 * (p.motor_noise > 0) + 4 * (p.physiological_tremor > 0)
        self.rng = None
        self._draws, self._draw = [], 0
        #: the muscles' effort of the last step: Σ a² over the four muscles (dimensionless)
        self.effort = 0.0

    # --- internal model -----------------------------------------------------------------------------
    def feedforward(self, rho: np.ndarray, drho: np.ndarray, ddrho: np.ndarray) -> np.ndarray:
        """τ_ff (2,): what the person's model of their own wrist says holds it on (ρ, ρ̇, ρ̈).

        τ_ff = M(ρ) ρ̈ + C(ρ, ρ̇) ρ̇ − g(ρ) + K ρ + B ρ̇ of the internal model.

        :param rho: intended angles ρ (FE, RUD), rad.
        :param drho: intended velocities ρ̇, rad/s.
        :param ddrho: intended accelerations ρ̈, rad/s².
        :returns: the feed-forward muscle torque (FE, RUD), N·m.
        """
        return self.model.inverse_dynamics(np.asarray(rho, float), np.asarray(drho, float), np.asarray(ddrho, float))

    def _knot(self, j):
        """τ_ff at knot j as a list, from the chunk of knots evaluated at once (then the next chunk)."""
        i = j - self._chunk_start
        if 0 <= i < len(self._chunk):
            return self._chunk[i]
        reference = self._reference
        if not (isinstance(reference, Reference) and type(reference).__call__ is Reference.__call__):
            rho, drho, ddrho = reference(j * self._knot_steps * self.dt + self._lead)     # any callable
            return self.feedforward(rho, drho, ddrho).tolist()
        # the chunk's knots in one evaluation of the reference and of the internal model (row by row the bits
        # of one knot at a time); the first chunk of an episode is short, then each is twice the last
        size = FIRST_KNOT_CHUNK if not self._chunk else min(KNOT_CHUNK, 2 * len(self._chunk))
        times = [i * self._knot_steps * self.dt + self._lead for i in range(j, j + size)]
        rho, drho, ddrho = reference.evaluate(np.array(times))
        self._chunk = self.model.inverse_dynamics_many(rho, drho, ddrho).tolist()
        self._chunk_start = j
        return self._chunk[0]

    def _feedforward_at(self, k):
        j = k // self._knot_steps
        if j != self._knot_index:
            if j == self._knot_index + 1:
                self._knot_a = self._knot_b
            else:
                self._knot_a = self._knot(j)
            self._knot_b = self._knot(j + 1)
            self._knot_index = j
        f = (k - j * self._knot_steps) / self._knot_steps
        a, b = self._knot_a, self._knot_b
        return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])

    # --- episode --------------------------------------------------------------------------------------
    @property
    def extended(self) -> bool:
        """Whether any of the human preset's mechanisms is on (co-contraction, intrinsic impedance, voluntary
        stiffness, motor noise): the person then steps :meth:`_step_extended`."""
        p = self.params
        return bool(self._push_pull or self._kappa > 0 or any(self._kv) or p.motor_noise > 0
                    or p.physiological_tremor > 0)

    def _split(self, i, command):
        """Excitations (e_pos, e_neg) of axis i's pair for a net command (N·m): reciprocal, around the tonic
        co-contraction torque (push-pull while both stay active), each in [0, 1]."""
        pos_max, neg_max = self._positive[i], self._negative[i]
        tonic = self._tonic[i]
        up = tonic + 0.5 * command
        down = tonic - 0.5 * command
        if down < 0.0:
            up, down = command, 0.0
        elif up < 0.0:
            up, down = 0.0, -command
        return min(up / pos_max, 1.0), min(down / neg_max, 1.0)

    def reset(self, state: np.ndarray, intended_state: np.ndarray, reference: Reference,
              rng: np.random.Generator | None = None) -> None:
        """Start an episode: the muscles in the steady state that holds the initial posture.

        :param state: the sensed initial state (q1, q2, q̇1, q̇2); the delayed errors before step 0 are its error.
        :param intended_state: the intended initial state (ρ, ρ̇), (4,).
        :param reference: the person's intent, ``reference(t) -> (ρ, ρ̇, ρ̈)``.
        :param rng: the person's own random stream (the motor noise; needed when ``motor_noise`` > 0).
        :raises ValueError: if ``motor_noise`` > 0 and ``rng`` is None.
        """
        if (self.params.motor_noise > 0 or self._central > 0) and rng is None:
            raise ValueError("a person with motor_noise or physiological_tremor > 0 needs an rng at reset (their own "
                             "random stream)")
        self.rng = rng
        self._draws, self._draw = [], 0          # the motor noise's draws, taken from rng a chunk at a time
        if self._central > 0:
            # y_k = a1 y_{k-1} + a2 y_{k-2} + w_k, poles at r e^{±iω}: a 1 Hz wide line at f in 8.5–11.5 Hz, scaled to
            # unit stationary variance (γ0 = (1 − a2) / ((1 + a2)((1 − a2)² − a1²)))
            f = float(rng.uniform(*PHYSIOLOGICAL_CENTRE))
            r = math.exp(-math.pi * PHYSIOLOGICAL_WIDTH * self.dt)
            a1, a2 = 2 * r * math.cos(2 * math.pi * f * self.dt), -r * r
            gain = 1.0 / math.sqrt((1 - a2) / ((1 + a2) * ((1 - a2) ** 2 - a1 * a1)))
            self._ar = (a1, a2, gain)
            self._resonators = [[0.0, 0.0] for _ in range(4)]
            self.physiological_hz = f
        self._reference = reference
        self._knot_index = -2
        self._chunk, self._chunk_start = [], 0
        error = [float(state[i]) - float(intended_state[i]) for i in range(4)]
        self._errors = [list(error) for _ in range(self._history)]       # ring buffer of x − ρ
        self._integral = [0.0, 0.0]
        ff = self._feedforward_at(0)
        self._act_pos, self._act_neg = [0.0, 0.0], [0.0, 0.0]
        for i in range(2):                      # steady state of the initial command
            if self.extended:
                self._act_pos[i], self._act_neg[i] = self._split(i, ff[i])
            elif ff[i] >= 0:
                self._act_pos[i] = min(ff[i] / self._positive[i], 1.0)
            else:
                self._act_neg[i] = min(-ff[i] / self._negative[i], 1.0)
        self.torque[:] = [self._positive[i] * self._act_pos[i] - self._negative[i] * self._act_neg[i]
                          for i in range(2)]
        self.command[:] = ff

    def step(self, k: int, state: np.ndarray, intended_state: np.ndarray, drive: float) -> np.ndarray:
        """The net muscle torque (FE, RUD) to hold over step k (see the class docstring).

        :param k: the control step's index since :meth:`reset` (0, 1, ...).
        :param state: the sensed state (q1, q2, q̇1, q̇2) at step k.
        :param intended_state: the intended state (ρ, ρ̇) at step k, (4,).
        :param drive: the tremor drive (FE, RUD), N·m, added to the neural command before activation.
        :returns: the net muscle torque (FE, RUD), N·m, in a buffer (:attr:`torque`) overwritten next step.
        """
        if self.extended:
            return self._step_extended(k, state, intended_state, drive)
        history = self._history
        errors = self._errors
        errors[k % history] = [float(state[i]) - float(intended_state[i]) for i in range(4)]
        short = errors[(k - self._d_short) % history]      # entries older than step 0 hold the initial error
        long_ = errors[(k - self._d_long) % history]
        slow = errors[(k - self._d_slow) % history]
        ff = self._feedforward_at(k)
        dt = self.dt
        out = self.torque
        for i in range(2):
            limit = self._positive[i] if self._integral[i] < 0 else self._negative[i]
            self._integral[i] = max(-limit, min(limit, self._integral[i] + self._ki[i] * slow[i] * dt))
            command = (ff[i] - self._ks[i] * short[i] - self._bs[i] * short[i + 2] - self._kl[i] * long_[i]
                       - self._integral[i] + float(drive[i]))
            self.command[i] = command
            pos_max, neg_max = self._positive[i], self._negative[i]
            e_pos = min(command / pos_max, 1.0) if command > 0 else 0.0
            e_neg = min(-command / neg_max, 1.0) if command < 0 else 0.0
            a = self._act_pos[i]
            a += (e_pos - a) * (self._rise if e_pos > a else self._fall)
            self._act_pos[i] = a
            b = self._act_neg[i]
            b += (e_neg - b) * (self._rise if e_neg > b else self._fall)
            self._act_neg[i] = b
            out[i] = pos_max * a - neg_max * b
        return out

    def _next_draws(self):
        """This step's standard normal draws: 4 of the motor noise (where it is on), then 4 of the central
        modulation's white input (where it is on); the next row of a chunk drawn at once (a generator's (n, w)
        draw is its n successive draws of w, so the stream is the one of a draw per step)."""
        i = self._draw
        if i == len(self._draws):
            self._draws = self.rng.standard_normal((NOISE_CHUNK, self._width)).tolist()
            i = 0
        self._draw = i + 1
        return self._draws[i]

    def _central_step(self, row):
        """Advance the four resonators of the central 8–12 Hz modulation by one step on the row's last four draws.

        :param row: this step's draws (:meth:`_next_draws`).
        :returns: the four muscles' relative modulations (FE +, FE −, RUD +, RUD −).
        """
        a1, a2, gain = self._ar
        scale = self._central * gain
        out = []
        for j, w in enumerate(row[-4:]):
            y1, y2 = self._resonators[j]
            y = a1 * y1 + a2 * y2 + w
            self._resonators[j] = [y, y1]
            out.append(scale * y)
        return out

    def _step_extended(self, k, state, intended_state, drive):
        """:meth:`step` of the human preset: the same feed-forward, reflexes and activation, plus a voluntary
        stiffness on the error seen after the reaction time, the push-pull split around the co-contraction, the
        excitations' signal-dependent noise, and the muscles' intrinsic stiffness and damping (no delay: a
        mechanical property of active muscle, ∝ the muscle torque) on the current error."""
        history = self._history
        errors = self._errors
        x = state.tolist() if isinstance(state, np.ndarray) else [float(v) for v in state]
        r = [float(v) for v in intended_state]
        current = [x[0] - r[0], x[1] - r[1], x[2] - r[2], x[3] - r[3]]
        errors[k % history] = current
        short = errors[(k - self._d_short) % history]
        long_ = errors[(k - self._d_long) % history]
        slow = errors[(k - self._d_slow) % history]
        ff = self._feedforward_at(k)
        dt = self.dt
        out, command_out = self.torque, self.command
        noise = self._noise
        row = self._next_draws() if self._width else None
        draws = row if noise > 0 else None
        central = self._central_step(row) if self._central > 0 else None
        positive, negative, integral = self._positive, self._negative, self._integral
        ki, ks, bs, kl, kv = self._ki, self._ks, self._bs, self._kl, self._kv
        act_pos, act_neg, rise, fall = self._act_pos, self._act_neg, self._rise, self._fall
        kappa, beta, split = self._kappa, self._beta, self._split
        effort = 0.0
        for i in (0, 1):
            pos_max, neg_max = positive[i], negative[i]
            limit = pos_max if integral[i] < 0 else neg_max
            integral[i] = value = max(-limit, min(limit, integral[i] + ki[i] * slow[i] * dt))
            command = (ff[i] - ks[i] * short[i] - bs[i] * short[i + 2] - kl[i] * long_[i]
                       - kv[i] * slow[i] - value + float(drive[i]))
            command_out[i] = command
            e_pos, e_neg = split(i, command)
            if draws is not None:                   # sd ∝ the excitation (Harris & Wolpert 1998)
                e_pos = min(max(e_pos * (1.0 + noise * draws[2 * i]), 0.0), 1.0)
                e_neg = min(max(e_neg * (1.0 + noise * draws[2 * i + 1]), 0.0), 1.0)
            if central is not None:                 # the 8–12 Hz central modulation, ∝ the excitation too
                e_pos = min(max(e_pos * (1.0 + central[2 * i]), 0.0), 1.0)
                e_neg = min(max(e_neg * (1.0 + central[2 * i + 1]), 0.0), 1.0)
            a = act_pos[i]
            a += (e_pos - a) * (rise if e_pos > a else fall)
            act_pos[i] = a
            b = act_neg[i]
            b += (e_neg - b) * (rise if e_neg > b else fall)
            act_neg[i] = b
            stiffness = kappa * (pos_max * a + neg_max * b)       # κ × the pair's total muscle torque
            out[i] = pos_max * a - neg_max * b - stiffness * current[i] - beta * stiffness * current[i + 2]
            effort += a * a + b * b
        self.effort = effort
        return out

    def holding_stiffness(self) -> np.ndarray:
        """The person's static stiffness about a held posture without the passive impedance (N·m/rad, (FE, RUD)):
        intrinsic (κ × the pair's tonic torque) + reflex (short + long latency) + voluntary stiffness; the
        integral correction makes the long-term stiffness infinite.

        :returns: the stiffness (FE, RUD), N·m/rad.
        """
        p = self.params
        return np.array([self._kappa * 2 * self._tonic[i] + self._ks[i] + self._kl[i] + self._kv[i]
                         for i in range(2)])


class PersonBatch:
    """N persons stepped together: :meth:`Person.step` over arrays with a leading axis over the persons, the
    same IEEE operations in the same order (Python's ``min``/``max`` and conditionals as ``np.where`` on the
    same comparisons), so each row has the bits of its person stepped alone. The feed-forward knots and the
    motor-noise draws stay each person's own (:meth:`Person._feedforward_at`, :meth:`Person._next_draws`).

    The persons must share the structure of their step (:meth:`batchable`: the same delays in control steps and
    the same mechanisms on); their gains, strengths and time constants may differ. While the batch steps them,
    the batch holds their reflex history, integral, activations, torque and command (the persons' own copies
    keep their values from :meth:`load`); :meth:`load` takes a person's state after its reset.

    :param persons: the persons (one per env).
    :raises ValueError: for persons whose steps differ in structure.
    """

    def __init__(self, persons: list[Person]) -> None:
        if not self.batchable(persons):
            raise ValueError("the persons' steps differ in structure (delays, mechanisms): step them one by one")
        self.persons = list(persons)
        n = self.num = len(self.persons)
        first = self.persons[0]
        self.extended, self._noisy = first.extended, first.params.motor_noise > 0
        self._central = first.params.physiological_tremor > 0
        self._history = first._history
        self._delays = (first._d_short, first._d_long, first._d_slow)
        self._errors = np.zeros((n, self._history, 4))
        self.integral, self.act_pos, self.act_neg = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
        self.torque, self.command, self.effort = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
        names = ("_positive", "_negative", "_tonic", "_ks", "_bs", "_kl", "_ki", "_kv")
        self._pairs = {name: np.zeros((n, 2)) for name in names}
        self._scalars = {name: np.zeros(n) for name in ("_rise", "_fall", "_kappa", "_beta", "_noise", "dt")}
        for i in range(n):
            self.load(i)

    @staticmethod
    def batchable(persons: list[Person]) -> bool:
        """Whether these persons can be stepped as one batch (the same delays and mechanisms).

        :param persons: the persons.
        :returns: True when their steps share one structure.
        """
        def structure(p):
            return (p._history, p._d_short, p._d_long, p._d_slow, p.extended, p.params.motor_noise > 0,
                    p.params.physiological_tremor > 0)
        return bool(persons) and len({structure(p) for p in persons}) == 1

    def load(self, i: int, person: Person | None = None) -> None:
        """Take person i's constants and state (after its reset; ``person`` replaces the batch's person i).

        :param i: the person's index in the batch.
        :param person: a new person for row i (None: the same one), of the batch's structure (:meth:`batchable`).
        """
        if person is not None:
            self.persons[i] = person
        p = self.persons[i]
        for name, array in self._pairs.items():
            array[i] = getattr(p, name)
        for name, array in self._scalars.items():
            array[i] = getattr(p, name)
        if getattr(p, "_errors", None) is None:        # not reset yet
            return
        self._errors[i] = p._errors
        self.integral[i], self.act_pos[i], self.act_neg[i] = p._integral, p._act_pos, p._act_neg
        self.torque[i], self.command[i], self.effort[i] = p.torque, p.command, p.effort

    def store(self, i: int) -> None:
        """Write row i's state back into person i (who can then step alone, where the batch left off).

        :param i: the person's index in the batch.
        """
        p = self.persons[i]
        if getattr(p, "_errors", None) is None:
            return
        p._errors = self._errors[i].tolist()
        p._integral, p._act_pos = self.integral[i].tolist(), self.act_pos[i].tolist()
        p._act_neg = self.act_neg[i].tolist()
        p.torque[:], p.command[:], p.effort = self.torque[i], self.command[i], float(self.effort[i])

    def step(self, rows: list[int], sel: slice | np.ndarray, k: np.ndarray, state: np.ndarray,
             intended_state: np.ndarray, drive: np.ndarray) -> np.ndarray:
        """:meth:`Person.step` of the persons ``rows`` (each at its own step index).

        :param rows: the persons stepped (indices into the batch).
        :param sel: the same rows as an index of the batch's arrays (a slice for all).
        :param k: their step indices since their resets, (len(rows),).
        :param state: their sensed states (len(rows), 4).
        :param intended_state: their intended states (ρ, ρ̇), (len(rows), 4).
        :param drive: their tremor drives (len(rows), 2), N·m.
        :returns: the net muscle torques (len(rows), 2), N·m (a new array; also in :attr:`torque`).
        """
        persons, m = self.persons, len(rows)
        history = self._history
        d_short, d_long, d_slow = self._delays
        current = state - intended_state                             # float(state[i]) - float(intended[i])
        index, errors = np.asarray(rows, dtype=np.intp), self._errors     # the ring buffers of x − ρ
        errors[index, k % history] = current
        short = errors[index, (k - d_short) % history]
        long_ = errors[index, (k - d_long) % history]
        slow = errors[index, (k - d_slow) % history]
        ff = np.array([persons[i]._feedforward_at(kk) for i, kk in zip(rows, k.tolist())]).reshape(m, 2)
        pairs, scalars = self._pairs, self._scalars
        pos, neg = pairs["_positive"][sel], pairs["_negative"][sel]
        dt = scalars["dt"][sel][:, None]
        integral = self.integral[sel]
        limit = np.where(integral < 0, pos, neg)
        x = integral + pairs["_ki"][sel] * slow[:, :2] * dt
        y = np.where(x < limit, x, limit)                            # min(limit, x)
        low = -limit
        integral = np.where(y > low, y, low)                         # max(-limit, ...)
        self.integral[sel] = integral
        command = ff - pairs["_ks"][sel] * short[:, :2] - pairs["_bs"][sel] * short[:, 2:] \
            - pairs["_kl"][sel] * long_[:, :2]
        if self.extended:
            command = command - pairs["_kv"][sel] * slow[:, :2]
        command = command - integral + drive
        self.command[sel] = command
        rise, fall = scalars["_rise"][sel][:, None], scalars["_fall"][sel][:, None]
        if self.extended:
            tonic = pairs["_tonic"][sel]
            up, down = tonic + 0.5 * command, tonic - 0.5 * command
            first = down < 0.0
            second = ~first & (up < 0.0)
            up, down = np.where(first, command, np.where(second, 0.0, up)), \
                np.where(first, 0.0, np.where(second, -command, down))
            e_pos, e_neg = _min1(up / pos), _min1(down / neg)
            if self._noisy or self._central:
                rows_drawn = [persons[i]._next_draws() for i in rows]
            if self._noisy:
                draws = np.array([row[:4] for row in rows_drawn]).reshape(m, 4)
                noise = scalars["_noise"][sel][:, None]
                e_pos = _min1(_max0(e_pos * (1.0 + noise * draws[:, 0::2])))
                e_neg = _min1(_max0(e_neg * (1.0 + noise * draws[:, 1::2])))
            if self._central:               # each person's own resonators (Person._central_step)
                central = np.array([persons[i]._central_step(row) for i, row in zip(rows, rows_drawn)]).reshape(m, 4)
                e_pos = _min1(_max0(e_pos * (1.0 + central[:, 0::2])))
                e_neg = _min1(_max0(e_neg * (1.0 + central[:, 1::2])))
        else:
            e_pos = np.where(command > 0, _min1(command / pos), 0.0)
            e_neg = np.where(command < 0, _min1(-command / neg), 0.0)
        a = self.act_pos[sel]
        a = a + (e_pos - a) * np.where(e_pos > a, rise, fall)
        b = self.act_neg[sel]
        b = b + (e_neg - b) * np.where(e_neg > b, rise, fall)
        self.act_pos[sel], self.act_neg[sel] = a, b
        if self.extended:
            stiffness = scalars["_kappa"][sel][:, None] * (pos * a + neg * b)
            out = pos * a - neg * b - stiffness * current[:, :2] - scalars["_beta"][sel][:, None] * stiffness \
                * current[:, 2:]
            squares = a * a + b * b
            self.effort[sel] = (0.0 + squares[:, 0]) + squares[:, 1]
        else:
            out = pos * a - neg * b
        self.torque[sel] = out
        return out


def _min1(x):
    """``min(x, 1.0)`` elementwise as Python's min (x unless 1.0 < x)."""
    return np.where(1.0 < x, 1.0, x)


def _max0(x):
    """``max(x, 0.0)`` elementwise as Python's max (x unless 0.0 > x)."""
    return np.where(0.0 > x, 0.0, x)
