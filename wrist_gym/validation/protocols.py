"""The validation protocols: laboratory experiments on the simulated person, run through an env's public API.

Every protocol builds the env with ``gymnasium.make(env_id, **kwargs)`` (any registered env whose task is
``suppress``: a retuned plant is validated by passing its id), reads the person from ``env.unwrapped.task``
and the plant from ``env.unwrapped.physics``' public accessors, and applies external torques through the
device's action: on the bare wrist the action is the wrist torque itself, inside TAWE the motor torques
u = J_u⁻ᵀ τ with the physics' own J_u (``physics.input_jacobian``, ``neutral_input_jacobian`` before the first
step). "No device" is the zero action; a pure damper applies τ = −B q̇_sensed.

Inside a device (TAWE) the rows whose published value is the bare person's (the free response's natural frequency
and damping, a clinical rating, physiological tremor) are shown without a verdict: the bare-wrist id compares them.

A perturbation's response is the perturbed run minus an unperturbed run of the same env and seed (the same
bits until the perturbation), so a slow drift — inside TAWE the person still correcting the device's unknown
weight — and any motor noise drawn from the seed cancel.

========================  ===================================================================================
protocol                  what it measures
========================  ===================================================================================
``passive``               muscles off (every strength 1e-9 N·m), gravity off, released from 0.1 rad on one
                          axis: f_n and ζ fitted to the free response; also √(K/I) from the limb's linearised
                          reduced model (the limb alone, without a device)
``perturbation``          the person holding (0, 0): a 0.5 N·m, 20 ms torque pulse (peak, cycles above 10 % of
                          the peak, settling); the short-latency onset of the muscle torque's response (and the
                          long-latency onset with the short-latency loop's gains set to zero; both with the
                          muscles' intrinsic stiffness off, where the person has one); a sustained
                          0.5 N·m load (holding stiffness = load / mean deflection 0.10–0.15 s after the
                          onset, before the voluntary reaction; correction to 37 % of the peak error and to
                          within 1°); the hold error 1 s after the start with no perturbation
``strength``              the person's maximal torques (the strength limits of the antagonist pairs)
``voluntary``             minimum-jerk reaches (the peak of the 6 Hz low-passed speed against 1.875·A/T),
                          tracking lag and RMS error of a periodic (``eq33``, predictable) and a random
                          multisine (``quasiperiodic``, unpredictable) target
``tremor``                each tremor preset, no device, holding (0, 0): RMS and peak-to-peak angle and velocity
                          above 2 Hz, FE acceleration amplitude in 3–12 Hz, FE/RUD ratio, dominant frequency;
                          the severity ladder's FE RMS in 3–12 Hz against its rating; physiological tremor
                          (motor noise alone): FE RMS and dominant frequency
``dampers``               pure viscous dampers τ = −B q̇_sensed on a ladder of B: tremor-band (> 2 Hz) power
                          reduction in dB against no device (same seed), and the voluntary cost: the < 2 Hz
                          deviation from the undamped motion and the device's < 2 Hz torque; a passive damper
                          (``PASSIVE_DAMPER`` added to the wrist's damping in the model) against [Kulkarni2024]
========================  ===================================================================================
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

from wrist_gym import tremor as tremor_module

from . import analysis, published
from .published import Published

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from typing import Any

#: the protocols in table order
PROTOCOLS = ("passive", "perturbation", "strength", "voluntary", "tremor", "dampers")
#: tremor presets that need inputs of their own (none, a user's recording) are not validated
SKIPPED_PRESETS = ("none", "recorded")
#: the clinical class of each preset (its published band and amplitude); other presets: "pathological"
PRESET_CLASS = {"parkinsonian": "parkinsonian", "narrowband-parkinsonian": "parkinsonian",
                "oscillator": "parkinsonian", "essential": "essential", "narrowband-essential": "essential",
                "jbme": "pathological"}
AXES = ("FE", "RUD")


@dataclass(frozen=True)
class Settings:
    """Durations, seeds and ladders of a validation run (``Settings.full()`` for ``wrist-gym validate``,
    ``Settings.quick()`` for ``--quick``).

    :param seeds: the episode seeds the tremor and damper protocols average over
    :param tremor_seconds: the length of a tremor episode, s (the first ``settle_seconds`` are skipped)
    :param settle_seconds: the start of every analysed window, s
    :param perturbation_onset: when a perturbation starts, s
    :param perturbation_seconds: how long a perturbation response is recorded, s
    :param free_seconds: the length of a free response, s
    :param tracking_seconds: the length of a tracking episode, s
    :param reach_seconds: the length of the reach episode, s
    :param presets: the tremor presets (None: every preset but ``SKIPPED_PRESETS``)
    :param damper_preset: the tremor of the damper ladder
    :param dampers: the ladder of viscous dampers B, N·m·s/rad
    :raises ValueError: for a duration outside (0, 600] s, ``tremor_seconds`` not above ``settle_seconds`` + 1 s,
        no seeds or a negative or non-integer one, no dampers or a non-positive one, or a preset that is not a
        validated tremor preset
    """

    seeds: tuple = (0, 1, 2)
    tremor_seconds: float = 8.0
    settle_seconds: float = 1.0
    perturbation_onset: float = 1.0
    perturbation_seconds: float = 3.0
    free_seconds: float = 3.0
    tracking_seconds: float = 8.0
    reach_seconds: float = 4.6
    presets: tuple | None = None
    damper_preset: str = "parkinsonian"
    dampers: tuple = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)

    def __post_init__(self):
        for name in ("tremor_seconds", "perturbation_seconds", "free_seconds", "tracking_seconds",
                     "reach_seconds"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value <= 600):
                raise ValueError(f"validation setting {name!r} must be a duration in s in (0, 600], got {value!r}")
        if not self.tremor_seconds > self.settle_seconds + 1.0:
            raise ValueError(f"validation setting 'tremor_seconds' must exceed settle_seconds + 1 s "
                             f"({self.settle_seconds + 1.0:g}), got {self.tremor_seconds!r}")
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise ValueError(f"validation setting 'seeds' must be non-negative integers, got {self.seeds!r}")
        if not self.dampers or not all(isinstance(b, (int, float)) and b > 0 and math.isfinite(b)
                                       for b in self.dampers):
            raise ValueError(f"validation setting 'dampers' must be positive dampers in N·m·s/rad, got "
                             f"{self.dampers!r}")
        for preset in (self.presets or ()) + (self.damper_preset,):
            if preset not in tremor_module.PRESETS or preset in SKIPPED_PRESETS:
                valid = [p for p in tremor_module.PRESETS if p not in SKIPPED_PRESETS]
                raise ValueError(f"validation tremor preset {preset!r} is not one of {', '.join(valid)}")

    @classmethod
    def full(cls) -> Settings:
        """The settings of ``wrist-gym validate``.

        :returns: the default settings
        """
        return cls()

    @classmethod
    def quick(cls) -> Settings:
        """Short episodes, one seed, two presets, three dampers (``wrist-gym validate --quick``).

        :returns: the settings of the quick protocol set
        """
        return cls(seeds=(0,), tremor_seconds=4.0, perturbation_seconds=2.0, free_seconds=2.0,
                   tracking_seconds=4.0, presets=("parkinsonian", "essential"), dampers=(0.05, 0.2, 1.0))

    def preset_names(self) -> tuple:
        """The tremor presets validated.

        :returns: ``presets`` where given, else every preset of :mod:`wrist_gym.tremor` but ``SKIPPED_PRESETS``
        """
        if self.presets is not None:
            return tuple(self.presets)
        return tuple(p for p in tremor_module.PRESETS if p not in SKIPPED_PRESETS)


@dataclass(frozen=True)
class Row:
    """One line of the validation table: the simulated value (None: not measured, ``text`` says why) in
    ``unit``, against a :class:`~wrist_gym.validation.published.Published` value.

    :ivar env: the env id the row was measured on
    :ivar protocol: the protocol that measured it (one of :data:`PROTOCOLS`)
    :ivar quantity: what is measured, as shown in the table
    :ivar simulated: the simulated value in ``unit`` (None: not measured)
    :ivar unit: the unit of ``simulated`` ("" for a ratio or a count)
    :ivar published: the published value it is compared with
    :ivar text: shown instead of the value where given (why it is not measured, or a yes/no)
    :ivar digits: the significant digits shown
    """

    env: str
    protocol: str
    quantity: str
    simulated: float | None
    unit: str
    published: Published
    text: str = ""
    digits: int = 3

    @property
    def simulated_text(self) -> str:
        """The simulated value as shown in the table (``text`` where given)."""
        if self.text:
            return self.text
        if self.simulated is None or not math.isfinite(self.simulated):
            return "not measured"
        return f"{self.simulated:.{self.digits}g}"

    @property
    def within(self) -> str:
        """The verdict: ``yes``, ``no`` or ``n/a`` (see :meth:`Published.verdict`)."""
        return self.published.verdict(self.simulated)

    def as_dict(self) -> dict:
        """The row as plain data (JSON).

        :returns: the row's fields, its shown value, the published text and source, and its verdict
        """
        return {"env": self.env, "protocol": self.protocol, "quantity": self.quantity, "simulated": self.simulated,
                "simulated_text": self.simulated_text, "unit": self.unit, "published": self.published.text,
                "source": self.published.source, "within": self.within}


@dataclass
class Trace:
    """One episode, sample k after control step k: the time t = (k + 1)·dt of the state (s), angles q and
    velocities dq (rad, rad/s), the intent rho and drho, and the person's muscle torque and the device's torque
    on the wrist (N·m) that acted during the step, from t − dt to t; each (n, 2). ``ended`` is True when the
    episode ended early.

    :ivar t: the sample times, s, (n,)
    :ivar q: the wrist angles, rad
    :ivar dq: the wrist angular velocities, rad/s
    :ivar rho: the intended angles, rad
    :ivar drho: the intended angular velocities, rad/s
    :ivar muscle: the person's muscle torque on the wrist, N·m (NaN where the env does not report it)
    :ivar device: the device's torque on the wrist, N·m
    :ivar ended: whether the episode ended before ``seconds``
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    rho: np.ndarray
    drho: np.ndarray
    muscle: np.ndarray
    device: np.ndarray
    ended: bool = False

    @property
    def fs(self) -> float:
        """The sample rate, Hz."""
        return 1.0 / float(self.t[1] - self.t[0])


