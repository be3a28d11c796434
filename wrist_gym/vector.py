"""A batched vector env for all wrist-gym ids: ``gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point")``.

One process, N sub-environments (each its own MjData, tremor, reference and task state), stepped together in
three phases per ``step()``:

1. **before the physics**, in the calling thread: the actions of all envs are checked and clipped as one array;
   each env's tremor and reference samples are looked up in its blocks (arrays over time, never evaluated
   per step) and its controls written into one (N, nu) array;
2. **the physics** of all envs on a thread pool (``threads``, default: the CPUs this process may use): each
   thread loops over its envs, copies the controls in, calls ``mj_step`` (which releases the GIL) and copies
   the positions, velocities, warnings and constraint residuals out. Nothing else runs meanwhile, so the GIL
   is only held for these copies (no thread's Python competes with another's physics). On ``TAWE-v0`` the
   thread also runs ``mj_fwdPosition`` before the step and copies the equality Jacobian, from which the input
   Jacobian J_u of all envs is one batched ``numpy.linalg.solve`` afterwards (the single env solves the same
   system per env);
3. **after the physics**, vectorised over the envs: state, divergence, reward, termination, observation and the
   info arrays, built once as arrays (no per-env dicts stacked afterwards); the only per-env Python left is the
   observation noise draw from each env's own generator.

This vectorised path covers the assist task with ideal devices and a tremor that does not react to the limb
(``Wrist-v0``, ``TAWE-v0`` and their randomised variants). Envs outside it (the suppress task's person model,
realistic sensors/actuators/cuffs, an oscillator tremor, ``render_mode="human"``) run the single env's own
``_begin_step``/``_finish_step`` per env around the same threaded physics phase; which path an env takes is
decided again after each of its resets.

The arithmetic of the vectorised path repeats the single env's operation by operation (the same IEEE double
operations in the same order; Python's ``x ** 2`` through ``operator.pow``, which is libm's ``pow`` and not
always ``x * x``), so the trajectories, rewards and infos are bitwise those of N single envs with the same seeds
(tested for all four ids, 1 and 2 threads, with autoresets).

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

import itertools
import operator
import os
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .envs import wrist_v0 as _wrist_v0
from .tasks import AssistTask

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any

    import numpy.typing as npt

    from wrist_gym.envs.wrist_v0 import WristEnv


def _default_threads():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:            # not on Linux
        return os.cpu_count() or 1


def _pow2(array):
    """``x ** 2`` elementwise exactly as Python floats do it (libm pow, which is not always x * x)."""
    return np.fromiter(map(operator.pow, array.ravel().tolist(), itertools.repeat(2)), float,
                       array.size).reshape(array.shape)


class WristVectorEnv(VectorEnv):
    """N wrist-gym envs of one class and kwargs, stepped as a batch (see the module docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, env_class: type[WristEnv] | str | None = None, threads: int | None = None,
                 envs: Sequence[gymnasium.Env] | None = None, **kwargs: Any) -> None:
        from .envs.wrist_v0 import WristEnv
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
        if threads is not None and not (isinstance(threads, (int, np.integer)) and threads >= 1):
            raise ValueError(f"threads must be a positive integer (or None: the usable CPUs), got {threads!r}")
        self.num_envs = len(envs)
        self._resetters = envs                       # what reset() calls (the envs, or their wrappers)
        self.envs = [e.unwrapped for e in envs]
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = first.render_mode
        self.metadata = dict(first.metadata, autoreset_mode=AutoresetMode.NEXT_STEP)
        self.threads = max(1, min(int(threads or _default_threads()), self.num_envs))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        n = self.num_envs
        self._autoreset = np.zeros(n, dtype=bool)
        self._observations = np.zeros((n,) + self.single_observation_space.shape)
        self._init_batch()

    @classmethod
    def from_envs(cls, envs: Sequence[gymnasium.Env], threads: int | None = None) -> WristVectorEnv:
        """A vector env over envs built elsewhere (of one id and kwargs; wrappers' ``reset`` is used)."""
        return cls(threads=threads, envs=envs)

    # --- the vectorised path: per-env constants and batch arrays ----------------------------------------
    def _init_batch(self):
        n, first = self.num_envs, self.envs[0]
        self._low, self._high = first.action_space.low.copy(), first.action_space.high.copy()
        wrist = first.wrist
        self._tawe = first.exo == "tawe"
        if self._tawe:
            self._motor_cols = list(wrist.loop.motors)
        else:
            self._motor_cols = [wrist._motor_fe, wrist._motor_rud]
        self._muscle_cols = [wrist._muscle_fe, wrist._muscle_rud]
        self._angle_terms = wrist._angle_terms
        nu, nq, nv = first._model.nu, first._model.nq, first._model.nv
        self._eq_rows = first._equality_rows
        # everything the vectorised arithmetic takes from env 0 must be the same in all envs
        def signature(env):
            w = env.wrist
            return (type(env), env.action_space.low.tobytes(), env.action_space.high.tobytes(), env.substeps,
                    env.control_dt, env.episode_steps, env.termination_margin, env._equality_rows,
                    repr(w._angle_terms), env._model.nu, env._model.nq, env._model.nv,
                    tuple(getattr(env.task, "_tracking_w", ())), tuple(getattr(env.task, "_effort_w", ())),
                    (w._square_tangent, w._n_equality_rows, w._independent_rows.tobytes()) if self._tawe else None)
        self._uniform = all(signature(env) == signature(first) for env in self.envs[1:])
        self._control = np.zeros((n, nu))
        self._positions = np.zeros((n, nq + nv))
        # Wrist.read_state's terms as (qpos/qvel column, coefficient) arrays over the 4 state entries, term by term
        counts = {len(terms) for terms in self._angle_terms}
        if len(counts) != 1:                 # (no joint variant has this; the per-env path would serve it)
            self._uniform, counts = False, {0}
        self._state_terms = [(np.array([terms[t][0] for terms in self._angle_terms]
                                       + [nq + terms[t][0] for terms in self._angle_terms]),
                              np.array([terms[t][1] for terms in self._angle_terms] * 2))
                             for t in range(counts.pop())]
        self._warn_numbers = np.zeros((n, len(first._warning_numbers)), dtype=np.int64)
        self._efc = np.zeros((n, self._eq_rows))
        self._state = np.zeros((n, 4))
        self._warnings = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._noise_std = np.zeros((n, 4))
        self._tremor = np.zeros((n, 2))
        self._reference = np.zeros((n, 4))            # ρ, ρ̇ at the step's end
        margin = first.termination_margin
        low, high = _wrist_v0.ROM_LOW.tolist(), _wrist_v0.ROM_HIGH.tolist()
        self._rom_low, self._rom_high = np.array(low), np.array(high)
        self._end_low = np.array([low[0] - margin, low[1] - margin])     # as the single env: float - float
        self._end_high = np.array([high[0] + margin, high[1] + margin])
        self._tracking_w = np.array(getattr(first.task, "_tracking_w", np.zeros(4)), float)
        self._effort_w = np.array(getattr(first.task, "_effort_w", np.zeros(2)), float)
        self._fast = np.zeros(n, dtype=bool)
        if self._tawe:
            self._eq_jacobian = np.zeros((n, wrist._n_equality_rows, nv))
            self._tawe_fast = wrist._square_tangent
            self._exo_dofs = wrist.loop.dofs[:2]                    # J1, J2 (as TaweLoop.input_jacobian)
        self._views = [(env._model, env._data, env._data.ctrl, env._data.qpos, env._data.qvel,
                        env._warning_numbers, env._efc_pos) for env in self.envs]

    def _eligible(self, env):
        """Whether env takes the vectorised path (until its next reset)."""
        return (self._uniform and type(env.task) is AssistTask and not env._device_models
                and not env._stateful_tremor and env.render_mode != "human"
                and (not self._tawe or self._tawe_fast))

    def _after_reset(self, i):
        """Copy env i's state into the batch arrays (after its reset)."""
        env = self.envs[i]
        self._state[i] = env._state
        self._warnings[i] = env._warnings
        self._steps[i] = env._step_index
        self._noise_std[i] = env.obs_noise
        self._control[i] = env._data.ctrl
        self._fast[i] = self._eligible(env)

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
        for i in np.flatnonzero(mask).tolist():
            self._observations[i], infos[i] = self._resetters[i].reset(seed=seeds[i], options=options or None)
            self._after_reset(i)
        self._autoreset[mask] = False
        return self._observations.copy(), _stack_infos(infos)

    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        return self._step(actions, None)

    def _step(self, actions, active, rows=False):
        """step() of the envs in the bool mask ``active`` (all if None); the others are left as they are (their
        observation row is their last one, reward 0, not ended, absent from the infos): the SB3 adapter holds
        an env that ended within an ``action_repeat`` this way. ``rows=True``: the infos as :class:`RowInfos`
        (per-env dicts on demand) instead of Gymnasium's arrays."""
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
        fast = np.flatnonzero(self._fast & stepping).tolist()
        slow = np.flatnonzero(~self._fast & stepping).tolist()
        envs = self.envs
        row_infos = {}                                # env index -> info dict (resets, per-env path)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        for i in np.flatnonzero(resetting).tolist():  # NEXT_STEP autoreset: this step is the reset
            self._observations[i], row_infos[i] = self._resetters[i].reset()
            self._after_reset(i)
        # 1. before the physics
        applied = np.minimum(np.maximum(actions, self._low), self._high)
        if fast:
            tremor, reference = [], []
            block_steps = _wrist_v0.BLOCK_STEPS
            for i in fast:
                env = envs[i]
                j = env._step_index - env._block_start
                if j + 1 >= env._block_length:            # samples k and k + 1 must be in the block
                    env._load_block(env._step_index, min(block_steps, 2 * env._block_length))
                    j = 0
                tremor.append(env._tremor_list[j])
                reference.append(env._rho_list[j + 1] + env._drho_list[j + 1])     # (ρ1, ρ2, ρ̇1, ρ̇2)
            sel = slice(None) if len(fast) == n else np.array(fast)     # rows of the vectorised envs
            self._tremor[sel], self._reference[sel] = tremor, reference
            control, (m0, m1), (t0, t1) = self._control, self._motor_cols, self._muscle_cols
            control[sel, m0], control[sel, m1] = applied[sel, 0], applied[sel, 1]
            control[sel, t0], control[sel, t1] = self._tremor[sel, 0], self._tremor[sel, 1]
        previous_slow = {i: envs[i]._begin_step(actions[i]) for i in slow}
        # 2. the physics
        jobs = [(i, True) for i in fast] + [(i, False) for i in slow]
        if self._pool is None or len(jobs) < 2 * self.threads:     # too few envs to pay for the hand-over
            self._physics(jobs)
        else:                           # the calling thread steps the first share, the pool the others
            bounds = np.linspace(0, len(jobs), self.threads + 1).round().astype(int).tolist()
            futures = [self._pool.submit(self._physics, jobs[a:b]) for a, b in zip(bounds[1:-1], bounds[2:])]
            try:
                self._physics(jobs[:bounds[1]])
            finally:
                for future in futures:
                    future.result()     # re-raises a thread's exception
        # 3. after the physics
        if fast:
            fast_info = self._finish_fast(fast, sel, applied, rewards, terminated, truncated)
        else:
            fast_info = None
        for i in slow:
            self._observations[i], rewards[i], terminated[i], truncated[i], row_infos[i] = \
                envs[i]._finish_step(previous_slow[i])
            self._state[i] = envs[i]._state
        self._autoreset = np.where(active, terminated | truncated, self._autoreset)
        if rows:
            infos = RowInfos(fast, fast_info, row_infos)
        else:
            infos = _merge_infos(n, sel if fast else None, fast_info, row_infos)
        return self._observations.copy(), rewards, terminated, truncated, infos

    def _physics(self, jobs):
        """Thread body: the physics of some envs (the GIL is held only for the copies)."""
        views, control = self._views, self._control
        positions_out, warn_out, efc_out = self._positions, self._warn_numbers, self._efc
        nq = positions_out.shape[1] - self.envs[0]._model.nv
        rows = self._eq_rows
        tawe = self._tawe
        if tawe:
            jac_out = self._eq_jacobian.reshape(self.num_envs, -1)      # a view: rows of the flat Jacobians
            jac_size = jac_out.shape[1]
        substeps = self.envs[0].substeps
        step, fwd_position = mujoco.mj_step, mujoco.mj_fwdPosition
        for i, fast in jobs:
            model, data, ctrl, qpos, qvel, warnings, efc_pos = views[i]
            if fast:
                ctrl[:] = control[i]
                if tawe:                           # the equality Jacobian at the state the torque is applied in
                    fwd_position(model, data)
                    jac_out[i] = data.efc_J[:jac_size]
                step(model, data, nstep=substeps)
                out = positions_out[i]
                out[:nq] = qpos
                out[nq:] = qvel
                warn_out[i] = warnings
                if rows:
                    efc_out[i] = efc_pos[:rows]
            else:
                step(model, data, nstep=substeps)

    def _finish_fast(self, fast, sel, applied, rewards, terminated, truncated):
        """State, divergence, reward, end, observation and info of the vectorised envs (as the single env)."""
        first = self.envs[0]
        positions = self._positions[sel]                       # (qpos, qvel) of each env
        state = 0.0                                            # Wrist.read_state: sum(c * qpos[i]), from 0
        for index, coefficient in self._state_terms:
            state = state + coefficient * positions[:, index]
        bad_warnings = _wrist_v0._BAD_WARNINGS
        count = self._warn_numbers[sel][:, bad_warnings].sum(axis=1)
        unstable = count != self._warnings[sel]
        self._warnings[sel] = count
        unstable |= ~np.isfinite(state.sum(axis=1))
        if self._eq_rows:
            unstable |= np.abs(self._efc[sel]).max(axis=1) > _wrist_v0.CONSTRAINT_DIVERGENCE
        if unstable.any():                                    # the last finite state, never the reset one
            state[unstable] = self._state[sel][unstable]
        self._state[sel] = state
        steps = self._steps[sel] + 1
        self._steps[sel] = steps
        reference = self._reference[sel]
        rho, drho, u = reference[:, :2].copy(), reference[:, 2:].copy(), applied[sel]    # (info keeps them)
        # AssistTask.reward, term by term in its order: w_i (e_i ** 2) summed left to right, r_i u_i u_i
        e = _pow2(state - reference) * self._tracking_w
        tracking = -(e[:, 0] + e[:, 1] + e[:, 2] + e[:, 3])
        uu = self._effort_w * u * u
        effort = -(uu[:, 0] + uu[:, 1])
        rewards[sel] = tracking + effort
        q = state[:, :2]
        inside = ((self._end_low <= q) & (q <= self._end_high)).all(axis=1)
        terminated[sel] = ~unstable & ~inside
        truncated[sel] = unstable | (steps >= first.episode_steps)
        observations = np.empty((len(fast), 8))
        observations[:, :4] = state
        noise = self._noise_std[sel]
        noisy = noise.any(axis=1)
        if noisy.any():
            draws = np.zeros((len(fast), 4))
            for row in np.flatnonzero(noisy).tolist():
                draws[row] = self.envs[fast[row]].np_random.standard_normal(4)
            observations[noisy, :4] += noise[noisy] * draws[noisy]
        observations[:, 4:] = reference
        self._observations[sel] = observations
        violation = ~(((self._rom_low <= q) & (q <= self._rom_high)).all(axis=1)
                      & (np.abs(state[:, 2:]) <= _wrist_v0.VELOCITY_LIMIT).all(axis=1))
        # keep the sub-envs' own state current (their methods and a later per-env path read it)
        for row, i in enumerate(fast):          # (a reset's info shows the last torques: keep them too)
            env = self.envs[i]
            env._step_index = int(steps[row])
            env._state[:] = state[row]
            env._applied[:] = env._delivered[:] = u[row]
            env.wrist._kinematics_current = False
        info = {"reward_tracking": tracking, "reward_effort": effort, "tremor_torque": self._tremor[sel].copy(),
                "reference": rho, "reference_velocity": drho, "applied_torque": u, "delivered_torque": u.copy()}
        if self._tawe:
            torque = self._wrist_torque_equivalent(fast, sel, u)
            info["device_torque"] = torque
        else:
            info["device_torque"] = u.copy()
        info.update({"angles": state[:, :2].copy(), "velocities": state[:, 2:].copy(), "limit_violation": violation,
                     "unstable": unstable, "time": steps * first.control_dt})
        if self._tawe:
            info["wrist_torque_equivalent"] = torque.copy()
        return info

    def _wrist_torque_equivalent(self, fast, sel, u):
        """J_uᵀ u with J_u from Wrist.input_jacobian's system, solved for all envs at once."""
        wrist = self.envs[0].wrist
        jacobian = self._eq_jacobian[sel]
        systems = np.concatenate([jacobian[:, wrist._independent_rows],
                                  np.broadcast_to(wrist.angle_map, (len(fast),) + wrist.angle_map.shape)], axis=1)
        try:
            tangents = np.linalg.solve(systems, wrist._tangent_rhs)
        except np.linalg.LinAlgError:                # a singular system: Wrist.tangent_map's fallback per env
            tangents = np.empty((len(fast),) + wrist._tangent_rhs.shape)
            for row in range(len(fast)):
                try:
                    tangents[row] = np.linalg.solve(systems[row], wrist._tangent_rhs)
                except np.linalg.LinAlgError:
                    system = np.concatenate([jacobian[row], wrist.angle_map])
                    rhs = np.concatenate([np.zeros((jacobian.shape[1], 2)), np.eye(2)])
                    tangents[row] = np.linalg.lstsq(system, rhs, rcond=None)[0]
        input_jacobians = tangents[:, self._exo_dofs]
        # J_uᵀ u as the single env's ``jacobian.T @ applied``: one stacked matmul runs the same product per env
        # (the same bits, tested; an elementwise a*b + c*d would not be: BLAS fuses the multiply-adds)
        torque = np.matmul(np.swapaxes(input_jacobians, 1, 2), u[:, :, None])[:, :, 0]
        for row, i in enumerate(fast):
            self.envs[i]._input_jacobian = input_jacobians[row]
        return torque

    def render(self) -> tuple[Any, ...]:
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self._resetters:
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


