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
SUPPRESS_TUNED: dict = {"mpc-bmflc": {"q_scale": 0.077}}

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


def _for_task(task):
    return tuple(n for n, (_, tasks) in _registry().items() if task in tasks)
