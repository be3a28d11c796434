"""wrist-gym: MuJoCo models and Gymnasium environments for wrist tremor-suppression research."""
from .parameters import HAND_PRESETS, JOINT_TYPES, PASSIVE_IMPEDANCE, WristParameters, make_parameters
from .wrist import Wrist


def __getattr__(name):
    if name == "RerunRecorder":        # imported lazily: rerun-sdk is large
        from .recorder import RerunRecorder
        return RerunRecorder
    raise AttributeError(name)

__all__ = ["JOINT_TYPES", "HAND_PRESETS", "PASSIVE_IMPEDANCE", "WristParameters", "Wrist", "make_parameters",
           "RerunRecorder"]
__version__ = "0.1.0"


def _register_environments():
    """Gymnasium >= 1.0 has no plugin entry points: register on import (``gymnasium.register_envs(wrist_gym)``)."""
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point in (("WristGym/Wrist-v0", "wrist_gym.envs.wrist_v0:WristEnv"),
                                ("WristGym/TAWE-v0", "wrist_gym.envs.tawe_v0:TaweEnv")):
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)


_register_environments()
