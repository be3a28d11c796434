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
    from .base import NoControl
    from .feedback import ComputedTorqueController, PDController
    from .mpc import MPCController
    from .sliding_mode import SlidingModeController

    return {
        "none": lambda env, **kw: NoControl(env, **kw),
        "pd": lambda env, **kw: PDController(env, **kw),
        "pd-bmflc": lambda env, **kw: PDController(env, **dict({"bmflc": "parkinsonian"}, **kw)),
        "computed-torque": lambda env, **kw: ComputedTorqueController(env, **kw),
        "mpc": lambda env, **kw: MPCController(env, **kw),
        "mpc-bmflc": lambda env, **kw: MPCController(env, **dict({"bmflc": "parkinsonian"}, **kw)),
        "smc": lambda env, **kw: SlidingModeController(env, **kw),
    }


CONTROLLERS = ("none", "pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc", "smc")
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
    if name in POLICY_ALGOS:
        from .policy import PolicyController
        return PolicyController(env, name, **kwargs)
    registry = _registry()
    if name not in registry:
        valid = CONTROLLERS + available_policies()
        raise ValueError(f"unknown controller {name!r}; valid controllers: {', '.join(valid)}")
    return registry[name](env, **kwargs)