@dataclass
class Outcome:
    """What the protocols return: the rows and the curves of the figure.

    :ivar rows: the :class:`Row` objects, in table order
    :ivar figure: the figure's curves by panel name (``pulse``, ``free``, ``psd``, ``dampers``)
    """

    rows: list = field(default_factory=list)
    figure: dict = field(default_factory=dict)


# --- envs -------------------------------------------------------------------------------------------------------
def suppress_env_ids() -> list[str]:
    """Every registered id whose env runs the suppress task.

    :returns: the ``WristGym/`` ids registered with ``task="suppress"``, sorted
    """
    return sorted(env_id for env_id, spec in gymnasium.registry.items()
                  if env_id.startswith("WristGym/") and (spec.kwargs or {}).get("task") == "suppress")


def default_env_ids() -> list[str]:
    """The newest version of each registered suppress env (``WristSuppress-v0`` and ``TAWESuppress-v0``).

    :returns: one id per env name, the highest ``-v<n>``, sorted
    """
    newest = {}
    for env_id in suppress_env_ids():
        match = re.fullmatch(r"(.*)-v(\d+)", env_id)
        name, version = (match.group(1), int(match.group(2))) if match else (env_id, 0)
        if name not in newest or version > newest[name][1]:
            newest[name] = (env_id, version)
    return sorted(v[0] for v in newest.values())


