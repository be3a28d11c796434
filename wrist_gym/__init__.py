"""wrist-gym: MuJoCo models and Gymnasium environments for wrist tremor-suppression research."""
from .parameters import (COUPLED_PASSIVE_IMPEDANCE, HAND_PRESETS, JOINT_TYPES, PASSIVE_IMPEDANCE, WristParameters,
                         make_parameters)
from .wrist import Wrist


def __getattr__(name: str):
    if name == "RerunRecorder":        # imported lazily: rerun-sdk is large
        from .recorder import RerunRecorder
        return RerunRecorder
    raise AttributeError(name)

__all__ = ["JOINT_TYPES", "HAND_PRESETS", "PASSIVE_IMPEDANCE", "COUPLED_PASSIVE_IMPEDANCE", "WristParameters", "Wrist", "make_parameters",
           "RerunRecorder", "ENV_IDS", "CURRENT_IDS", "__version__"]
__version__ = "0.1.0"


#: kwargs of the registered suppress ids: the person's task, with the Charles-lab passive impedance (a
#: person's wrist is not a free hinge)
SUPPRESS_DEFAULTS = {"task": "suppress", **PASSIVE_IMPEDANCE}
#: kwargs of the v1 assist ids: the v0 task with the person's passive impedance on (v0 has none: with zero
#: torque its hand leaves the ROM in 0.22 s), as in the benchmark's assist scenarios
ASSIST_V1_DEFAULTS = dict(PASSIVE_IMPEDANCE)
#: kwargs of the human-hand versions (Wrist-v2, TAWE-v2, WristSuppress-v1, TAWESuppress-v1): the anthropometric
#: hand (parameters.human_hand) with the passive impedance and its FE–RUD coupling, in MuJoCo; in the suppress
#: task the person tuned for that hand (person.PERSON_PRESETS["human"])
HUMAN_DEFAULTS = {"hand": "human", **COUPLED_PASSIVE_IMPEDANCE}

#: every registered id -> (entry point, vector entry point, kwargs). v0 ids keep their behaviour (golden
#: hashes in tests/test_person.py); a behaviour change gets a new version.
ENV_IDS = {
    "WristGym/Wrist-v0": ("wrist_gym.envs.registration:make_wrist", "wrist_gym.vector:make_wrist_vector", {}),
    "WristGym/TAWE-v0": ("wrist_gym.envs.registration:make_tawe", "wrist_gym.vector:make_tawe_vector", {}),
    "WristGym/Wrist-v1": ("wrist_gym.envs.registration:make_wrist", "wrist_gym.vector:make_wrist_vector",
                          ASSIST_V1_DEFAULTS),
    "WristGym/TAWE-v1": ("wrist_gym.envs.registration:make_tawe", "wrist_gym.vector:make_tawe_vector",
                         ASSIST_V1_DEFAULTS),
    # the suppress task: the person moves by their own muscles, the device does not see the intent
    "WristGym/WristSuppress-v0": ("wrist_gym.envs.registration:make_wrist", "wrist_gym.vector:make_wrist_vector",
                                  SUPPRESS_DEFAULTS),
    "WristGym/TAWESuppress-v0": ("wrist_gym.envs.registration:make_tawe", "wrist_gym.vector:make_tawe_vector",
                                 SUPPRESS_DEFAULTS),
    # the human hand: every id's next version
    "WristGym/Wrist-v2": ("wrist_gym.envs.registration:make_wrist", "wrist_gym.vector:make_wrist_vector",
                          HUMAN_DEFAULTS),
    "WristGym/TAWE-v2": ("wrist_gym.envs.registration:make_tawe", "wrist_gym.vector:make_tawe_vector",
                         HUMAN_DEFAULTS),
    "WristGym/WristSuppress-v1": ("wrist_gym.envs.registration:make_wrist", "wrist_gym.vector:make_wrist_vector",
                                  {"task": "suppress", **HUMAN_DEFAULTS}),
    "WristGym/TAWESuppress-v1": ("wrist_gym.envs.registration:make_tawe", "wrist_gym.vector:make_tawe_vector",
                                 {"task": "suppress", **HUMAN_DEFAULTS}),
}

#: the current version of every env: the ids the suites, cards, policies, studies and docs use (the older
#: versions stay registered unchanged, for their results)
CURRENT_IDS = ("WristGym/Wrist-v2", "WristGym/TAWE-v2", "WristGym/WristSuppress-v1", "WristGym/TAWESuppress-v1")


def _register_environments() -> None:
    """Gymnasium >= 1.0 has no plugin entry points: register on import (``gymnasium.register_envs(wrist_gym)``).

    ``max_episode_steps`` stays None in the registry: each entry point wraps its env in a ``TimeLimit`` of the
    env's own ``episode_seconds`` (see :mod:`wrist_gym.envs.registration`)."""
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, vector_entry_point, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            # gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point"): the batched wrist_gym.vector
            register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point, kwargs=dict(kwargs))


_register_environments()
