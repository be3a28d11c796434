"""A batched vector env for all wrist-gym ids: ``gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point")``.

One process, N sub-environments (each its own MjData, tremor, reference and task state), stepped together:
the Python before and after the physics runs per environment, the physics of all environments runs on a
thread pool (``threads``, default: the CPUs this process may use) with MuJoCo's ``mj_step`` releasing the
GIL, so one thread's physics overlaps the other's Python. There are no Gymnasium wrappers per env and no
per-env dispatch through ``SyncVectorEnv``.

Why not ``mujoco.rollout``: it restarts every rollout from a state without the constraint solver's warm start
(``qacc_warmstart`` is not in its output state), so a control step through it is not the single env's
``mj_step`` (measured: differences of the solver tolerance, far above 1e-12). Keeping each environment's own
MjData keeps the trajectories bitwise equal to N single envs with the same seeds (tested), which is the
contract here.

Semantics follow ``SyncVectorEnv``: ``reset(seed=s)`` seeds env i with s + i (or a list); autoreset mode
``NEXT_STEP`` (the step after an env ended returns its reset observation, reward 0, not terminated or
truncated); ``options={"reset_mask": mask}`` resets some; infos are dicts of arrays with ``_key`` masks.
Tremor and reference are evaluated per env in blocks (arrays over time), never per step.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

if TYPE_CHECKING:
    from typing import Any

    import numpy.typing as npt

    from wrist_gym.envs.wrist_v0 import WristEnv


def _default_threads():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:            # not on Linux
        return os.cpu_count() or 1


class WristVectorEnv(VectorEnv):
    """N wrist-gym envs of one class and kwargs, stepped as a batch (see the module docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, env_class: type[WristEnv] | str | None = None, threads: int | None = None,
                 **kwargs: Any) -> None:
        from .envs.wrist_v0 import WristEnv
        env_class = WristEnv if env_class is None else env_class
        if isinstance(env_class, str):
            env_class = gymnasium.envs.registration.load_env_creator(env_class)
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        kwargs.pop("max_episode_steps", None)
        self.num_envs = int(num_envs)
        self.envs = [env_class(**kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = first.render_mode
        self.metadata = dict(first.metadata, autoreset_mode=AutoresetMode.NEXT_STEP)
        self.threads = max(1, min(int(threads or _default_threads()), self.num_envs))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        bounds = np.linspace(0, self.num_envs, self.threads + 1).round().astype(int)
        self._chunks = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._observations = np.zeros((self.num_envs,) + self.single_observation_space.shape)
        self._results = [None] * self.num_envs

    # --- Gymnasium VectorEnv API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have num_envs={self.num_envs} entries, got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) "
                                 f"with at least one True, got {mask!r}")
        infos = [None] * self.num_envs
        for i in np.flatnonzero(mask):
            self._observations[i], infos[i] = self.envs[i].reset(seed=seeds[i], options=options or None)
        self._autoreset[mask] = False
        return self._observations.copy(), _stack_infos(infos)

    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = np.asarray(actions, dtype=float)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {actions.shape}")
        if self._pool is None:
            self._step_chunk(range(self.num_envs), actions)
        else:
            for future in [self._pool.submit(self._step_chunk, chunk, actions) for chunk in self._chunks]:
                future.result()                          # re-raises a sub-env's exception (e.g. a NaN action)
        rewards = np.empty(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos = [None] * self.num_envs
        for i, (obs, reward, term, trunc, info) in enumerate(self._results):
            self._observations[i] = obs
            rewards[i], terminated[i], truncated[i], infos[i] = reward, term, trunc, info
        self._autoreset = terminated | truncated
        return self._observations.copy(), rewards, terminated, truncated, _stack_infos(infos)

    def _step_chunk(self, indices, actions):
        results, autoreset = self._results, self._autoreset
        for i in indices:
            env = self.envs[i]
            if autoreset[i]:                              # NEXT_STEP autoreset: this step is the reset
                obs, info = env.reset()
                results[i] = (obs, 0.0, False, False, info)
                continue
            previous = env._begin_step(actions[i])
            mujoco.mj_step(env._model, env._data, nstep=env.substeps)   # releases the GIL
            results[i] = env._finish_step(previous)

    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        results = []
        for env in self.envs:
            attribute = getattr(env, name)
            results.append(attribute(*args, **kwargs) if callable(attribute) else attribute)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values: Any) -> None:
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        return self.get_attr("np_random_seed")

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        return self.get_attr("np_random")


def _stack_infos(infos):
    """Gymnasium's vector info layout: {key: array over envs, "_key": which envs have it}."""
    n = len(infos)
    out = {}
    present = [i for i, info in enumerate(infos) if info is not None]
    keys = []
    for i in present:
        for key in infos[i]:
            if key not in out:
                keys.append(key)
                out[key] = None
    for key in keys:
        mask = np.zeros(n, dtype=bool)
        values = [None] * n
        for i in present:
            if key in infos[i]:
                mask[i] = True
                values[i] = infos[i][key]
        sample = values[int(np.flatnonzero(mask)[0])]
        if isinstance(sample, np.ndarray):
            array = np.zeros((n,) + sample.shape, dtype=sample.dtype)
        elif isinstance(sample, (bool, np.bool_)):
            array = np.zeros(n, dtype=bool)
        elif isinstance(sample, (int, float, np.number)):
            array = np.zeros(n, dtype=float if isinstance(sample, (float, np.floating)) else int)
        else:
            array = np.empty(n, dtype=object)
        for i in np.flatnonzero(mask):
            array[i] = values[i]
        out[key] = array
        out["_" + key] = mask
    return out


def make_wrist_vector(num_envs: int = 1, **kwargs: Any) -> WristVectorEnv:
    """Vector entry point of WristGym/Wrist-v0 and WristSuppress-v0."""
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.wrist_v0:WristEnv", **kwargs)


def make_tawe_vector(num_envs: int = 1, **kwargs: Any) -> WristVectorEnv:
    """Vector entry point of WristGym/TAWE-v0 and TAWESuppress-v0."""
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.tawe_v0:TaweEnv", **kwargs)