def check_env_id(env_id: str, kwargs: Mapping[str, Any] | None = None) -> str:
    """The id if its env runs the suppress task (registered so, or given ``task="suppress"`` in kwargs).

    :param env_id: a registered env id
    :param kwargs: the kwargs the env will be made with (a ``task`` there overrides the registered one)
    :returns: ``env_id``
    :raises ValueError: for an unregistered id or one whose task is not ``suppress``, naming the valid ids
    """
    spec = gymnasium.registry.get(env_id)
    task = (kwargs or {}).get("task", (spec.kwargs or {}).get("task") if spec is not None else None)
    if spec is None or task != "suppress":
        raise ValueError(f"--env {env_id!r} is not a suppress env; valid ids: {', '.join(suppress_env_ids())}")
    return env_id


class Plant:
    """An env id and its kwargs; :meth:`make` builds the env with protocol overrides (``person_kwargs`` merged
    key by key into the given ones).

    :param env_id: a suppress env's id
    :param kwargs: passed to ``gymnasium.make`` for every env
    :raises ValueError: for an id that is not a suppress env (naming the valid ids)
    """

    def __init__(self, env_id: str, **kwargs: Any) -> None:
        self.env_id = check_env_id(env_id, kwargs)
        self.kwargs = dict(kwargs)

    def make(self, **overrides: Any) -> gymnasium.Env:
        """``gymnasium.make(env_id, **kwargs, **overrides)``.

        :param overrides: env kwargs that replace the plant's own (``person_kwargs`` merged key by key)
        :returns: the new env (the caller closes it)
        """
        merged = dict(self.kwargs)
        person = dict(merged.get("person_kwargs") or {})
        person.update(overrides.pop("person_kwargs", None) or {})
        merged.update(overrides)
        if person:
            merged["person_kwargs"] = person
        return gymnasium.make(self.env_id, **merged)

    def _probe(self, read: Callable[[Any], Any]) -> Any:
        """``read(env.unwrapped)`` of a short, tremor-free hold env, closed after."""
        env = self.make(tremor="none", reference="hold", episode_seconds=1.0)
        try:
            return read(env.unwrapped)
        finally:
            env.close()

    def passive_damping(self) -> Any:
        """The wrist's own passive damping as the env builds it.

        :returns: the ``damping`` of the env's plant kwargs (N·m·s/rad, a number or an (FE, RUD) pair; 0 where none)
        """
        return self._probe(lambda env: env.plant_kwargs.get("damping", 0.0) or 0.0)

    def has_device(self) -> bool:
        """Whether the plant wears a device (the exoskeleton's links and joints around the wrist).

        :returns: True inside TAWE
        """
        return self._probe(lambda env: getattr(env.physics, "exo", None) is not None)

    def person_parameters(self) -> Any:
        """The person's parameters as the env builds them.

        :returns: ``env.unwrapped.task.person.params`` of a short, tremor-free hold env
        """
        return self._probe(lambda env: env.task.person.params)


def wrist_torque_action(physics: Any, torque: np.ndarray) -> np.ndarray:
    """The action that puts ``torque`` (FE, RUD, N·m) on the wrist: the torque itself on a bare wrist; inside an
    exoskeleton, u = J_u⁻ᵀ τ with the physics' J_u (its neutral J_u before the first step).

    :param physics: the env's physics (``env.unwrapped.physics``)
    :param torque: the wrist torque (FE, RUD), N·m
    :returns: the action
    """
    torque = np.asarray(torque, float)
    if getattr(physics, "exo", None) is None:
        return torque
    jacobian = physics.input_jacobian
    if jacobian is None:
        jacobian = physics.neutral_input_jacobian
    return np.linalg.solve(np.asarray(jacobian, float).T, torque)


def run_episode(env: gymnasium.Env, seconds: float, seed: int = 0,
                torque: Callable[[float], Sequence[float]] | None = None,
                damping: Sequence[float] | float | None = None, angles: Sequence[float] = (0.0, 0.0),
                velocities: Sequence[float] = (0.0, 0.0)) -> Trace:
    """Run ``env`` for ``seconds`` from (``angles``, ``velocities``): the action puts ``torque(t)`` (a wrist
    torque, N·m; None: zero) minus ``damping`` · q̇_sensed (N·m·s/rad; None: no damper) on the wrist.

    :param env: a suppress env
    :param seconds: how long to run, s
    :param seed: the reset seed
    :param torque: the external wrist torque (FE, RUD), N·m, as a function of the time of the step's start
        (None: zero)
    :param damping: a viscous damper B, N·m·s/rad, one for both axes or one per axis (None: no damper)
    :param angles: the initial wrist angles, rad
    :param velocities: the initial wrist angular velocities, rad/s
    :returns: a :class:`Trace` (shorter, ``ended`` True, where the episode ended early)
    """
    physics = env.unwrapped.physics
    dt = float(env.unwrapped.dt)
    steps = int(round(seconds / dt))
    b = None if damping is None else np.broadcast_to(np.asarray(damping, float), (2,))
    obs, info = env.reset(seed=seed, options={"angles": tuple(angles), "velocities": tuple(velocities)})
    columns = {key: np.full((steps, 2), np.nan) for key in ("q", "dq", "rho", "drho", "muscle", "device")}
    t = (np.arange(steps) + 1) * dt
    ended, n = False, steps
    for k in range(steps):
        tau = np.zeros(2) if torque is None else np.asarray(torque(k * dt), float)
        if b is not None:
            tau = tau - b * np.asarray(obs[2:4], float)
        obs, _, terminated, truncated, info = env.step(wrist_torque_action(physics, tau))
        columns["q"][k], columns["dq"][k] = info["angles"], info["velocities"]
        columns["rho"][k], columns["drho"][k] = info["reference"], info["reference_velocity"]
        columns["muscle"][k] = info.get("muscle_torque", (np.nan, np.nan))
        columns["device"][k] = info["device_torque"]
        if (terminated or truncated) and k < steps - 1:
            ended, n = True, k + 1
            break
    return Trace(t[:n], *(columns[key][:n] for key in ("q", "dq", "rho", "drho", "muscle", "device")), ended=ended)


