"""A batched vector env for all wrist-gym ids: ``gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point")``.

N sub-environments in one process, each its own physics (:class:`wrist_gym.physics.WristPhysics`: MjData,
tremor, reference, devices) and task, stepped together by a :class:`wrist_gym.physics.PhysicsBatch` and the
tasks' batched methods (:meth:`wrist_gym.tasks.AssistTask.batched`). This module has no reward, observation,
termination or info code of its own: per ``step()`` it checks the actions (the action rule), then

1. ``batch.before_step``: the commands clipped to the box as one array, each env's tremor and reference
   samples looked up in its blocks, the controls of all envs in one (N, nu) array; envs that all have the same
   device models (the realistic sensors, actuator and cuff) step them as one
   :class:`wrist_gym.devices.DeviceBatch` (each env's sensor draws from its own generator; on the TAWE, J_u of
   all envs from one threaded ``mj_fwdPosition`` pass and one solve, the cuff on J_uᵀ u and the motors' J_u⁻ᵀ τ
   stacked, each encoder's forward kinematics its own); envs with a tremor that reacts to the limb, or with
   device models unlike the others', take their physics' own ``before_step``; the tasks' muscle torques;
2. ``batch.advance``: the physics of all envs on a thread pool (``threads``, default: the CPUs this process may
   use), each thread looping over its envs (``mj_step`` releases the GIL); then state, divergence and, on the
   TAWE, the input Jacobians J_u of all envs in one batched solve;
3. the tasks' batched reward, termination, observation and info, and the physics' info, as arrays.

The batched methods repeat the single env's operations in the same order, so the trajectories, rewards and
infos are bitwise those of N single envs with the same seeds (tested for every id, 1 and 2 threads, with
autoresets).

Why not ``mujoco.rollout``: its output state has no constraint-solver warm start (``qacc_warmstart``; it takes
an ``initial_warmstart`` but returns none), so a control step through it is not the single env's ``mj_step``
(with the Newton solver the warm start changes the result at the solver's tolerance, far above 1e-12), and the
per-env Python around the physics would remain. ``mujoco.batch`` does not exist in mujoco 4.0.1. Keeping each
environment's own MjData keeps the trajectories bitwise equal to N single envs, which is the contract here.

Semantics follow ``SyncVectorEnv``: ``reset(seed=s)`` seeds env i with s + i (or a list); autoreset mode
``NEXT_STEP`` (the step after an env ended returns its reset observation, reward 0, not terminated or
truncated); ``options={"reset_mask": mask}`` resets some; infos are dicts of arrays with ``_key`` masks.
``WristVectorEnv.from_envs(envs)`` steps envs built elsewhere (e.g. wrapped in
:class:`wrist_gym.randomization.Randomized`: resets go through the wrappers, steps to the unwrapped envs).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .envs.wrist import WristEnv
from .physics import PhysicsBatch

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any

    import numpy.typing as npt


class WristVectorEnv(VectorEnv):
    """N wrist-gym envs of one class and kwargs, stepped as a batch (see the module docstring). ``physics`` is
    their :class:`wrist_gym.physics.PhysicsBatch`, ``tasks`` their tasks' batched form.

    :param num_envs: how many envs to build (ignored with ``envs``).
    :param env_class: the env class, or its ``"module:Class"`` entry point (None: :class:`wrist_gym.envs.WristEnv`).
    :param threads: the threads that step the physics (None: the CPUs this process may use).
    :param envs: envs built elsewhere, possibly wrapped, to step instead of building ``num_envs`` (see
        :meth:`from_envs`).
    :param kwargs: the env's keyword arguments, the same for every env (``max_episode_steps`` is dropped: the env's
        own ``episode_seconds`` ends its episodes).
    :raises ValueError: for a ``num_envs`` that is not a positive integer, ``envs`` that are empty, not wrist-gym
        envs or of different tasks, physics that cannot be batched, or a bad ``threads``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, env_class: type[WristEnv] | str | None = None, threads: int | None = None,
                 envs: Sequence[gymnasium.Env] | None = None, **kwargs: Any) -> None:
        if envs is None:
            env_class = WristEnv if env_class is None else env_class
            if isinstance(env_class, str):
                env_class = gymnasium.envs.registration.load_env_creator(env_class)
            if not (isinstance(num_envs, (int, np.integer)) and not isinstance(num_envs, bool) and num_envs >= 1):
                raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
            kwargs.pop("max_episode_steps", None)
            envs = [env_class(**kwargs) for _ in range(int(num_envs))]
        else:
            envs = list(envs)
            if not envs or not all(isinstance(e.unwrapped, WristEnv) for e in envs):
                raise ValueError("envs must be a non-empty list of wrist-gym envs (WristEnv, possibly wrapped)")
        self.num_envs = len(envs)
        self._resetters = envs                       # what reset() calls (the envs, or their wrappers)
        self.envs = [e.unwrapped for e in envs]
        first = self.envs[0]
        if len({type(env.task) for env in self.envs}) != 1:
            raise ValueError("envs must share one task (assist or suppress)")
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = first.render_mode
        self.metadata = dict(first.metadata, autoreset_mode=AutoresetMode.NEXT_STEP)
        self.physics = PhysicsBatch([env.physics for env in self.envs], threads=threads)
        self.tasks = type(first.task).batched([env.task for env in self.envs])
        self.threads = self.physics.threads
        n = self.num_envs
        self._autoreset = np.zeros(n, dtype=bool)
        self._observations = np.zeros((n,) + self.single_observation_space.shape)
        envs_ = self.envs
        self._rng = lambda i: envs_[i].np_random          # env i's generator (its observation noise)

    @classmethod
    def from_envs(cls, envs: Sequence[gymnasium.Env], threads: int | None = None) -> WristVectorEnv:
        """A vector env over envs built elsewhere (of one id and kwargs; wrappers' ``reset`` is used).

        :param envs: the envs, possibly wrapped (e.g. in :class:`wrist_gym.randomization.Randomized`).
        :param threads: the threads that step the physics (None: the CPUs this process may use).
        :returns: the vector env.
        :raises ValueError: as the constructor.
        """
        return cls(threads=threads, envs=envs)

    def _reset_env(self, i, **kwargs):
        self.tasks.store(i)                          # the env's own reset reads its task's state
        self._observations[i], info = self._resetters[i].reset(**kwargs)
        self.physics.refresh(i)
        self.tasks.refresh(i)
        return info

    # --- Gymnasium VectorEnv API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the envs (as ``SyncVectorEnv``): env i is seeded with ``seed + i``, or ``seed[i]`` from a list.

        :param seed: an int, a list of ``num_envs`` seeds, or None (unseeded).
        :param options: the envs' reset options (the same for all), and ``"reset_mask"``: a bool array of
            ``num_envs`` naming the envs to reset (default: all).
        :returns: the (num_envs, ...) observations and the infos, dicts of arrays with ``_key`` masks.
        :raises ValueError: for a seed list of the wrong length, a bad ``reset_mask``, or a bad reset option.
        """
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
        for i in np.flatnonzero(mask).tolist():
            infos[i] = self._reset_env(i, seed=seeds[i], options=options or None)
        self._autoreset[mask] = False
        return self._observations.copy(), _stack_infos(infos)

    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control step of every env (an env that ended on the previous step is reset instead: ``NEXT_STEP``).

        :param actions: the (num_envs, 2) torques, N·m (clipped to the action box).
        :returns: observations, rewards, terminated, truncated (arrays over the envs) and the infos.
        :raises ValueError: for actions of the wrong shape or a non-finite action of an env that steps.
        """
        return self.step_masked(actions, None)

    def step_masked(self, actions: npt.ArrayLike, active: npt.ArrayLike | None, rows: bool = False
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any] | RowInfos]:
        """step() of the envs in the bool mask ``active`` (all if None); the others are left as they are (their
        observation row is their last one, reward 0, not ended, absent from the infos): the SB3 adapter holds
        an env that ended within an ``action_repeat`` this way. ``rows=True``: the infos as :class:`RowInfos`
        (per-env dicts on demand) instead of Gymnasium's arrays.

        :param actions: the (num_envs, 2) torques, N·m (those of the inactive envs are ignored).
        :param active: a bool mask over the envs (None: all).
        :param rows: return the infos as :class:`RowInfos` rather than Gymnasium's dict of arrays.
        :returns: observations, rewards, terminated, truncated (arrays over all the envs) and the infos.
        :raises ValueError: for actions of the wrong shape or a non-finite action of an env that steps.
        """
        actions = np.asarray(actions, dtype=float)
        n = self.num_envs
        if actions.shape != (n, 2):
            raise ValueError(f"actions must have shape ({n}, 2), got {actions.shape}")
        if active is None:
            active = np.ones(n, dtype=bool)
        resetting = self._autoreset & active
        stepping = ~self._autoreset & active
        finite = np.isfinite(actions).all(axis=1)
        if not finite[stepping].all():
            bad = int(np.flatnonzero(stepping & ~finite)[0])
            raise ValueError(f"action must be finite (FE, RUD torques in N·m; NaN and ±inf are refused), got "
                             f"{actions[bad]} for env {bad}")
        row_infos = {}                                # env index -> info dict (resets)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        for i in np.flatnonzero(resetting).tolist():  # NEXT_STEP autoreset: this step is the reset
            row_infos[i] = self._reset_env(i)
        stepped = np.flatnonzero(stepping).tolist()
        physics, tasks = self.physics, self.tasks
        physics.before_step(actions, stepped)
        if stepped:
            physics.apply_muscle_torque(tasks.muscle_torque(physics))
            physics.advance()
            sel = physics.sel
            rewards[sel], terms = tasks.reward(physics)
            terminated[sel] = tasks.terminated(physics)
            truncated[sel] = physics.truncated()
            self._observations[sel] = tasks.observe(physics, self._rng)
            step_info = {**terms, **tasks.info(physics), **physics.info()}
            if self.render_mode == "human":
                for i in stepped:
                    self.envs[i].render()
        else:
            sel, step_info = None, None
        self._autoreset = np.where(active, terminated | truncated, self._autoreset)
        if rows:
            infos = RowInfos(stepped, step_info, row_infos)
        else:
            infos = _merge_infos(n, sel, step_info, row_infos)
        return self._observations.copy(), rewards, terminated, truncated, infos

    def render(self) -> tuple[Any, ...]:
        """Each env's :meth:`wrist_gym.envs.WristEnv.render`.

        :returns: the envs' frames (None for an env without a render mode).
        """
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the envs (their wrappers where given) and the batch's thread pool.

        :param kwargs: ignored (``VectorEnv.close`` passes its own).
        """
        for env in self._resetters:
            env.close()
        self.physics.close()

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method ``name`` of every (unwrapped) env, or read it where it is not callable.

        :param name: the attribute's name.
        :param args: the call's arguments.
        :param kwargs: the call's keyword arguments.
        :returns: the results, one per env.
        """
        results = []
        for env in self.envs:
            attribute = getattr(env, name)
            results.append(attribute(*args, **kwargs) if callable(attribute) else attribute)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of every (unwrapped) env.

        :param name: the attribute's name.
        :returns: the values, one per env.
        """
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values: Any) -> None:
        """Set attribute ``name`` of every (unwrapped) env.

        :param name: the attribute's name.
        :param values: one value per env (a list or tuple), or one value for all.
        :raises ValueError: for a list or tuple whose length is not ``num_envs``.
        """
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        for env, value in zip(self.envs, values, strict=True):
            setattr(env, name, value)

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        """The envs' ``np_random_seed``, one per env."""
        return self.get_attr("np_random_seed")

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The envs' generators, one per env."""
        return self.get_attr("np_random")