class RowInfos:
    """One step's infos by env: ``row(i)`` is env i's info dict (as the single env's), or None if it has none."""

    def __init__(self, fast: list[int], fast_info: dict[str, np.ndarray] | None,
                 row_infos: dict[int, dict[str, Any]]) -> None:
        self._position = {i: p for p, i in enumerate(fast)}
        self._fast_info, self._row_infos = fast_info, row_infos

    def row(self, i: int, keys: Sequence[str] | None = None) -> dict[str, Any] | None:
        info = self._row_infos.get(i)
        if info is not None:
            return dict(info) if keys is None else {k: info[k] for k in keys if k in info}
        if i not in self._position:
            return None
        p, arrays = self._position[i], self._fast_info
        return {k: arrays[k][p] for k in (arrays if keys is None else keys) if k in arrays}


def _empty_like_value(n, sample):
    if isinstance(sample, np.ndarray):
        return np.zeros((n,) + sample.shape, dtype=sample.dtype)
    if isinstance(sample, (bool, np.bool_)):
        return np.zeros(n, dtype=bool)
    if isinstance(sample, (int, float, np.number)):
        return np.zeros(n, dtype=float if isinstance(sample, (float, np.floating)) else int)
    return np.empty(n, dtype=object)


def _merge_infos(n, sel, fast_info, row_infos):
    """The vectorised envs' info arrays (rows ``sel``) and per-env info dicts in Gymnasium's vector layout."""
    if fast_info is None:
        return _stack_infos([row_infos.get(i) for i in range(n)])
    out = {}
    if isinstance(sel, slice):                      # every env on the vectorised path: its arrays as they are
        mask = np.ones(n, dtype=bool)
        for key, values in fast_info.items():
            out[key], out["_" + key] = values, mask.copy()
        return out
    fast = sel
    for key, values in fast_info.items():
        array = _empty_like_value(n, values[0])
        array[fast] = values
        mask = np.zeros(n, dtype=bool)
        mask[fast] = True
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
    """Vector entry point of WristGym/Wrist-v0 and WristSuppress-v0."""
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.wrist_v0:WristEnv", **kwargs)


def make_tawe_vector(num_envs: int = 1, **kwargs: Any) -> WristVectorEnv:
    """Vector entry point of WristGym/TAWE-v0 and TAWESuppress-v0."""
    return WristVectorEnv(num_envs, env_class="wrist_gym.envs.tawe_v0:TaweEnv", **kwargs)