def _record(plant, seconds, seed=0, env_kwargs=None, **kwargs):
    """Run the plant for ``seconds``: the run's own arguments (torque, the sampled damper, the initial state) go to
    :func:`run_episode`, the rest and ``env_kwargs`` (env kwargs whose names are run arguments: a passive
    ``damping``) to the env."""
    make = {key: kwargs.pop(key) for key in list(kwargs) if key not in ("torque", "damping", "angles", "velocities")}
    env = plant.make(episode_seconds=seconds, **make, **(env_kwargs or {}))
    try:
        return run_episode(env, seconds, seed, **kwargs)
    finally:
        env.close()


def _inertia_about_centre(params):
    """The hand's inertia about the FE and RUD axes through the wrist centre (the ellipsoid's centre): I_cm about
    the axis plus m times the squared distance of the centre of mass from it. FE turns the hand about its lateral
    (y) axis, RUD about its dorsal (x) axis."""
    inertia, com, m = np.asarray(params.inertia_matrix, float), np.asarray(params.com_vector, float), params.mass
    return tuple(float(inertia[a, a] + m * (com @ com - com[a] ** 2)) for a in (1, 0))


# --- protocols ---------------------------------------------------------------------------------------------------
def passive(plant: Plant, settings: Settings) -> Outcome:
    """Natural frequency and damping ratio of each axis with the muscles off (see the module table).

    :param plant: the env to validate
    :param settings: the durations (``free_seconds``)
    :returns: the rows and the free-response curves (``figure["free"]``)
    """
    out = Outcome()
    strength = plant.person_parameters().strength
    off = {"strength": {key: 1e-9 for key in strength}}
    env = plant.make(tremor="none", reference="hold", gravity=False, person_kwargs=off,
                     episode_seconds=settings.free_seconds)
    try:
        device = getattr(env.unwrapped.physics, "exo", None) is not None
        model = env.unwrapped.physics.wrist.reference_model()
        inertia = np.diag(model.mass_matrix(np.zeros(2)))
        about_centre = _inertia_about_centre(model.params)
        stiffness = [-float(model.passive_torque(np.eye(2)[i] * 1e-3, np.zeros(2))[i]) / 1e-3 for i in range(2)]
        damping = [-float(model.passive_torque(np.zeros(2), np.eye(2)[i] * 1e-3)[i]) / 1e-3 for i in range(2)]
        curves = {}
        for i, axis in enumerate(AXES):
            start = np.eye(2)[i] * 0.1
            trace = run_episode(env, settings.free_seconds, 0, angles=start)
            fit = analysis.fit_free_response(np.concatenate(([0.0], trace.t)),
                                             np.concatenate(([start[i]], trace.q[:, i])))
            curves[axis] = (trace.t, trace.q[:, i])
            f_pub, z_pub = published.PASSIVE[axis]
            f_lin = math.sqrt(stiffness[i] / inertia[i]) / (2 * math.pi)
            z_lin = damping[i] / (2 * math.sqrt(stiffness[i] * inertia[i]))
            where = " inside the unpowered device" if device else ""
            out.rows += [
                Row(plant.env_id, "passive", f"natural frequency {axis} (free-response fit{where})",
                    fit.natural_frequency, "Hz", published.INSIDE_DEVICE if device else f_pub),
                Row(plant.env_id, "passive", f"damping ratio {axis} (free-response fit{where})", fit.damping_ratio, "",
                    published.INSIDE_DEVICE if device else z_pub),
                Row(plant.env_id, "passive", f"natural frequency {axis} (linearised limb, √(K/I)/2π)", f_lin, "Hz",
                    f_pub),
                Row(plant.env_id, "passive", f"damping ratio {axis} (linearised limb)", z_lin, "", z_pub),
                Row(plant.env_id, "passive", f"inertia of the hand about the wrist centre {axis} (m d² + I_cm)",
                    about_centre[i], "kg·m²", published.INERTIA),
                Row(plant.env_id, "passive", f"effective inertia {axis} of the joint (limb's M(q) at neutral)",
                    inertia[i], "kg·m²", published.JOINT_INERTIA),
            ]
        out.figure["free"] = curves
    finally:
        env.close()
    return out


