"""Controllers for the wrist-gym environments (imported as ``wrist_gym.controllers``).

    ctrl = wrist_gym.controllers.make(name, env, **kwargs)
    ctrl.reset(seed=None)
    action = ctrl.act(obs, info)        # env units and limits
    ctrl.stats()                        # compute time per act(): mean, median, p99 (s); QP iterations ...

Every controller gets a nominal copy of the plant (the env's MJCF without tremor; ``model_params`` for
mismatched parameters), never the true tremor.

Your own controllers (each then works everywhere a name does, ``wrist-gym bench --controllers`` included):

* ``wrist_gym.controllers.register("mine", MyController, tasks=("suppress",))`` in the running process;
* an entry point in your package's metadata, discovered by :func:`make`::

      [project.entry-points."wrist_gym.controllers"]
      mine = "my_pkg.module:MyController"        # a Controller subclass or a factory(env, **kwargs)

* ``load_plugin("my_pkg.module:MyController")``, which imports that module (from ``sys.path``; on the CLI,
  ``wrist-gym bench --controllers my_pkg.module:MyController --plugin-path DIR``) and registers the class under
  that name;
* ``wrist_gym.rl.register_policy(path)`` (``--policy path`` on the CLI): a saved policy (``.pt`` + ``.json``
  from ``wrist-gym train``, or a stable-baselines3 ``.zip``), read without unpickling.

The learned controllers ``sac``, ``ppo`` and ``ars`` are entry points of wrist-gym itself
(:mod:`wrist_gym.rl.controller`, declared in its ``pyproject.toml``): the registry finds them as it finds
yours, and this package never imports the layer above it.

**Names never import.** :func:`make` looks a name up in closed registries only: the built-in controllers, the
registered ones and the installed entry points. A ``module:Class`` string is imported only by an explicit
:func:`load_plugin` call (which ``run_suite`` makes for the controller names its caller passes); data files
(policy cards, suite files) name controllers and never cause an import.

A factory's tasks are its ``tasks`` attribute (``Controller.tasks``, default ``("assist",)``) unless given.
A minimal controller is ``examples/my_controller.py``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from wrist_gym.parameters import MODELS, NOMINAL_PATIENT, PAPER_NOMINAL_PATIENT

from .base import NoControl, task_of
from .feedback import ComputedTorqueController, PDController
from .mpc import MPCController
from .sliding_mode import SlidingModeController
from .suppress import (BandImpedance, BMFLCCanceller, BMFLCKFCanceller, DampingController, EHWFLCKFCanceller,
                       LowpassPD, WFLCCanceller, WFLCKFCanceller)
from .tuned import tuned_parameters

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from typing import Any

    import gymnasium

    from wrist_gym.controllers.base import Controller
    from wrist_gym.identification import IdentificationResult

ENTRY_POINT_GROUP = "wrist_gym.controllers"
#: what an unknown-name error suggests
_UNKNOWN_HINT = ("(your own: controllers.register(name, cls), an entry point in group 'wrist_gym.controllers', "
                 "controllers.load_plugin('package.module:Class') or --controllers package.module:Class "
                 "--plugin-path DIR on the CLI; a saved policy: --policy PATH)")
#: name -> (factory, tasks) registered in this process with register()
_USER: dict = {}


def register(name: str, factory: Callable[..., Controller], tasks: Sequence[str] | None = None,
             replace: bool = False) -> str:
    """Make ``factory(env, **kwargs) -> Controller`` available as ``name`` (tasks: those it supports;
    default: ``factory.tasks``, else ``("assist",)``). A built-in name, or a registered one without
    ``replace=True``, is refused.

    :param name: the controller's name.
    :param factory: a Controller class or a callable ``(env, **kwargs) -> Controller``.
    :param tasks: the tasks it supports (default: ``factory.tasks``).
    :param replace: whether it may replace a name registered before.
    :returns: the name.
    :raises ValueError: for a built-in name, a name taken without ``replace``, or unknown tasks.
    """
    if not isinstance(name, str) or not name or any(c in name for c in "|/"):
        raise ValueError(f"a controller name must be a non-empty string without '|' or '/', got {name!r}")
    if not callable(factory):
        raise ValueError(f"controller {name!r}: the factory must be callable (a Controller class or a function)")
    if name in _builtin() or name in POLICY_ALGOS or (name in _USER and not replace):
        raise ValueError(f"controller {name!r} is already registered (use another name"
                         f"{'' if name in _builtin() or name in POLICY_ALGOS else ', or replace=True'})")
    _USER[name] = (factory, _tasks_of(factory, tasks))
    return name


def unregister(name: str) -> None:
    """Remove a controller registered with :func:`register` (a name not registered is ignored).

    :param name: the controller's name.
    """
    _USER.pop(name, None)


def _tasks_of(factory, tasks=None) -> tuple:
    tasks = tuple(tasks if tasks is not None else getattr(factory, "tasks", ("assist",)))
    bad = [t for t in tasks if t not in ("assist", "suppress")]
    if not tasks or bad:
        raise ValueError(f"tasks must be a non-empty subset of ('assist', 'suppress'), got {tasks!r}")
    return tasks


def load_plugin(spec: str, tasks: Sequence[str] | None = None) -> str:
    """Import ``package.module:Attribute`` (a Controller class or a ``factory(env, **kwargs)``) and register it
    under the name ``spec``; returns the name. The one place a controller name imports code: call it only for
    names your own code or command line chose (never for a name read from a data file). Loading the same spec
    again is a no-op.

    :param spec: ``package.module:Attribute``.
    :param tasks: the tasks it supports (default: the attribute's ``tasks``).
    :returns: the registered name (``spec``).
    :raises ValueError: when the module cannot be imported or the attribute is not a controller factory.
    """
    import importlib
    if not isinstance(spec, str) or spec.count(":") != 1 or spec.startswith("policy:"):
        raise ValueError(f"controller plugin {spec!r}: expected 'package.module:Attribute'")
    if spec in _USER:
        return spec
    module, _, attr = spec.partition(":")
    if not module or not attr or not all(p.isidentifier() for p in module.split(".") + attr.split(".")):
        raise ValueError(f"controller plugin {spec!r}: expected 'package.module:Attribute' (dotted identifiers)")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as error:
        raise ValueError(f"controller {spec!r}: cannot import it ({type(error).__name__}: {error}); the module "
                         f"must be importable (an installed package, or a folder given with --plugin-path)") from None
    if not callable(obj):
        raise ValueError(f"controller {spec!r} is not callable (a Controller class or a factory(env, **kwargs))")
    _USER[spec] = (obj, _tasks_of(obj, tasks))
    return spec


def is_plugin_spec(name: str) -> bool:
    """Whether ``name`` has the form of a ``package.module:Attribute`` plugin (not a ``policy:`` name).

    :param name: a controller name.
    :returns: True for a plugin spec.
    """
    return isinstance(name, str) and ":" in name and not name.startswith("policy:")


def _entry_points() -> dict:
    """name -> (factory, tasks) of the installed ``wrist_gym.controllers`` entry points (loaded on use)."""
    from importlib.metadata import entry_points
    found = {}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        if point.name in POLICY_ALGOS and not point.value.startswith("wrist_gym."):
            continue                        # sac, ppo, ars: the shipped policies' names, wrist-gym's own
        found.setdefault(point.name, point)
    return found


def _plugin(name):
    """(factory, tasks) of a user controller name, or None: registered in this process, or an entry point.
    Nothing is imported for a name that is neither (a ``module:Class`` string needs :func:`load_plugin`)."""
    if name in _USER:
        return _USER[name]
    point = _entry_points().get(name)
    if point is not None:
        try:
            factory = point.load()
        except Exception as error:
            raise ValueError(f"controller {name!r} (entry point {point.value!r}) cannot be loaded: "
                             f"{type(error).__name__}: {error}") from None
        return factory, _tasks_of(factory)
    return None


def user_controllers() -> dict:
    """The controllers registered in this process (name -> (factory, tasks)): a benchmark hands the picklable
    ones to its worker processes.

    :returns: a copy of the registrations.
    """
    return dict(_USER)


def data_file_names() -> tuple:
    """The controller names a data file (a policy card's base controller, a suite file) may use: the built-in
    controllers, those registered in this process and the installed entry points, never a ``module:Class``
    string (which would import code) nor a learned policy (whose card could name another policy).

    :returns: the names.
    """
    names = tuple(_builtin()) + tuple(n for n in _USER if not n.startswith("policy:") and not is_plugin_spec(n))
    return names + tuple(n for n in _entry_points() if n not in names and n not in POLICY_ALGOS)


def _builtin():
    """name -> (factory, tasks it supports): the controllers that ship with wrist-gym."""

    both, assist, suppress = ("assist", "suppress"), ("assist",), ("suppress",)

    def preset(cls, **fixed):
        """A factory of ``cls`` with ``fixed`` keyword defaults, declaring the class's tunable parameters."""
        def factory(env, **kw):
            return cls(env, **dict(fixed, **kw))
        factory.tunable = dict(getattr(cls, "tunable", {}) or {})
        factory.__wrapped__ = cls             # its defaults: the class's (the tuning harness's first trial)
        return factory

    def mpc_bmflc(env, **kw):
        return MPCController(env, **dict(_suppress_defaults(env, "mpc-bmflc"), **dict({"bmflc": "parkinsonian"}, **kw)))

    mpc_bmflc.tunable = MPCController.tunable
    mpc_bmflc.__wrapped__ = MPCController
    return {
        "none": (preset(NoControl), both),
        "pd": (preset(PDController), assist),
        "pd-bmflc": (preset(PDController, bmflc="parkinsonian"), assist),
        "computed-torque": (preset(ComputedTorqueController), assist),
        "mpc": (preset(MPCController), assist),
        "mpc-bmflc": (mpc_bmflc, both),
        "damping": (DampingController, suppress),
        "bmflc": (BMFLCCanceller, suppress),
        "pd-lowpass": (LowpassPD, suppress),
        "wflc": (WFLCCanceller, suppress),
        "wflc-kf": (WFLCKFCanceller, suppress),
        "bmflc-kf": (BMFLCKFCanceller, suppress),
        "ehwflc-kf": (EHWFLCKFCanceller, suppress),
        "band-impedance": (BandImpedance, suppress),
        "smc": (preset(SlidingModeController), assist),
    }


def _registry():
    """name -> (factory, tasks it supports): the built-in controllers and those registered in this process
    (entry points are resolved by name, see :func:`make`)."""
    registry = _builtin()
    for name, entry in _USER.items():
        registry.setdefault(name, entry)
    return registry


def _lookup(name):
    """(factory, tasks) of any controller name but the shipped policies, or None."""
    entry = _registry().get(name)
    return entry if entry is not None else _plugin(name)


def all_names() -> tuple:
    """Every controller name known without importing anything: built-in, registered, entry points (the learned
    policies ``sac``, ``ppo``, ``ars`` among them).

    :returns: the names, in the registry's order.
    """
    points = _entry_points()
    names = CONTROLLERS + tuple(n for n in _registry() if n not in CONTROLLERS)
    names += tuple(n for n in POLICY_ALGOS if n in points and n not in names)
    return names + tuple(n for n in points if n not in names)


def _suppress_defaults(env, name) -> dict:
    """Tuned defaults that apply in the suppress task only (see controllers/suppress.py)."""
    return dict(SUPPRESS_TUNED.get(name, {})) if task_of(env) == "suppress" else {}


#: the suppress task's tuned settings where they differ from a controller's class defaults
SUPPRESS_TUNED: dict = {"mpc-bmflc": {"q_scale": 0.0197}}

#: the built-in controller names, in the order every listing, table and figure uses (the learned ones,
#: POLICY_ALGOS, follow them)
CONTROLLERS = ("none", "damping", "bmflc", "pd-lowpass", "pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc",
               "smc", "wflc", "wflc-kf", "bmflc-kf", "ehwflc-kf", "band-impedance")

#: the keyword each estimator controller takes the diagnosed tremor class by (a clinician's diagnosis)
DIAGNOSIS_KWARGS = {"bmflc": "bmflc", "pd-bmflc": "bmflc", "mpc-bmflc": "bmflc", "wflc": "tremor_class",
                    "wflc-kf": "tremor_class", "bmflc-kf": "tremor_class", "ehwflc-kf": "tremor_class",
                    "band-impedance": "tremor_class"}


def diagnosis_kwargs(name: str, diagnosis: str | None) -> dict:
    """The keyword arguments that configure controller ``name`` for a diagnosed tremor class.

    :param name: a controller name (one that takes no diagnosis gets none).
    :param diagnosis: the class a generator declares (``wrist_gym.tremor.DIAGNOSED_BANDS``), or None when
        unknown (the controller's default, Parkinsonian, stays).
    :returns: e.g. ``{"bmflc": "essential"}`` or ``{"tremor_class": "essential"}``; ``{}`` for the others.
    """
    key = DIAGNOSIS_KWARGS.get(name)
    return {} if key is None or diagnosis is None else {key: diagnosis}


def tunable(name: str) -> dict:
    """The tunable parameters of controller ``name``: constructor keyword -> (low, high, unit) (the factory's
    ``tunable`` attribute; {} for a factory that declares none).

    :param name: a controller name.
    :returns: keyword -> (low, high, unit).
    :raises ValueError: for an unknown name.
    """
    entry = _lookup(name)
    if entry is None:
        raise unknown_controllers([name])
    return dict(getattr(entry[0], "tunable", {}) or {})


def unknown_controllers(names: Sequence[str]) -> ValueError:
    """The error for controller names that resolve to nothing: the valid names and how to add your own.

    :param names: the unknown names.
    :returns: the error (to raise).
    """
    what = f"controller {names[0]!r}" if len(names) == 1 else f"controller(s) {list(names)}"
    return ValueError(f"unknown {what}; valid controllers: {', '.join(all_names())} {_UNKNOWN_HINT}")


def controller_tasks(name: str) -> tuple:
    """The tasks a controller supports ("assist", "suppress"); learned policies: those of their shipped policies.

    :param name: a controller name.
    :returns: the tasks.
    :raises ValueError: for an unknown name.
    """
    entry = _lookup(name)
    if entry is None:
        raise unknown_controllers([name])
    return entry[1]


#: the names of the learned controllers (entry points of wrist-gym's own rl layer); reserved
POLICY_ALGOS = ("sac", "ppo", "ars")


def make(name: str, env: gymnasium.Env, **kwargs: Any) -> Controller:
    """A controller by name for ``env`` (a wrist-gym env); kwargs go to its constructor.

    ``plant_model=`` ("true", "nominal", "identified", with ``identified=``) chooses the plant model the controller is
    built on (:func:`plant_model_kwargs`). A factory with a ``bind(env, kwargs) -> kwargs`` method gets the
    patient's env first, before any model view: ``"sac"``, ``"ppo"`` and ``"ars"`` pick there the shipped policy
    trained for this env's device, task and passive impedance, whatever its id (:mod:`wrist_gym.rl.shipped`;
    ``path=`` loads another one).

    The tuned parameters of the controller's tuning card for the env's id (:mod:`wrist_gym.controllers.tuned`,
    written by ``wrist-gym tune``) are its defaults: an explicit keyword argument wins, ``tuned=False`` builds it
    with its own defaults, and a name or env without a card gets its own defaults.

    :param name: a controller name (:func:`all_names`).
    :param env: the env it controls.
    :param kwargs: its constructor's keyword arguments, plus ``plant_model``, ``identified`` and
        ``tuned`` (False: no tuning card).
    :returns: the controller.
    :raises ValueError: for an unknown name, a task it does not support, or bad keyword arguments.
    """
    use_card = kwargs.pop("tuned", True)
    if not isinstance(use_card, bool):
        raise ValueError(f"controllers.make: tuned must be True (the tuning card's parameters, the default) or "
                         f"False (the controller's own defaults), got {use_card!r}")
    task = task_of(env)
    entry = _lookup(name)
    if entry is None:
        raise unknown_controllers([name])
    factory, tasks = entry
    if task not in tasks:
        raise ValueError(f"controller {name!r} supports task(s) {', '.join(tasks)}, not {task!r}; controllers for "
                         f"{task!r}: {', '.join(_for_task(task))}")
    bind = getattr(factory, "bind", None)
    if callable(bind):
        kwargs = bind(env, dict(kwargs))
    if use_card:
        spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
        card = tuned_parameters(name, getattr(spec, "id", None), getattr(factory, "tunable", {}) or {})
        kwargs = dict(card, **kwargs)
    if "model" in kwargs:
        raise ValueError("controllers.make: the controller's plant model is plant_model= ('true', 'nominal', "
                         "'identified'), not model=")
    plant_model = kwargs.pop("plant_model", "true")
    identified = kwargs.pop("identified", None)
    if plant_model != "true" or identified is not None:
        env = PlantModelView(env, plant_model_kwargs(env, plant_model, identified))
    return factory(env, **kwargs)


class PlantModelView:
    """The env as a controller built on a model other than the patient's sees it: everything passes through
    except ``plant_kwargs``, the parameters its nominal plant is built from.

    :param env: the env (wrapped or not).
    :param plant_kwargs: the parameters of the controller's plant model.
    """

    def __init__(self, env: gymnasium.Env, plant_kwargs: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_env", env.unwrapped)
        object.__setattr__(self, "plant_kwargs", dict(plant_kwargs))

    def __getattr__(self, name):
        return getattr(self._env, name)

    @property
    def unwrapped(self) -> PlantModelView:
        """The view itself (a controller's ``env.unwrapped`` stays the view)."""
        return self


def plant_model_kwargs(env: gymnasium.Env, plant_model: str = "true",
                       identified: IdentificationResult | Mapping[str, Any] | None = None) -> dict:
    """The plant kwargs a controller's model is built from: ``"true"`` the patient's own (``env.plant_kwargs``,
    a study of the ideal case), ``"nominal"`` the population average (``wrist_gym.parameters.NOMINAL_PATIENT``;
    the paper's-hand ids: ``PAPER_NOMINAL_PATIENT``),
    ``"identified"`` the nominal patient with the identified kinematics (``identified``: a dict or a result of
    ``wrist_gym.identification.identify`` with joint, c0, kc, l0). Gravity and the hand preset follow the env.

    :param env: the patient's env.
    :param plant_model: ``"true"``, ``"nominal"`` or ``"identified"``.
    :param identified: the identified kinematics (``plant_model="identified"`` only).
    :returns: the plant kwargs.
    :raises ValueError: for an unknown ``plant_model``, or ``identified`` missing, unneeded or malformed.
    """
    if plant_model not in MODELS:
        raise ValueError(f"unknown plant_model {plant_model!r}; valid: {', '.join(MODELS)}")
    true = dict(env.unwrapped.plant_kwargs)
    if plant_model == "true":
        if identified is not None:
            raise ValueError("identified= needs plant_model='identified'")
        return true
    # the human-hand ids' nominal is NOMINAL_PATIENT; the paper's-hand ids keep theirs (PAPER_NOMINAL_PATIENT)
    kwargs = dict(NOMINAL_PATIENT if true.get("hand", "paper") == "human" else PAPER_NOMINAL_PATIENT)
    if "gravity" in true:
        kwargs["gravity"] = true["gravity"]
    if true.get("hand", "paper") == "tawe":             # the measured-hand preset takes c0, kc, m only
        kwargs = {k: v for k, v in kwargs.items() if k not in ("l0", "phi0", "kphi")}
        kwargs["hand"] = "tawe"
    if plant_model == "identified":
        if identified is None:
            raise ValueError("plant_model='identified' needs identified= (run wrist_gym.identification.identify(env) first)")
        found = identified
        if not isinstance(identified, dict) and hasattr(identified, "estimates"):     # an identify() result
            import math
            found = {"joint": identified.joint,
                     **{k: v for k, v in identified.estimates.items() if math.isfinite(v)}}   # observable ones
            extra = getattr(identified, "nuisance", {}) or {}
            if "hand_mass" in extra:                    # l0 was fitted for this mass: keep them together
                found["m"] = extra["hand_mass"]
            for key in ("stiffness", "damping"):       # the passive impedance fitted alongside (diagonal:
                if key in extra:                        # the nominal coupling terms go with the nominal diagonal)
                    kwargs[key] = tuple(max(float(v), 0.0) for v in extra[key])     # a fit can dip below 0
                    kwargs.pop(f"{key}_coupling", None)
        if not isinstance(found, dict):
            raise ValueError(f"identified must be a dict of joint, c0, kc, l0 or an identify() result, got {identified!r}")
        valid = ("joint", "c0", "kc", "l0", "m")
        unknown = sorted(set(found) - set(valid))
        if unknown:
            raise ValueError(f"unknown identified parameter(s) {unknown}; valid: {', '.join(valid)}")
        kwargs.update({k: (float(v) if k != "joint" else v) for k, v in found.items()})
    elif identified is not None:
        raise ValueError("identified= needs plant_model='identified'")
    return kwargs


def _for_task(task):
    return tuple(n for n, (_, tasks) in _registry().items() if task in tasks)


def known(name: str) -> bool:
    """Whether ``name`` resolves to a controller (without building one).

    :param name: a controller name.
    :returns: True if it resolves.
    """
    try:
        return _lookup(name) is not None
    except ValueError:
        return False
