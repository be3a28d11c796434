"""Controllers for the wrist-gym environments (imported as ``wrist_gym.controllers``).

    ctrl = wrist_gym.controllers.make(name, env, **kwargs)
    ctrl.reset(seed=None)
    action = ctrl.act(obs, info)        # env units and limits
    ctrl.stats()                        # compute time per act(): mean, median, p99 (s); QP iterations ...

Every controller gets a nominal copy of the plant (the env's MJCF without tremor; ``model_params`` for
mismatched parameters), never the true tremor.
"""
from __future__ import annotations


def _registry():
    """name -> (factory, tasks it supports)."""
    from .base import NoControl
    from .feedback import ComputedTorqueController, PDController
    from .mpc import MPCController
    from .sliding_mode import SlidingModeController
    from .suppress import BMFLCCanceller, DampingController, LowpassPD

    both, assist, suppress = ("assist", "suppress"), ("assist",), ("suppress",)
    return {
        "none": (lambda env, **kw: NoControl(env, **kw), both),
        "pd": (lambda env, **kw: PDController(env, **kw), assist),
        "pd-bmflc": (lambda env, **kw: PDController(env, **dict({"bmflc": "parkinsonian"}, **kw)), assist),
        "computed-torque": (lambda env, **kw: ComputedTorqueController(env, **kw), assist),
        "mpc": (lambda env, **kw: MPCController(env, **kw), assist),
        "mpc-bmflc": (lambda env, **kw: MPCController(env, **dict(_suppress_defaults(env, "mpc-bmflc"),
                                                                  **dict({"bmflc": "parkinsonian"}, **kw))), both),
        "damping": (lambda env, **kw: DampingController(env, **kw), suppress),
        "bmflc": (lambda env, **kw: BMFLCCanceller(env, **kw), suppress),
        "pd-lowpass": (lambda env, **kw: LowpassPD(env, **kw), suppress),
        "smc": (lambda env, **kw: SlidingModeController(env, **kw), assist),
    }


def _suppress_defaults(env, name) -> dict:
    """Tuned defaults that apply in the suppress task only (see controllers/suppress.py)."""
    from .base import task_of
    return dict(SUPPRESS_TUNED.get(name, {})) if task_of(env) == "suppress" else {}


#: the suppress task's tuned settings where they differ from a controller's class defaults
SUPPRESS_TUNED: dict = {"mpc-bmflc": {"q_scale": 0.0197}}

CONTROLLERS = ("none", "pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc", "damping", "bmflc", "pd-lowpass",
               "smc")


def controller_tasks(name: str) -> tuple:
    """The tasks a controller supports ("assist", "suppress"); learned policies: assist (their training task)."""
    if name in POLICY_ALGOS:
        return ("assist",)
    registry = _registry()
    if name not in registry:
        raise ValueError(f"unknown controller {name!r}; valid controllers: {', '.join(CONTROLLERS)}")
    return registry[name][1]
POLICY_ALGOS = ("sac", "ppo")


def available_policies() -> tuple:
    """The RL controller names (``sac``, ``ppo``) with at least one policy shipped in the package."""
    import importlib.resources
    folder = importlib.resources.files("wrist_gym.policies")
    names = {p.name.split("_")[0] for p in folder.iterdir() if p.name.endswith(".zip")}
    return tuple(a for a in POLICY_ALGOS if a in names)