PULSE_TORQUE, PULSE_SECONDS, LOAD_TORQUE = 0.5, 0.02, 0.5
#: the holding stiffness is the load over the mean deflection in this window (s after the load's onset): after the
#: closed loop's transient, before the voluntary reaction (150 ms) acts — the stiffness of muscles and reflexes
#: that [deSerres1991] measure, not the slower voluntary correction (the load-correction rows)
STIFFNESS_WINDOW = (0.10, 0.15)
#: the passive damper compared with [Kulkarni2024]'s 20–30 dB, N·m·s/rad on each axis, added to the wrist's own
#: damping in the MuJoCo model: about 30 times the free wrist's impedance at 5 Hz (|I ω − K/ω| ≈ 0.16 N·m·s/rad),
#: a damper that dominates the wrist as a passive metamaterial damper does. The actuator's sampled damper of the
#: ladder cannot go there: at 500 Hz with the sensors' delay it loses stability above B ≈ 2 on the human hand
#: (B·dt/I approaches 2)
PASSIVE_DAMPER = 5.0
#: the low-pass of a reach's velocity before its peak is read, Hz (a minimum-jerk reach of 0.5 s has its content
#: below about 4 Hz)
REACH_LOWPASS_HZ = 6.0
#: person parameters that switch the short-latency loop off (for the long-latency onset)
SHORT_LATENCY_OFF = {"short_latency_stiffness": 0.0, "short_latency_damping": 0.0}
#: person parameters of the muscles' intrinsic impedance, set to zero for the reflex latencies
INTRINSIC_OFF = ("intrinsic_stiffness",)
#: the person parameter of co-contraction (a fraction of the weaker muscle's strength) and the level the
#: protocol raises it to
COCONTRACTION_PARAMETER = "cocontraction"
COCONTRACTED = 0.5


def _shift(series, dt):
    """(t − dt, y): the muscle torque of a step acts from the step's start."""
    t, y = series
    return t - dt, y


def _difference(run, base, column, i):
    """(t, run − base) of one column's axis i over the samples both traces have (a run that left the ROM or
    diverged ends early)."""
    n = min(run.t.size, base.t.size)
    return run.t[:n], getattr(run, column)[:n, i] - getattr(base, column)[:n, i]


def perturbation(plant: Plant, settings: Settings) -> Outcome:
    """Pulse response, reflex latencies, holding stiffness, load correction and hold error (module table).

    :param plant: the env to validate
    :param settings: the durations (``perturbation_onset``, ``perturbation_seconds``)
    :returns: the rows and the pulse-response curves (``figure["pulse"]``)
    """
    out = Outcome()
    env_id, t0 = plant.env_id, settings.perturbation_onset
    seconds = t0 + settings.perturbation_seconds
    hold = {"tremor": "none", "reference": "hold"}
    params = plant.person_parameters()
    fields = {f.name for f in dataclasses.fields(params)}

    def pulse(i):
        return lambda t: np.eye(2)[i] * PULSE_TORQUE if t0 <= t < t0 + PULSE_SECONDS - 1e-9 else np.zeros(2)

    def load(i):
        return lambda t: np.eye(2)[i] * LOAD_TORQUE if t >= t0 else np.zeros(2)

    base = _record(plant, seconds, **hold)
    dt = float(base.t[1] - base.t[0])
    error = np.linalg.norm(base.q - base.rho, axis=1)
    k1 = int(np.searchsorted(base.t, 1.0))
    hold_error = math.degrees(float(error[min(k1, error.size - 1)]))
    out.rows.append(Row(env_id, "perturbation", "hold error 1 s after the start, no device (|q − ρ|)", hold_error,
                        "°", published.HOLD_ERROR_AFTER_1S))
    # the reflex part of the torque response: the muscles' intrinsic (instantaneous) stiffness off where the person
    # has one, which otherwise answers the perturbation within a step
    reflex = {key: 0.0 for key in INTRINSIC_OFF if key in fields}
    reflex_base = _record(plant, seconds, person_kwargs=reflex, **hold) if reflex else base
    lesion = None
    if SHORT_LATENCY_OFF.keys() <= fields:
        lesion = _record(plant, seconds, person_kwargs={**SHORT_LATENCY_OFF, **reflex}, **hold)
    curves = {}
    for i, axis in enumerate(AXES):
        hit = _record(plant, seconds, torque=pulse(i), **hold)
        t, y = _difference(hit, base, "q", i)
        curves[axis] = (t - t0, np.degrees(y))
        m = analysis.pulse_metrics(t, y, onset=t0)
        # the muscle torque of step k acts from t_k: its response to the perturbation
        reflex_hit = _record(plant, seconds, torque=pulse(i), person_kwargs=reflex, **hold) if reflex else hit
        latency = analysis.onset_latency(*_shift(_difference(reflex_hit, reflex_base, "muscle", i), dt), t0)
        out.rows += [
            Row(env_id, "perturbation", f"pulse {PULSE_TORQUE:g} N·m × {PULSE_SECONDS * 1e3:g} ms {axis}: peak "
                "deflection", math.degrees(abs(m.peak)), "°", published.NO_NUMBER),
            Row(env_id, "perturbation", f"pulse {axis}: oscillation cycles above 10 % of the peak", m.cycles, "",
                published.NO_NUMBER),
            Row(env_id, "perturbation", f"pulse {axis}: settling time (10 % of the peak)", m.settling_time, "s",
                published.NO_NUMBER),
            Row(env_id, "perturbation", f"reflex onset {axis}: short latency (muscle torque after the pulse)",
                None if latency is None else latency * 1e3, "ms", published.SHORT_LATENCY),
        ]
        if lesion is not None:
            hit_l = _record(plant, seconds, torque=pulse(i), person_kwargs={**SHORT_LATENCY_OFF, **reflex}, **hold)
            latency_l = analysis.onset_latency(*_shift(_difference(hit_l, lesion, "muscle", i), dt), t0)
            out.rows.append(Row(env_id, "perturbation", f"reflex onset {axis}: long latency (short-latency gains 0)",
                                None if latency_l is None else latency_l * 1e3, "ms", published.LONG_LATENCY))
        else:
            out.rows.append(Row(env_id, "perturbation", f"reflex onset {axis}: long latency", None, "ms",
                                published.LONG_LATENCY, text="the person has no short-latency gains to switch off"))
        stepped = _record(plant, seconds, torque=load(i), **hold)
        t, e = _difference(stepped, base, "q", i)
        e = e - _difference(stepped, base, "rho", i)[1]
        s = analysis.step_metrics(t, e, t0, window=STIFFNESS_WINDOW, bound=math.radians(1.0))
        record = settings.perturbation_seconds
        out.rows += [
            Row(env_id, "perturbation", f"holding stiffness {axis} ({LOAD_TORQUE:g} N·m load / deflection "
                f"{STIFFNESS_WINDOW[0]:g}–{STIFFNESS_WINDOW[1]:g} s)", LOAD_TORQUE / abs(s.quasi_static), "N·m/rad",
                published.HOLDING_STIFFNESS),
            Row(env_id, "perturbation", f"load correction {axis}: error back within 37 % of its peak",
                s.correction_time, "s", published.LOAD_CORRECTION,
                text="" if s.correction_time is not None else f"> {record:g} s"),
            Row(env_id, "perturbation", f"load correction {axis}: error back within 1°", s.within_bound_time, "s",
                published.LOAD_CORRECTION, text="" if s.within_bound_time is not None else f"> {record:g} s"),
        ]
    if COCONTRACTION_PARAMETER in fields:
        ratios = []
        for i in range(2):
            rest = _record(plant, seconds, torque=load(i), **hold)
            tense = _record(plant, seconds, torque=load(i), person_kwargs={COCONTRACTION_PARAMETER: COCONTRACTED},
                            **hold)
            tense_base = _record(plant, seconds, person_kwargs={COCONTRACTION_PARAMETER: COCONTRACTED}, **hold)
            k_rest = analysis.step_metrics(*_difference(rest, base, "q", i), t0, window=STIFFNESS_WINDOW).quasi_static
            k_tense = analysis.step_metrics(*_difference(tense, tense_base, "q", i), t0,
                                            window=STIFFNESS_WINDOW).quasi_static
            ratios.append(abs(k_rest / k_tense))
        out.rows.append(Row(env_id, "perturbation", f"holding stiffness at {COCONTRACTION_PARAMETER}={COCONTRACTED:g} / "
                            f"the person's own ({getattr(params, COCONTRACTION_PARAMETER)})",
                            float(np.mean(ratios)), "×", published.COCONTRACTION))
    else:
        out.rows.append(Row(env_id, "perturbation", "holding stiffness: rise with co-contraction", None, "×",
                            published.COCONTRACTION, text="not modelled (the person has no co-contraction)"))
    out.figure["pulse"] = curves
    return out


