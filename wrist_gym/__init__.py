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


#: kwargs of the registered suppress ids: the person's task, with the Charles-lab passive impedance (a
#: person's wrist is not a free hinge)
SUPPRESS_DEFAULTS = {"task": "suppress", **PASSIVE_IMPEDANCE}


def _register_environments():
    """Gymnasium >= 1.0 has no plugin entry points: register on import (``gymnasium.register_envs(wrist_gym)``)."""
    from gymnasium.envs.registration import register, registry

    wrist, tawe = "wrist_gym.vector:make_wrist_vector", "wrist_gym.vector:make_tawe_vector"
    for env_id, entry_point, vector_entry_point, kwargs in (
            ("WristGym/Wrist-v0", "wrist_gym.envs.wrist_v0:WristEnv", wrist, {}),
            ("WristGym/TAWE-v0", "wrist_gym.envs.tawe_v0:TaweEnv", tawe, {}),
            # the suppress task: the person moves by their own muscles, the device does not see the intent
            ("WristGym/WristSuppress-v0", "wrist_gym.envs.wrist_v0:WristEnv", wrist, SUPPRESS_DEFAULTS),
            ("WristGym/TAWESuppress-v0", "wrist_gym.envs.tawe_v0:TaweEnv", tawe, SUPPRESS_DEFAULTS)):
        if env_id not in registry:
            # gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point"): the batched wrist_gym.vector
            register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point, kwargs=dict(kwargs))


_register_environments()