class RowInfos:
    """One step's infos by env: ``row(i)`` is env i's info dict (as the single env's), or None if it has none.

    Built by :meth:`WristVectorEnv.step_masked` with ``rows=True``: the per-env dicts are cut from the step's
    arrays only when asked for.

    :param stepped: the indices of the envs stepped, in the order of the rows of ``step_info``.
    :param step_info: the stepped envs' infos as arrays with a leading axis over ``stepped`` (None: none stepped).
    :param row_infos: the info dicts of the envs reset in this step, by env index.
    """

    def __init__(self, stepped: list[int], step_info: dict[str, np.ndarray] | None,
                 row_infos: dict[int, dict[str, Any]]) -> None:
        self._position = {i: p for p, i in enumerate(stepped)}
        self._step_info, self._row_infos = step_info, row_infos

    def row(self, i: int, keys: Sequence[str] | None = None) -> dict[str, Any] | None:
        """Env i's info of this step.

        :param i: the env's index.
        :param keys: the keys wanted (None: all; a key the info lacks is left out).
        :returns: the info dict, or None for an env neither stepped nor reset.
        """
        info = self._row_infos.get(i)
        if info is not None:
            return dict(info) if keys is None else {k: info[k] for k in keys if k in info}
        if i not in self._position:
            return None
        p, arrays = self._position[i], self._step_info
        return {k: arrays[k][p] for k in (arrays if keys is None else keys) if k in arrays}