def strength(plant: Plant, settings: Settings) -> Outcome:
    """The person's maximal voluntary torques: their strength limits.

    :param plant: the env to validate
    :param settings: unused (every protocol takes the settings)
    :returns: one row per published strength
    """
    limits = getattr(plant.person_parameters(), "strength", None) or {}
    rows = [Row(plant.env_id, "strength", f"maximal isometric torque, {name}", limits.get(name), "N·m", pub,
                text="" if name in limits else "the person has no such limit")
            for name, pub in published.STRENGTH.items()]
    return Outcome(rows)


def _segments(moving):
    """(start, stop) index pairs of the runs of True in a boolean array."""
    edges = np.diff(np.concatenate(([0], moving.astype(int), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def voluntary(plant: Plant, settings: Settings) -> Outcome:
    """Minimum-jerk reaches and tracking of a predictable and an unpredictable target (module table).

    :param plant: the env to validate
    :param settings: the durations (``reach_seconds``, ``tracking_seconds``, ``settle_seconds``)
    :returns: the rows
    """
    out = Outcome()
    env_id, start = plant.env_id, settings.settle_seconds
    reach = _record(plant, settings.reach_seconds, tremor="none", reference="reach")
    fs = reach.fs
    # the reach's speed as motion analysis reads it: zero-phase low-passed (the person's physiological tremor and
    # motor noise, 8–12 Hz and broad, would otherwise raise the peak of a small reach)
    speed = np.abs(analysis.lowpass(reach.dq, fs, cutoff=REACH_LOWPASS_HZ))
    for i, axis in enumerate(AXES):
        ratios = []
        for a, b in _segments(np.abs(reach.drho[:, i]) > 1e-9):
            if reach.t[a] < start or b >= reach.t.size:          # the onset ramp, or a reach cut by the record
                continue
            amplitude, duration = reach.rho[b, i] - reach.rho[a, i], reach.t[b] - reach.t[a]
            predicted = analysis.minimum_jerk_peak_speed(amplitude, duration)
            if predicted == 0:
                continue
            window = slice(a, min(b + int(0.2 * fs), reach.t.size))
            ratios.append(float(np.max(speed[window, i])) / predicted)
        out.rows.append(Row(env_id, "voluntary", f"reach peak speed {axis} / minimum-jerk 1.875·A/T",
                            float(np.mean(ratios)) if ratios else None, "", published.MIN_JERK_PEAK,
                            text="" if ratios else "no complete reach after the onset"))
    for reference, label in (("eq33", "predictable (eq33)"), ("quasiperiodic", "unpredictable (quasiperiodic)")):
        trace = _record(plant, settings.tracking_seconds, tremor="none", reference=reference)
        keep = trace.t >= start
        for i, axis in enumerate(AXES):
            delay = analysis.lag(trace.rho[keep, i], trace.q[keep, i], trace.fs)
            rms = math.degrees(float(np.sqrt(np.mean((trace.q[keep, i] - trace.rho[keep, i]) ** 2))))
            out.rows += [
                Row(env_id, "voluntary", f"tracking lag {axis}, {label}", delay * 1e3, "ms", published.TRACKING_LAG),
                Row(env_id, "voluntary", f"tracking RMS error {axis}, {label}", rms, "°", published.NO_NUMBER),
            ]
    return out


def _tremor_run(plant, preset, settings, seed, damping=None, env_kwargs=None):
    trace = _record(plant, settings.tremor_seconds, seed, env_kwargs, tremor=preset, reference="hold",
                    damping=damping)
    keep = trace.t >= settings.settle_seconds
    return trace, keep


def _rating(preset):
    """The clinical rating of a severity preset (``parkinsonian-moderate`` → 3), None for the others."""
    level = preset.rpartition("-")[2]
    return tremor_module.SEVERITY_RATINGS.get(level) if preset.count("-") else None


def _physiological(plant, settings, device):
    """Physiological tremor: the person holding still with no pathological tremor, moved by their motor noise
    alone (FE, averaged over the seeds)."""
    metrics = []
    for seed in settings.seeds:
        trace, keep = _tremor_run(plant, "none", settings, seed)
        if keep.sum() >= trace.fs + settings.settle_seconds * trace.fs:
            metrics.append(analysis.tremor_metrics(trace.q[:, 0] - trace.rho[:, 0], trace.dq[:, 0] - trace.drho[:, 0],
                                                   trace.fs, margin=settings.settle_seconds))
    env_id = plant.env_id
    if not metrics:
        return [Row(env_id, "tremor", "physiological tremor", None, "", published.NO_NUMBER,
                    text="the episode ended before the analysis window")]
    where = " (inside the unpowered device)" if device else ""
    return [
        Row(env_id, "tremor", f"physiological tremor (motor noise, no pathological tremor): RMS angle FE{where}",
            math.degrees(float(np.mean([m.rms for m in metrics]))), "°", published.NO_NUMBER),
        Row(env_id, "tremor", f"physiological tremor: dominant frequency FE{where}",
            float(np.mean([m.frequency for m in metrics])), "Hz",
            published.INSIDE_DEVICE if device else published.PHYSIOLOGICAL_BAND),
    ]


def tremor(plant: Plant, settings: Settings) -> Outcome:
    """Each tremor preset with no device (module table), averaged over the seeds.

    :param plant: the env to validate
    :param settings: the presets, seeds and durations
    :returns: the rows and each preset's FE tremor PSD (``figure["psd"]``)
    """
    out = Outcome()
    env_id = plant.env_id
    device = plant.has_device()
    spectra = {}
    for preset in settings.preset_names():
        kind = PRESET_CLASS.get(preset, "pathological")
        per_seed, ended = [], False
        for seed in settings.seeds:
            trace, keep = _tremor_run(plant, preset, settings, seed)
            ended |= trace.ended
            if keep.sum() < trace.fs + settings.settle_seconds * trace.fs:
                continue
            # filtered over the whole episode, measured without settle_seconds at either end
            per_seed.append([analysis.tremor_metrics(trace.q[:, i] - trace.rho[:, i], trace.dq[:, i] - trace.drho[:, i],
                                                     trace.fs, margin=settings.settle_seconds)
                             for i in range(2)])
            if seed == settings.seeds[0]:
                spectra[preset] = analysis.psd(analysis.highpass(trace.q[keep, 0] - trace.rho[keep, 0], trace.fs),
                                               trace.fs)
        if not per_seed:
            out.rows.append(Row(env_id, "tremor", f"{preset}: tremor", None, "", published.NO_NUMBER,
                                text="the episode ended before the analysis window"))
            continue

        def mean(attr, i, scale=1.0):
            return float(np.mean([getattr(m[i], attr) for m in per_seed])) * scale

        deg = math.degrees(1.0)
        tag = f"{preset}" + (" (an episode left the ROM)" if ended else "")
        amplitude = published.AMPLITUDE.get(kind, published.NO_NUMBER)
        for i, axis in enumerate(AXES):
            out.rows += [
                Row(env_id, "tremor", f"{tag}: RMS angle {axis} (> 2 Hz)", mean("rms", i, deg), "°",
                    published.NO_NUMBER),
                Row(env_id, "tremor", f"{tag}: peak-to-peak angle {axis}", mean("peak_to_peak", i, deg), "°",
                    amplitude),
                Row(env_id, "tremor", f"{tag}: RMS angular velocity {axis}", mean("velocity_rms", i, deg), "°/s",
                    published.NO_NUMBER),
                Row(env_id, "tremor", f"{tag}: dominant frequency {axis}", mean("frequency", i), "Hz",
                    published.BANDS[kind]),
            ]
        rating = _rating(preset)
        out.rows += [
            Row(env_id, "tremor", f"{tag}: FE angular acceleration amplitude, 3–12 Hz",
                mean("acceleration_amplitude", 0), "rad/s²",
                published.FE_ACCELERATION if rating is None else published.RATED_ACCELERATION),
            Row(env_id, "tremor", f"{tag}: FE/RUD ratio of the RMS angle", mean("rms", 0) / max(mean("rms", 1), 1e-300),
                "", published.FE_OVER_RUD_ESSENTIAL if kind == "essential" else published.NO_NUMBER),
        ]
        if rating is not None:
            where = " (inside the unpowered device)" if device else ""
            out.rows.append(Row(env_id, "tremor", f"{tag}: FE RMS angle in 3–12 Hz against its clinical rating "
                                f"{rating:g}{where}", mean("band_rms", 0, deg), "°",
                                published.RATED_INSIDE_DEVICE if device else published.elble(rating)))
    out.rows += _physiological(plant, settings, device)
    if not any(_rating(p) is not None for p in settings.preset_names()):
        out.rows.append(Row(env_id, "tremor", "amplitude against the clinical rating (Elble 2006)", None, "",
                            published.ELBLE, text="no preset validated gives a severity"))
    out.figure["psd"] = spectra
    return out


def dampers(plant: Plant, settings: Settings) -> Outcome:
    """The viscous-damper ladder: tremor-band reduction and the voluntary cost (module table).

    :param plant: the env to validate
    :param settings: the ladder (``dampers``), its tremor (``damper_preset``), seeds and durations
    :returns: the rows and the ladder's curves (``figure["dampers"]``)
    """
    out = Outcome()
    env_id, preset = plant.env_id, settings.damper_preset

    def tremor_power(damping, env_kwargs=None):
        powers = []
        for seed in settings.seeds:
            trace, keep = _tremor_run(plant, preset, settings, seed, damping, env_kwargs)
            y = analysis.highpass(trace.q[keep] - trace.rho[keep], trace.fs)
            powers.append(float(np.mean(np.sum(y ** 2, axis=1))))
        return float(np.mean(powers))

    def voluntary_run(damping):
        return _record(plant, settings.tracking_seconds, settings.seeds[0], tremor="none", reference="quasiperiodic",
                       damping=damping)

    free_power, free_motion = tremor_power(None), voluntary_run(None)
    keep = free_motion.t >= settings.settle_seconds
    reductions, costs, torques = [], [], []
    for b in settings.dampers:
        reduction = 10.0 * math.log10(free_power / max(tremor_power(b), 1e-300))
        damped = voluntary_run(b)
        n = min(damped.t.size, free_motion.t.size)
        k = keep[:n]
        deviation = analysis.lowpass(damped.q[:n] - free_motion.q[:n], damped.fs)[k]
        cost = math.degrees(float(np.sqrt(np.mean(np.sum(deviation ** 2, axis=1)))))
        torque = analysis.lowpass(damped.device[:n], damped.fs)[k]
        torque_rms = float(np.sqrt(np.mean(np.sum(torque ** 2, axis=1))))
        reductions.append(reduction)
        costs.append(cost)
        torques.append(torque_rms)
        out.rows += [
            Row(env_id, "dampers", f"B = {b:g} N·m·s/rad: tremor-band power reduction ({preset})", reduction, "dB",
                published.NO_NUMBER),
            Row(env_id, "dampers", f"B = {b:g}: voluntary cost, < 2 Hz deviation from the undamped motion", cost, "°",
                published.NO_NUMBER),
            Row(env_id, "dampers", f"B = {b:g}: device torque < 2 Hz (resistance)", torque_rms, "N·m",
                published.NO_NUMBER),
        ]
    # a passive damper in the model itself (continuous, no sensor or sampling): the metamaterial damper's kind
    passive_b = PASSIVE_DAMPER
    base_damping = np.broadcast_to(np.asarray(plant.passive_damping(), float), (2,))
    passive_power = tremor_power(None, {"damping": tuple(float(v) for v in base_damping + passive_b)})
    passive_reduction = 10.0 * math.log10(free_power / max(passive_power, 1e-300))
    out.rows.append(Row(env_id, "dampers", f"passive viscous damper B = {passive_b:g} N·m·s/rad in the model (no "
                        f"sensor, no sampling): tremor-band power reduction ({preset})", passive_reduction, "dB",
                        published.VISCOUS_REDUCTION))
    out.figure["passive_damper"] = ([passive_b], [passive_reduction])
    monotone = bool(np.all(np.diff(reductions) >= -1e-9))
    out.rows.append(Row(env_id, "dampers", "the reduction rises with B", 1.0 if monotone else 0.0, "",
                        published.MONOTONE, text="yes" if monotone else "no"))
    out.figure["dampers"] = (list(settings.dampers), reductions, costs, torques)
    return out


RUNNERS = {"passive": passive, "perturbation": perturbation, "strength": strength, "voluntary": voluntary,
           "tremor": tremor, "dampers": dampers}


def run_protocols(env_id: str, settings: Settings | None = None, protocols: Sequence[str] = PROTOCOLS,
                  **env_kwargs: Any) -> Outcome:
    """Run the protocols on one env.

    :param env_id: a suppress env's id (:func:`suppress_env_ids`)
    :param settings: durations and ladders (default :meth:`Settings.full`)
    :param protocols: names from :data:`PROTOCOLS`, run in that table order
    :param env_kwargs: passed to ``gymnasium.make`` for every env the protocols build
    :returns: the rows and figure curves of every protocol
    :raises ValueError: for an env that is not a suppress env or an unknown protocol (naming the valid ones)
    """
    unknown = sorted(set(protocols) - set(PROTOCOLS))
    if unknown:
        raise ValueError(f"unknown validation protocol(s) {unknown}; valid: {', '.join(PROTOCOLS)}")
    settings = settings or Settings.full()
    plant = Plant(env_id, **env_kwargs)
    outcome = Outcome()
    for name in PROTOCOLS:
        if name in protocols:
            part = RUNNERS[name](plant, settings)
            outcome.rows += part.rows
            outcome.figure.update(part.figure)
    return outcome
