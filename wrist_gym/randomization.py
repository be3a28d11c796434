"""Per-episode randomisation of one compiled env, without recompiling its MuJoCo model.

    env = Randomized(gymnasium.make("WristGym/WristSuppress-v0"), ranges=DEFAULT_RANGES)
    obs, info = env.reset(seed=0)                                      # a random draw from the ranges
    obs, info = env.reset(seed=0, options={"tremor": "narrowband-essential", "hand_scale": 1.1})   # given values

What changes per reset (``options`` keys; each one given wins over a draw from ``ranges``):

* ``tremor`` (a preset of :mod:`wrist_gym.tremor`) and ``tremor_kwargs``: a new tremor object (Python only);
* ``reference`` and ``reference_kwargs``: a new voluntary reference (in ``suppress`` wrapped in the person's
  onset, as the env does);
* ``hand_scale``: the hand's mass and inertia times this factor, written into the compiled ``MjModel``:
  ``body_mass`` and ``body_inertia``/``body_iquat`` of every body that carries part of the hand (``hand``,
  ``swing``, the two focal-rod tips, ``centre``; :mod:`wrist_gym.model` splits the hand over them), all by the
  same factor, so the total, its centre of mass and its inertia scale exactly; the hinge armature that the
  model builder subtracts from one of them stays as it is. Then ``mj_setConst`` (the compiler's derived
  constants). Equivalent to the env kwargs ``m = s·m0, inertia = s·I0``;
* ``stiffness``, ``damping``: the passive impedance on (FE, RUD), the tendons' spring and damper;
* ``obs_noise``: the observation noise (std: a number or (angle rad, velocity rad/s)).

The env's ``plant_kwargs`` and its wrist's parameters follow (a controller built on the ``"true"`` model sees
the drawn patient; in ``suppress`` the person's internal model is rebuilt for the new hand). The equivalence
with the env kwargs is tested (``tests/test_rl_front_end_and_randomization.py``): the same trajectory to 1e-9 rad.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np

from . import kinematics, patient
from .model import ARMATURE_INERTIA
from .tremor import NarrowbandTremor, make_tremor
from .voluntary import Onset, make_reference

if TYPE_CHECKING:
    from typing import Any

    import numpy.typing as npt

#: bodies over which wrist_gym.model splits the hand (those present in the joint variant are scaled)
HAND_BODIES = ("hand", "swing", "focal_rod_pos", "focal_rod_neg", "centre")
SETTINGS = ("tremor", "tremor_kwargs", "reference", "reference_kwargs", "hand_scale", "stiffness", "damping",
            "obs_noise")

#: the patient parameters (wrist_gym.patient) a range may draw: those written without recompiling the model
PATIENT_RANGES = ("hand_scale", "stiffness_scale", "damping_scale", "tremor_rms", "tremor_rms_scale", "tremor_hz")
#: what ``ranges`` may hold: the settings, and the patient parameters of PATIENT_RANGES
RANGE_KEYS = tuple(dict.fromkeys(SETTINGS + PATIENT_RANGES))

#: the training distribution of `wrist-gym train` (a choice is a list; a (low, high) range is a dict)
DEFAULT_RANGES = {
    "assist": {"tremor": ["parkinsonian", "essential", "jbme", "narrowband-parkinsonian", "narrowband-essential"],
               "reference": ["hold", "quasiperiodic"], "hand_scale": {"low": 0.8, "high": 1.2},
               "stiffness_scale": {"low": 0.7, "high": 1.3}, "damping_scale": {"low": 0.7, "high": 1.3},
               "tremor_rms_scale": {"low": 0.7, "high": 1.3}},
    "suppress": {"tremor": ["narrowband-parkinsonian", "narrowband-essential", "parkinsonian"],
                 "reference": ["hold", "quasiperiodic"], "hand_scale": {"low": 0.8, "high": 1.2},
                 "stiffness_scale": {"low": 0.7, "high": 1.3}, "damping_scale": {"low": 0.7, "high": 1.3},
                 "tremor_rms_scale": {"low": 0.7, "high": 1.3}},
}


class ModelEditor:
    """The nominal values of one compiled wrist model, and writes of scaled values into it.

    Reads, at construction, the hand's bodies (mass and full inertia), the passive impedance of the tendons, the
    env's ``plant_kwargs``, its wrist's parameters and its observation noise: :meth:`apply` scales from these, so
    draws never compound.

    :param env: the env (possibly wrapped) whose compiled model is edited.
    """

    def __init__(self, env: gymnasium.Env) -> None:
        base = env.unwrapped
        self.env = base
        wrist = base.wrist
        model = wrist.model
        self.bodies = []
        armature = wrist.options.armature * np.diag(ARMATURE_INERTIA.get(wrist.joint, (0.0, 0.0, 0.0)))
        carrier = "swing" if wrist.joint == "ellipsoidal" else "hand"       # the body the builder subtracted from
        for name in HAND_BODIES:
            try:
                body = model.body(name).id
            except KeyError:
                continue
            rotation = kinematics.quat_to_matrix(model.body_iquat[body])
            full = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
            self.bodies.append((body, float(model.body_mass[body]), full,
                                armature if name == carrier else np.zeros((3, 3))))
        self.tendons = [model.tendon(n).id for n in ("fe_angle", "rud_angle")]
        self.stiffness0 = model.tendon_stiffness[self.tendons].copy()
        self.damping0 = model.tendon_damping[self.tendons].copy()
        self.plant_kwargs0 = dict(base.plant_kwargs)
        self.params0 = wrist.params
        self.obs_noise0 = base.obs_noise.copy()
        self.hand_scale = 1.0

    def apply(self, hand_scale: float = 1.0, stiffness: npt.ArrayLike | None = None,
              damping: npt.ArrayLike | None = None) -> bool:
        """Write hand scale and impedance (None: the env's own) into the compiled model; True if it changed.

        Also updates what follows from them: the env's ``plant_kwargs``, its wrist's parameters and (suppress)
        the person's internal model.

        :param hand_scale: the factor on the hand's mass and inertia (1: the nominal hand).
        :param stiffness: the passive stiffness on (FE, RUD), N·m/rad, or one value for both (None: the env's own).
        :param damping: the passive damping on (FE, RUD), N·m·s/rad, or one value for both (None: the env's own).
        :returns: whether the model changed.
        :raises ValueError: for a ``hand_scale`` that is not a positive finite factor, or a negative stiffness or
            damping.
        """
        base, wrist = self.env, self.env.wrist
        model = wrist.model
        stiffness = self.stiffness0 if stiffness is None else np.broadcast_to(np.asarray(stiffness, float), (2,))
        damping = self.damping0 if damping is None else np.broadcast_to(np.asarray(damping, float), (2,))
        s = float(hand_scale)
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"hand_scale must be a positive factor, got {hand_scale!r}")
        if np.any(stiffness < 0) or np.any(damping < 0):
            raise ValueError(f"stiffness and damping must be non-negative, got {stiffness!r}, {damping!r}")
        changed = (s != self.hand_scale or not np.array_equal(stiffness, model.tendon_stiffness[self.tendons])
                   or not np.array_equal(damping, model.tendon_damping[self.tendons]))
        if not changed:
            return False
        for body, mass, full, armature in self.bodies:
            model.body_mass[body] = s * mass
            # the builder wrote (share·I − points) − A; the kwargs env has s·(share·I − points) − A
            scaled = s * full + (s - 1.0) * armature
            values, vectors = np.linalg.eigh(scaled)
            if np.linalg.det(vectors) < 0:
                vectors[:, 0] = -vectors[:, 0]
            model.body_inertia[body] = values
            model.body_iquat[body] = kinematics.matrix_to_quat(vectors)
        model.tendon_stiffness[self.tendons] = stiffness
        model.tendon_damping[self.tendons] = damping
        mujoco.mj_setConst(model, wrist.data)
        self.hand_scale = s
        # what the controllers' "true" model and the person's internal model are built from
        kwargs = dict(self.plant_kwargs0)
        p0 = self.params0
        kwargs.update(m=s * p0.mass, inertia=tuple(map(tuple, s * p0.inertia_matrix)),
                      stiffness=tuple(map(float, stiffness)), damping=tuple(map(float, damping)))
        if s == 1.0 and "m" not in self.plant_kwargs0:
            kwargs.pop("m")
        if s == 1.0 and "inertia" not in self.plant_kwargs0:
            kwargs.pop("inertia")
        base.plant_kwargs = kwargs
        wrist.params = dataclasses.replace(p0, mass=s * p0.mass, inertia=kwargs.get("inertia", p0.inertia),
                                           stiffness=tuple(map(float, stiffness)),
                                           damping=tuple(map(float, damping))).validate()
        if base.task.name == "suppress":            # the person's internal model is their own (new) wrist
            base.task.bind(base.physics)
        return True


def apply_settings(env: gymnasium.Env, editor: ModelEditor, settings: dict) -> None:
    """Write ``settings`` (keys of :data:`SETTINGS`) into the env before its reset.

    The tremor and the reference are rebuilt where given (the reference keeps the env's onset); the hand scale
    and impedance are written by ``editor`` (absent: the nominal ones); the observation noise is the given one or
    the env's own.

    :param env: the env (possibly wrapped).
    :param editor: the env's :class:`ModelEditor`.
    :param settings: the values, by key of :data:`SETTINGS`.
    :raises ValueError: for an unknown key, a bad tremor or reference, a bad hand scale or impedance, or a
        negative or non-finite ``obs_noise``.
    """
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise ValueError(f"unknown randomisation setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
    base = env.unwrapped
    if "tremor" in settings or "tremor_kwargs" in settings:
        name = settings.get("tremor", getattr(base.tremor, "name", "parkinsonian"))
        base.tremor = make_tremor(name, hand=base.plant_kwargs["hand"], **(settings.get("tremor_kwargs") or {}))
    if "reference" in settings or "reference_kwargs" in settings:
        current = base.reference
        onset = current.onset if isinstance(current, Onset) else None
        name = settings.get("reference", current.name)
        reference = make_reference(name, **(settings.get("reference_kwargs") or {}))
        base.reference = Onset(reference, onset) if onset is not None else reference
    editor.apply(settings.get("hand_scale", 1.0), settings.get("stiffness"), settings.get("damping"))
    noise = settings.get("obs_noise")
    if noise is None:
        base.obs_noise = editor.obs_noise0.copy()
    else:
        noise = np.broadcast_to(np.asarray(noise, float), (2,))
        if np.any(noise < 0) or not np.all(np.isfinite(noise)):
            raise ValueError(f"obs_noise must be non-negative std (angle, velocity), got {settings['obs_noise']!r}")
        base.obs_noise = np.repeat(noise, 2)


def _draw(rng, spec):
    if isinstance(spec, (list, tuple)):
        return spec[int(rng.integers(len(spec)))]
    if isinstance(spec, dict) and set(spec) == {"low", "high"}:
        return float(rng.uniform(spec["low"], spec["high"]))
    return spec


class Randomized(gymnasium.Wrapper):
    """Randomises tremor, reference, hand, impedance and sensor noise at every reset of one compiled env.

    ``ranges``: keys of :data:`SETTINGS` plus the patient parameters of :data:`PATIENT_RANGES`, in the
    vocabulary of :mod:`wrist_gym.patient` (``stiffness_scale`` and ``damping_scale`` are factors on the env's own
    impedance here; ``tremor_rms_scale`` applies to narrow-band presets and is skipped for others); a list is a
    uniform choice,
    ``{"low", "high"}`` a uniform range, anything else a fixed value. ``reset(options=...)`` values override
    the draw (and pass ``tremor_seed``/``intent_seed`` on to the env); ``info["randomization"]`` is what was
    applied.

    :param env: the env to randomise (one compiled model, edited in place).
    :param ranges: what to draw at each reset, by key of :data:`RANGE_KEYS` (None: nothing; e.g.
        ``DEFAULT_RANGES["suppress"]``).
    :raises ValueError: for an unknown key of ``ranges`` (the patient parameters that need a recompiled model
        among them).
    """

    def __init__(self, env: gymnasium.Env, ranges: dict | None = None) -> None:
        super().__init__(env)
        self.ranges = dict(ranges or {})
        unknown = sorted(set(self.ranges) - set(RANGE_KEYS))
        if unknown:
            others = sorted(set(patient.PATIENT_PARAMETERS) - set(PATIENT_RANGES))
            raise ValueError(f"unknown randomisation range(s) {unknown}; valid: {', '.join(RANGE_KEYS)} (the patient "
                             f"parameters {', '.join(others)} need a recompiled model: give them to the env)")
        self.editor = ModelEditor(env)
        self._rng = np.random.default_rng()

    def sample(self, rng: np.random.Generator) -> dict:
        """One draw from ``ranges``, as settings (the patient parameters turned into the settings they write).

        :param rng: the generator of the draw.
        :returns: the drawn settings, by key of :data:`SETTINGS`.
        """
        drawn = {}
        for key in ("tremor", "reference", "hand_scale", "obs_noise"):
            if key in self.ranges:
                drawn[key] = _draw(rng, self.ranges[key])
        for key, nominal in (("stiffness", self.editor.stiffness0), ("damping", self.editor.damping0)):
            if f"{key}_scale" in self.ranges:
                drawn[key] = tuple(float(v) for v in _draw(rng, self.ranges[f"{key}_scale"]) * nominal)
        tremor = drawn.get("tremor", getattr(self.env.unwrapped.tremor, "name", None))
        for name in ("tremor_rms", "tremor_rms_scale", "tremor_hz"):     # written by the patient vocabulary
            if name in self.ranges:
                if name == "tremor_rms_scale" and tremor not in NarrowbandTremor.PRESETS:
                    continue
                kwargs = {"tremor": tremor, "tremor_kwargs": drawn.get("tremor_kwargs", {})}
                patient.apply(kwargs, name, _draw(rng, self.ranges[name]), tremor)
                drawn["tremor_kwargs"] = kwargs["tremor_kwargs"]
        return drawn

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw the settings, write them into the env (given ``options`` win over the draw), reset it.

        :param seed: seeds both the draw (a stream of its own) and the env's reset (None: neither reseeded).
        :param options: settings by key of :data:`SETTINGS`, and the env's own reset options.
        :returns: the env's observation and info, with ``info["randomization"]`` the settings applied.
        :raises ValueError: for bad settings, and as the env's ``reset``.
        """
        if seed is not None:                # its own stream of the seed, not the env's (the same PCG64 draws)
            self._rng = np.random.default_rng([int(seed), 0x5EED])
        options = dict(options or {})
        given = {k: options.pop(k) for k in list(options) if k in SETTINGS}
        settings = self.sample(self._rng)
        if "tremor" in given and "tremor_kwargs" not in given:
            settings.pop("tremor_kwargs", None)
        settings.update(given)
        apply_settings(self.env, self.editor, settings)
        obs, info = self.env.reset(seed=seed, options=options or None)
        info["randomization"] = settings
        return obs, info


def equivalent_kwargs(env: gymnasium.Env, settings: dict) -> dict:
    """The env kwargs that build, by compilation, the env that ``settings`` give by writing into the model.

    ``hand_scale`` becomes ``m`` and ``inertia`` scaled from the nominal hand; the other settings are kwargs of
    the same name.

    :param env: the env the settings were (or would be) applied to: a :class:`Randomized` one, or the plain env.
    :param settings: the settings, by key of :data:`SETTINGS`.
    :returns: the env kwargs.
    """
    base = env.unwrapped
    kwargs = {}
    for key in ("tremor", "tremor_kwargs", "reference", "reference_kwargs", "stiffness", "damping", "obs_noise"):
        if key in settings:
            kwargs[key] = settings[key]
    if settings.get("hand_scale", 1.0) != 1.0:
        s = settings["hand_scale"]
        editor = getattr(env, "editor", None)
        params = editor.params0 if editor is not None else base.wrist.params       # the nominal hand
        kwargs["m"] = s * params.mass
        kwargs["inertia"] = tuple(map(tuple, s * params.inertia_matrix))
    return kwargs