def _empty_like_value(n, sample):
    if isinstance(sample, np.ndarray):
        return np.zeros((n,) + sample.shape, dtype=sample.dtype)
    if isinstance(sample, (bool, np.bool_)):
        return np.zeros(n, dtype=bool)
    if isinstance(sample, (int, float, np.number)):
        return np.zeros(n, dtype=float if isinstance(sample, (float, np.floating)) else int)
    return np.empty(n, dtype=object)


def _merge_infos(n, sel, step_info, row_infos):
    """The stepped envs' info arrays (rows ``sel``) and per-env info dicts in Gymnasium's vector layout."""
    if step_info is None:
        return _stack_infos([row_infos.get(i) for i in range(n)])
    out = {}
    if isinstance(sel, slice):                      # every env stepped: its arrays as they are
        mask = np.ones(n, dtype=bool)
        for key, values in step_info.items():
            out[key], out["_" + key] = values, mask.copy()
        return out
    for key, values in step_info.items():
        array = _empty_like_value(n, values[0])
        array[sel] = values
        mask = np.zeros(n, dtype=bool)
        mask[sel] = True
        out[key], out["_" + key] = array, mask
    for i, info in row_infos.items():
        for key, value in info.items():
            if key not in out:
                out[key], out["_" + key] = _empty_like_value(n, value), np.zeros(n, dtype=bool)
            out[key][i] = value
            out["_" + key][i] = True
    return out