def make(name: str, env, **kwargs):
    """A controller by name for ``env`` (Wrist-v0 or TAWE-v0); kwargs go to its constructor.

    ``"sac"`` and ``"ppo"`` load the policy shipped for that environment (``path=`` loads another one)."""
    from .base import task_of
    task = task_of(env)
    model = kwargs.pop("model", "true")
    identified = kwargs.pop("identified", None)
    if model != "true" or identified is not None:
        env = ModelView(env, model_plant_kwargs(env, model, identified))
    if name in POLICY_ALGOS:
        if task != "assist":
            raise ValueError(f"controller {name!r} (a policy trained on the assist task) does not support task "
                             f"{task!r}; suppress controllers: {', '.join(_for_task('suppress'))}")
        from .policy import PolicyController
        return PolicyController(env, name, **kwargs)
    registry = _registry()
    if name not in registry:
        valid = CONTROLLERS + available_policies()
        raise ValueError(f"unknown controller {name!r}; valid controllers: {', '.join(valid)}")
    factory, tasks = registry[name]
    if task not in tasks:
        raise ValueError(f"controller {name!r} supports task(s) {', '.join(tasks)}, not {task!r}; controllers for "
                         f"{task!r}: {', '.join(_for_task(task))}")
    return factory(env, **kwargs)


class ModelView:
    """The env as a controller built on a model other than the patient's sees it: everything passes through
    except ``plant_kwargs``, the parameters its nominal plant is built from."""

    def __init__(self, env, plant_kwargs):
        object.__setattr__(self, "_env", env.unwrapped)
        object.__setattr__(self, "plant_kwargs", dict(plant_kwargs))

    def __getattr__(self, name):
        return getattr(self._env, name)

    @property
    def unwrapped(self):
        return self


def model_plant_kwargs(env, model="true", identified=None) -> dict:
    """The plant kwargs a controller's model is built from: ``"true"`` the patient's own (``env.plant_kwargs``,
    a study of the ideal case), ``"nominal"`` the population average (``wrist_gym.parameters.NOMINAL_PATIENT``),
    ``"identified"`` the nominal patient with the identified kinematics (``identified``: a dict or a result of
    ``wrist_gym.identification.identify`` with joint, c0, kc, l0). Gravity and the hand preset follow the env."""
    from wrist_gym.parameters import MODELS, NOMINAL_PATIENT
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; valid models: {', '.join(MODELS)}")
    true = dict(env.unwrapped.plant_kwargs)
    if model == "true":
        if identified is not None:
            raise ValueError("identified= needs model='identified'")
        return true
    kwargs = dict(NOMINAL_PATIENT)
    if "gravity" in true:
        kwargs["gravity"] = true["gravity"]
    if true.get("hand", "paper") == "tawe":             # the measured-hand preset takes c0, kc, m only
        kwargs = {k: v for k, v in kwargs.items() if k not in ("l0", "phi0", "kphi")}
        kwargs["hand"] = "tawe"
    if model == "identified":
        if identified is None:
            raise ValueError("model='identified' needs identified= (run wrist_gym.identification.identify(env) first)")
        found = identified
        if not isinstance(identified, dict) and hasattr(identified, "estimates"):     # an identify() result
            import math
            found = {"joint": identified.joint,
                     **{k: v for k, v in identified.estimates.items() if math.isfinite(v)}}   # observable ones
            extra = getattr(identified, "nuisance", {}) or {}
            if "hand_mass" in extra:                    # l0 was fitted for this mass: keep them together
                found["m"] = extra["hand_mass"]
            for key in ("stiffness", "damping"):       # the passive impedance fitted alongside
                if key in extra:
                    kwargs[key] = tuple(max(float(v), 0.0) for v in extra[key])     # a fit can dip below 0
        if not isinstance(found, dict):
            raise ValueError(f"identified must be a dict of joint, c0, kc, l0 or an identify() result, got {identified!r}")
        valid = ("joint", "c0", "kc", "l0", "m")
        unknown = sorted(set(found) - set(valid))
        if unknown:
            raise ValueError(f"unknown identified parameter(s) {unknown}; valid: {', '.join(valid)}")
        kwargs.update({k: (float(v) if k != "joint" else v) for k, v in found.items()})
    elif identified is not None:
        raise ValueError("identified= needs model='identified'")
    return kwargs


def _for_task(task):
    return tuple(n for n, (_, tasks) in _registry().items() if task in tasks)