def _stack_infos(infos):
    """Gymnasium's vector info layout: {key: array over envs, "_key": which envs have it}."""
    n = len(infos)
    out = {}
    present = [i for i, info in enumerate(infos) if info is not None]
    if len(present) == n and n and all(info.keys() == infos[0].keys() for info in infos):
        for key, sample in infos[0].items():               # every env has every key: one array per key
            values = [info[key] for info in infos]
            if isinstance(sample, np.ndarray):
                array = np.stack(values).astype(sample.dtype, copy=False)
            else:
                array = _empty_like_value(n, sample)
                array[:] = values
            out[key], out["_" + key] = array, np.ones(n, dtype=bool)
        return out
    for i in present:
        for key, value in infos[i].items():
            if key not in out:
                out[key], out["_" + key] = _empty_like_value(n, value), np.zeros(n, dtype=bool)
            out[key][i] = value
            out["_" + key][i] = True
    return out


def make_wrist_vector(num_envs: int = 1, **kwargs: Any) -> WristVectorEnv:
    """Vector entry point of WristGym/Wrist-v0, Wrist-v1 and WristSuppress-v0.

    :param num_envs: how many envs.
    :param kwargs: the env's keyword arguments (those of the registered id, then ``make_vec``'s).
    :returns: the vector env of :class:`wrist_gym.envs.WristEnv`.
    :raises ValueError: as :class:`WristVectorEnv`.
    """
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.wrist:WristEnv", **kwargs)


def make_tawe_vector(num_envs: int = 1, **kwargs: Any) -> WristVectorEnv:
    """Vector entry point of WristGym/TAWE-v0, TAWE-v1 and TAWESuppress-v0.

    :param num_envs: how many envs.
    :param kwargs: the env's keyword arguments (those of the registered id, then ``make_vec``'s).
    :returns: the vector env of :class:`wrist_gym.envs.TaweEnv`.
    :raises ValueError: as :class:`WristVectorEnv`.
    """
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.tawe:TaweEnv", **kwargs)
