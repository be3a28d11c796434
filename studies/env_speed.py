"""Env steps/s of every current id as ratios measured in one run, and the docs' performance page.

    python -m studies.env_speed [--steps 5000] [--repeats 3] [--vector-envs 1 2 8 64] [--threads 2]
                                [--vector-ids ...] [--skip-single] [--clock cpu]
    python -m studies.env_speed --docs docs/performance.md [--steps 2000] [--repeats 3] [--clock cpu]
                                [--controller-seconds 10] [--no-learners]

Without ``--docs``:

1. every current id's ``gymnasium.make`` rate (zero action) against Gymnasium's own MuJoCo envs
   ``InvertedDoublePendulum-v5`` and ``Reacher-v5`` and against the id's physics bound (its own episode's physics
   replayed in C by ``mujoco.rollout``, :func:`trajectory_loop`), interleaved in rounds, best of ``--repeats``;
2. the batched vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
   :mod:`wrist_gym.vector`) against ``SyncVectorEnv`` of the same env at each ``--vector-envs`` count:
   total env steps/s and their ratio, as a table over ``--vector-ids`` (default: all four ids); the
   vector env and ``SyncVectorEnv`` alternate in each repeat. Before it, raw ``mj_step`` cycling over 64 envs
   on one thread and on ``--threads``: their ratio says whether the cores were free (~2 on a quiet 2-core
   machine, ~1 when other jobs hold the second core, and then no thread pool can help).

``--docs PAGE`` writes the performance page from one run: the table of 1. (with the most ÷ IDP-v5 each id's physics
allows), where one step's time goes, the vector env at 64 envs beside its own threaded physics alone (the ratio's
ceiling), the realistic device, the physics options (each id's episode replayed on other integrators and time steps:
their speed and their error, :func:`physics_options`), the ids at ``sim_dt=0.002``, every controller's compute time
(:mod:`studies.controller_timing`) and the learners' rates (:mod:`studies.learner_speed`, the ``rl`` extra;
``--no-learners`` leaves them out).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import time
from typing import TYPE_CHECKING

import gymnasium
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

import wrist_gym  # noqa: F401  (registers the environments)
from wrist_gym.physics import _default_threads
from studies import controller_timing, learner_speed

if TYPE_CHECKING:
    from collections.abc import Sequence
    from typing import Any


#: the one-env rates' clock: ``time.perf_counter`` (wall), or ``time.thread_time`` (``--clock cpu``: the thread's
#: CPU time, which leaves out the time the OS gave to other processes on a shared machine); the vector env's
#: rates are always wall-clock (its threads run in parallel)
CLOCK = time.perf_counter


def _best_rate(loop, steps, repeats):
    best = 0.0
    for _ in range(repeats):
        start = CLOCK()
        loop(steps)
        best = max(best, steps / (CLOCK() - start))
    return best


def _rounds(loops: dict[str, Any], steps: int, repeats: int) -> dict[str, float]:
    """The best rate of each loop over ``repeats`` rounds that run every loop once in turn, so that a change of
    machine load within the run hits every rate alike.

    :param loops: name -> ``loop(n)``.
    :param steps: steps per measurement.
    :param repeats: the rounds.
    :returns: name -> the best steps/s.
    """
    best = dict.fromkeys(loops, 0.0)
    for _ in range(repeats):
        for name, loop in loops.items():
            best[name] = max(best[name], _best_rate(loop, steps, 1))
    return best


def _zero_action_loop(env: gymnasium.Env):
    """``loop(n)``: n zero-action steps of ``env`` from a seeded reset, resetting when an episode ends."""
    action = np.zeros(env.action_space.shape)

    def loop(n):
        env.reset(seed=0)
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return loop


def vector_rates(env_id: str, num_envs: int, steps: int, repeats: int, threads: int | None = None,
                 **kwargs: Any) -> dict[str, float]:
    """Total env steps/s of the batched vector env and of SyncVectorEnv, same env, kwargs and zero actions, and
    (``physics``) the batched vector env's own threaded physics alone: its ``PhysicsBatch`` stepping MuJoCo for
    every env on its threads with no Python around (``mj_step``, on the TAWE also J_u's ``mj_fwdPosition``), the
    most the vector env could run at (best of ``repeats``; the three alternate, so that a change of machine load
    hits them alike)."""
    kwargs = dict(kwargs, episode_seconds=2.0)
    vecs = {"vector": gymnasium.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point", threads=threads,
                                         **kwargs),
            "sync": gymnasium.make_vec(env_id, num_envs, vectorization_mode="sync", **kwargs),
            "physics": gymnasium.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point",
                                          threads=threads, **kwargs)}
    actions = np.zeros((num_envs, 2))
    n = max(20, steps // num_envs)
    rates = {name: 0.0 for name in vecs}
    for vec in vecs.values():
        vec.reset(seed=0)
        for _ in range(5):                       # warm up (first blocks, thread pool)
            vec.step(actions)
    batch, rows = vecs["physics"].unwrapped.physics, list(range(num_envs))

    def physics_step(actions):                   # the batch's threaded physics body (a study's look inside)
        batch._run_threaded(batch._physics, rows)
    steppers = {"vector": vecs["vector"].step, "sync": vecs["sync"].step, "physics": physics_step}
    for _ in range(repeats):
        for name, step in steppers.items():
            start = time.perf_counter()
            for _ in range(n):
                step(actions)
            rates[name] = max(rates[name], num_envs * n / (time.perf_counter() - start))
    for vec in vecs.values():
        vec.close()
    return rates


#: the current version of every id
CURRENT_IDS = wrist_gym.CURRENT_IDS
VECTOR_IDS = CURRENT_IDS
#: the realistic device of the suppress suite and of the training configs, and the ids the page measures it on
REALISTIC = {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"}
REALISTIC_IDS = ("WristGym/WristSuppress-v1", "WristGym/TAWESuppress-v1")
#: the env option of one physics step per control step (RK4 at the 2 ms control period; the default is two of 1 ms)
ONE_STEP = {"sim_dt": 0.002}


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} CPUs"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--vector-envs", type=int, nargs="*", default=[1, 2, 8, 64])
    parser.add_argument("--threads", type=int, default=None, help="vector env threads (default: CPUs usable)")
    parser.add_argument("--vector-ids", nargs="*", default=list(VECTOR_IDS), choices=VECTOR_IDS,
                        help="env ids of the vector env table (default: all four)")
    parser.add_argument("--skip-single", action="store_true", help="only the vector env table")
    parser.add_argument("--docs", default=None, help="write the performance page (markdown) here")
    parser.add_argument("--controller-seconds", type=float, default=10.0,
                        help="the page: each controller's timed episode (default: 10)")
    parser.add_argument("--no-learners", action="store_true", help="the page without the learners' section")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="the one-env rates' clock: wall (perf_counter) or cpu (the thread's CPU time)")
    args = parser.parse_args(argv)
    global CLOCK
    CLOCK = time.thread_time if args.clock == "cpu" else time.perf_counter
    print(f"wrist-gym env speed; {_load()}")
    if args.docs:
        write_page(args.docs, args.steps, args.repeats, args.threads, args.controller_seconds, not args.no_learners)
        return
    if not args.skip_single:
        single_env_rates(args)
    vector_table(args)


def record_episode(env: gymnasium.Env, steps: int) -> dict[str, Any]:
    """The inputs ``env``'s zero-action episode from ``reset(seed=0)`` writes into MuJoCo each control step
    (``ctrl``, ``qfrc_applied``, ``xfrc_applied``: device, tremor and muscle torques), its initial full state and
    warm start, and the (q1, q2) it reaches after each step.

    :param env: a made wrist-gym env.
    :param steps: the control steps recorded.
    :returns: ``initial``, ``warmstart``, ``controls`` (steps, inputs), ``spec`` (the inputs' ``mjtState``),
        ``substeps`` and ``angles`` (steps, 2).
    """
    base = env.unwrapped
    model, data = base.wrist.model, base.wrist.data
    full, spec = mujoco.mjtState.mjSTATE_FULLPHYSICS, (mujoco.mjtState.mjSTATE_CTRL
                                                       | mujoco.mjtState.mjSTATE_QFRC_APPLIED
                                                       | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    env.reset(seed=0)
    initial = np.empty(mujoco.mj_stateSize(model, full))
    mujoco.mj_getState(model, data, initial, full)
    warmstart = data.qacc_warmstart.copy()
    controls = np.empty((steps, mujoco.mj_stateSize(model, spec)))
    angles = np.empty((steps, 2))
    action = np.zeros(env.action_space.shape)
    for k in range(steps):
        env.step(action)
        mujoco.mj_getState(model, data, controls[k], spec)
        angles[k] = base.physics.state[:2]
    return {"initial": initial, "warmstart": warmstart, "controls": controls, "spec": spec,
            "substeps": base.substeps, "angles": angles}


def replay_loop(model: mujoco.MjModel, episode: dict[str, Any], substeps: int):
    """``loop(n)``: the first ``n`` control steps of a :func:`record_episode` replayed by ``mujoco.rollout`` in C
    on ``model`` (the env's own, or one of another integrator or timestep: the same bodies and inputs),
    ``substeps`` mj_steps a control step, each control step's inputs held over them. ``loop.states`` holds the
    replay's states.

    :param model: the model replayed.
    :param episode: the recorded episode.
    :param substeps: mj_steps per control step.
    :returns: the loop.
    """
    steps = len(episode["controls"])
    controls = np.repeat(episode["controls"], substeps, axis=0)[None]
    replay = mujoco.MjData(model)
    out = np.empty((1, steps * substeps, episode["initial"].size))
    initial, warmstart, spec = episode["initial"][None], episode["warmstart"][None], episode["spec"]

    def loop(n):
        mj_rollout.rollout(model, replay, initial, controls[:, : n * substeps], control_spec=spec,
                           initial_warmstart=warmstart, state=out[:, : n * substeps])
    loop.states = out
    return loop


def trajectory_loop(env: gymnasium.Env, steps: int):
    """``loop(n)``: the physics alone of ``n`` control steps of ``env``'s own zero-action episode from
    ``reset(seed=0)``, in C (:func:`record_episode` replayed by :func:`replay_loop` on the env's own model from the
    same initial state and warm start). The physics bound of the motion the env actually simulates (a wrist shaken
    by its tremor needs one solver iteration a step where a wrist at rest needs none).

    :param env: a made wrist-gym env.
    :param steps: the most control steps a loop may ask for.
    :returns: the loop.
    """
    episode = record_episode(env, steps)
    return replay_loop(env.unwrapped.wrist.model, episode, episode["substeps"])


def interleaved_rates(steps: int, repeats: int) -> tuple[float, float, dict[str, dict[str, Any]]]:
    """The page's one-env rates, each the best of ``repeats`` rounds that run everything once in turn (IDP-v5,
    Reacher-v5, then each id's env, its raw ``mj_step`` at rest and its physics on its own trajectory), so that a
    change of machine load within the run hits every rate alike and the ratios stay meaningful.

    :param steps: steps per measurement.
    :param repeats: the rounds.
    :returns: the IDP-v5 and Reacher-v5 rates and, by id, ``env_steps_per_s``, ``raw_steps_per_s`` (raw
        ``mj_step`` from the reset posture with no inputs), ``bound_steps_per_s`` (:func:`trajectory_loop`: the
        physics bound), ``substeps``, ``realistic_steps_per_s`` and ``one_step_steps_per_s`` (with
        :data:`ONE_STEP`).
    """
    loops = {name: _zero_action_loop(gymnasium.make(name)) for name in ("InvertedDoublePendulum-v5", "Reacher-v5")}
    envs = {env_id: gymnasium.make(env_id) for env_id in CURRENT_IDS}

    def raw_loop(env):
        base = env.unwrapped

        def loop(n):
            env.reset(seed=0)
            model, data, substeps = base.wrist.model, base.wrist.data, base.substeps
            for _ in range(n):
                mujoco.mj_step(model, data, nstep=substeps)
        return loop
    measures = dict(loops)
    for env_id, env in envs.items():
        measures[env_id] = _zero_action_loop(env)
        measures[env_id + " raw"] = raw_loop(env)
        measures[env_id + " bound"] = trajectory_loop(gymnasium.make(env_id), steps)
        measures[env_id + " one step"] = _zero_action_loop(gymnasium.make(env_id, **ONE_STEP))
        if env_id in REALISTIC_IDS:
            measures[env_id + " realistic"] = _zero_action_loop(gymnasium.make(env_id, **REALISTIC))
    best = _rounds(measures, steps, repeats)
    rows = {env_id: {"env_steps_per_s": best[env_id], "raw_steps_per_s": best[env_id + " raw"],
                     "bound_steps_per_s": best[env_id + " bound"], "substeps": env.unwrapped.substeps,
                     "realistic_steps_per_s": best.get(env_id + " realistic"),
                     "one_step_steps_per_s": best[env_id + " one step"]}
            for env_id, env in envs.items()}
    return best["InvertedDoublePendulum-v5"], best["Reacher-v5"], rows


#: the physics options the page compares with each id's own: (label, integrator, timestep in s); each option's
#: model is built by the package's own rule (:class:`wrist_gym.model.SimulationOptions`: the equality time constant
#: two time steps), and steps as many times per control step as the control period holds
PHYSICS_OPTIONS = (("RK4, 1 ms", "rk4", 0.001), ("RK4, 2 ms", "rk4", 0.002),
                   ("implicitfast, 1 ms", "implicitfast", 0.001), ("implicitfast, 2 ms", "implicitfast", 0.002))


def physics_options(steps: int, repeats: int) -> tuple[dict[str, Any], dict[str, list[dict[str, Any]]]]:
    """Each id's zero-action episode (:func:`record_episode`) replayed on the physics of each of
    :data:`PHYSICS_OPTIONS`: the physics' rate in control steps/s and how far the wrist's (q1, q2) strays from the
    env's own over the episode (the same inputs, open loop); beside it ``InvertedDoublePendulum-v5``'s raw
    ``mj_step`` rate.

    :param steps: the control steps of each episode (and of each timed replay).
    :param repeats: the best of this many.
    :returns: (IDP-v5's ``{"integrator", "frame_skip", "rate"}``, {id: [{"label", "own", "rate", "max_deg",
        "rms_percent"}, ...]}); ``rms_percent`` is the RMS difference ÷ the RMS of the motion about its mean.
    """
    idp = gymnasium.make("InvertedDoublePendulum-v5").unwrapped

    def idp_loop(n):
        for _ in range(n):
            mujoco.mj_step(idp.model, idp.data)
    reference = {"integrator": mujoco.mjtIntegrator(idp.model.opt.integrator).name.removeprefix("mjINT_"),
                 "frame_skip": int(idp.frame_skip), "rate": _best_rate(idp_loop, steps, repeats)}
    out = {}
    for env_id in CURRENT_IDS:
        env = gymnasium.make(env_id, episode_seconds=steps * 0.002 + 1.0)
        base = env.unwrapped
        episode = record_episode(env, steps)
        own = base.wrist.model
        angles = episode["angles"]
        motion = float(np.sqrt(((angles - angles.mean(axis=0)) ** 2).mean()))
        rows, loops = [], []
        for label, integrator, timestep in PHYSICS_OPTIONS:
            substeps = int(round(base.control_dt / timestep))
            wrist = wrist_gym.Wrist(exo=base.exo, timestep=timestep, integrator=integrator, **base.plant_kwargs)
            is_own = (substeps == base.substeps and wrist.model.opt.integrator == own.opt.integrator
                      and wrist.model.opt.timestep == own.opt.timestep)
            loops.append(replay_loop(wrist.model, episode, substeps))
            rows.append({"label": label, "own": is_own, "substeps": substeps})
        rates = _rounds(dict(enumerate(loops)), steps, repeats)
        for i, (row, loop) in enumerate(zip(rows, loops)):
            row["rate"] = rates[i]
            qpos = loop.states[0, row["substeps"] - 1::row["substeps"], 1:1 + own.nq]    # after each control step
            error = qpos @ base.wrist.angle_map.T - angles
            row.update(max_deg=float(np.degrees(np.abs(error).max())),
                       rms_percent=100.0 * float(np.sqrt((error ** 2).mean())) / motion)
        out[env_id] = rows
        env.close()
    return reference, out


#: the parts of ``WristEnv.step`` the breakdown times, in the env's order: (label, what it holds)
STEP_PARTS = (("physics", "`mj_step` × the physics steps (`physics.advance`)"),
              ("device chain", "the command clipped, through the actuator and cuff into MuJoCo; on the TAWE J_u "
                               "(`mj_fwdPosition` and the tangent map's solve; `physics.before_step`)"),
              ("person", "the muscle torques (suppress: the person model; assist: the tremor sample)"),
              ("state read", "state, divergence check, step index (`physics.after_step`)"),
              ("reward", "the reward, its terms, termination and truncation"),
              ("observation", "the observation (with sensor models, the sensed state)"),
              ("info", "the info dict (the plant's arrays and the task's entries)"),
              ("rest", "the action check, Gymnasium's wrappers and the step's own code"))


def step_breakdown(env_id: str, steps: int, repeats: int, **kwargs: Any) -> dict[str, float]:
    """Where one env step's time goes: ``WristEnv.step``'s parts timed inline in the env's order on
    ``time.perf_counter`` (60 ns a call, where the thread's CPU clock costs a microsecond), each the best (smallest)
    mean of ``repeats`` zero-action runs of ``steps`` steps; ``rest`` is the made env's whole step (timed apart,
    best of ``repeats``) minus the parts.

    :param env_id: a registered id.
    :param steps: steps per run (the episode is long enough: no reset inside).
    :param repeats: the runs.
    :param kwargs: the env's keyword arguments.
    :returns: label (:data:`STEP_PARTS`) -> µs per step, and ``total``.
    """
    env = gymnasium.make(env_id, episode_seconds=steps * 0.002 + 1.0, **kwargs)
    base = env.unwrapped
    physics, task, rng = base.physics, base.task, base.np_random
    action = np.zeros(env.action_space.shape)
    clock = time.perf_counter
    best = dict.fromkeys([label for label, _ in STEP_PARTS[:-1]], float("inf"))
    whole = float("inf")
    for _ in range(repeats):
        env.reset(seed=0)
        rng = base.np_random
        sums = dict.fromkeys(best, 0.0)
        for _ in range(steps):
            t0 = clock()
            physics.before_step(0.0, 0.0)
            t1 = clock()
            muscle = task.muscle_torque(physics)
            physics.apply_muscle_torque(muscle[0], muscle[1])
            t2 = clock()
            physics.advance()
            t3 = clock()
            physics.after_step()
            t4 = clock()
            _, terms = task.reward(physics)
            task.terminated(physics)
            physics.truncated()
            t5 = clock()
            task.observe(physics, rng)
            t6 = clock()
            base._info(terms)
            t7 = clock()
            for label, dt in (("device chain", t1 - t0), ("person", t2 - t1), ("physics", t3 - t2),
                              ("state read", t4 - t3), ("reward", t5 - t4), ("observation", t6 - t5),
                              ("info", t7 - t6)):
                sums[label] += dt
        for label in best:
            best[label] = min(best[label], 1e6 * sums[label] / steps)
        env.reset(seed=0)
        start = clock()
        for _ in range(steps):
            env.step(action)
        whole = min(whole, 1e6 * (clock() - start) / steps)
    out = {label: best[label] for label, _ in STEP_PARTS[:-1]}
    out["rest"] = max(0.0, whole - sum(out.values()))
    out["total"] = whole
    env.close()
    return out


def write_page(path: str, steps: int, repeats: int, threads: int | None, controller_seconds: float = 10.0,
               learners: bool = True) -> None:
    """Measure and write the performance page (markdown) to ``path``: the one env, the vector env, the realistic
    device, the physics options and ``sim_dt=0.002``, every controller's compute time (:mod:`studies.controller_timing`) and the learners'
    rates (:mod:`studies.learner_speed`), all in this process.

    :param path: the page.
    :param steps: env steps per repeat.
    :param repeats: the best of this many.
    :param threads: the vector env's threads (None: the CPUs usable).
    :param controller_seconds: each controller's timed episode.
    :param learners: measure the learners (needs the ``rl`` extra).
    """
    import platform

    before = _load()
    idp, reacher, rows = interleaved_rates(steps, repeats)
    pool = threads or _default_threads()
    scaling = physics_scaling(pool) if pool > 1 else None
    vectors = {env_id: vector_rates(env_id, 64, steps, repeats, threads) for env_id in CURRENT_IDS}
    realistic = {env_id: vector_rates(env_id, 64, steps, repeats, threads, **REALISTIC) for env_id in REALISTIC_IDS}
    idp_physics, integrators = physics_options(steps, repeats)
    breakdowns = {env_id: step_breakdown(env_id, steps, repeats) for env_id in CURRENT_IDS}
    timings = controller_timing.measure(CURRENT_IDS, controller_seconds, seed=1)
    if learners:
        import torch
        torch.set_num_threads(1)
        learner_lines = learner_speed.markdown("WristGym/WristSuppress-v1")
    after = _load()
    excess = [100.0 * (r["raw_steps_per_s"] / r["bound_steps_per_s"] - 1.0) for r in rows.values()]
    lines = ["# Performance", "",
             f"Generated by `python -m studies.env_speed --docs docs/performance.md --steps {steps} --repeats {repeats}"
             f"{' --clock cpu' if CLOCK is time.thread_time else ''}` (one run: every rate below comes "
             "from the same process, so the ratios travel between machines and the absolute rates do not; each one-env "
             "rate is the best of rounds that measure every one-env rate once in turn).",
             f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}, {os.cpu_count()} CPUs; "
             f"{before} before, {after} after.", "",
             "## One env (`gymnasium.make`, zero action, best of the repeats)", "",
             f"Clock: {'the thread CPU time' if CLOCK is time.thread_time else 'wall (perf_counter)'}.", "",
             f"Reference rates of the same run: `InvertedDoublePendulum-v5` {idp:.0f} steps/s, `Reacher-v5` "
             f"{reacher:.0f} steps/s. The physics bound is the env's own physics alone, in control steps/s: the "
             "inputs its zero-action episode wrote into MuJoCo each step (device, tremor and muscle torques), "
             "replayed by `mujoco.rollout` in C from the same state (the replay ends on the env's own `qpos`, bit "
             "for bit), the physics steps per control step included. Beside it, raw `mj_step` from the reset "
             "posture with no inputs: a wrist at rest needs no solver iteration where the shaken one needs one, "
             f"so that rate is {min(excess):.0f}-{max(excess):.0f} % higher than the motion the env simulates. "
             "Targets: ÷ IDP-v5 >= 1.0 for every id, ÷ the physics bound >= 0.7 for the assist ids.", "",
             "The column \"bound ÷ IDP-v5\" is the most ÷ IDP-v5 the id's physics allows: what an env with no "
             "Python at all around the same physics would measure.", "",
             "| id | physics steps per control step | env steps/s | ÷ IDP-v5 | physics bound, steps/s | ÷ bound | "
             "bound ÷ IDP-v5 | raw mj_step at rest, steps/s | ÷ it |", "|---|---|---|---|---|---|---|---|---|"]
    for env_id, r in rows.items():
        lines.append(f"| `{env_id}` | {r['substeps']} | {r['env_steps_per_s']:.0f} | "
                     f"{r['env_steps_per_s'] / idp:.2f} | {r['bound_steps_per_s']:.0f} | "
                     f"{r['env_steps_per_s'] / r['bound_steps_per_s']:.2f} | {r['bound_steps_per_s'] / idp:.2f} | "
                     f"{r['raw_steps_per_s']:.0f} | {r['env_steps_per_s'] / r['raw_steps_per_s']:.2f} |")
    lines += ["", "## Where one env step's time goes", "",
              "`WristEnv.step`'s parts timed inline in the env's order (zero action, the ids' defaults, µs per "
              "step of the wall clock, the best of the repeats; \"rest\" is the made env's whole step minus the "
              "parts). The physics share is the last column (in the env's loop `mj_step` runs slower than in "
              "`mujoco.rollout`'s C loop of the bound above, probably because the Python between the steps evicts "
              "its data from the caches); the rest is Python: on the TAWE mostly the device chain's J_u, in the "
              "suppress ids also the person model.", "",
              "| id | " + " | ".join(label for label, _ in STEP_PARTS) + " | whole step | physics share |",
              "|---|" + "---|" * (len(STEP_PARTS) + 2)]
    for env_id, parts in breakdowns.items():
        lines.append(f"| `{env_id}` | " + " | ".join(f"{parts[label]:.1f}" for label, _ in STEP_PARTS)
                     + f" | {parts['total']:.1f} | {parts['physics'] / parts['total']:.2f} |")
    lines += [""] + [f"- {label}: {what}" for label, what in STEP_PARTS]
    lines += ["", "## The vector env at 64 envs", "",
              "`gymnasium.make_vec(id, 64, vectorization_mode=\"vector_entry_point\")` against "
              f"`SyncVectorEnv` of the same env, total env steps/s (target: >= 3× on every id), on {pool} "
              f"thread(s)." + (f" The ceiling that threads can give in this run: raw `mj_step` cycling over 64 "
                               f"Wrist-v2 envs ran {scaling[1] / scaling[0]:.2f}× as fast on {pool} threads as on one "
                               f"({scaling[0]:.0f} and {scaling[1]:.0f} control steps/s; {pool:.0f}× where the cores "
                               "are free)." if scaling else "")
              + " \"Threaded physics alone\" is the vector env's own batch stepping MuJoCo for all 64 envs on its "
              "threads with no Python around (`mj_step`, on the TAWE also J_u's `mj_fwdPosition`): the most the vector "
              "env could run at, so it ÷ SyncVectorEnv is the most the ratio can be on the machine and in the run that measured it.", "",
              "| id | vector env steps/s | SyncVectorEnv steps/s | ratio | threaded physics alone, steps/s | "
              "its ÷ SyncVectorEnv (the ratio's ceiling) | vector env ÷ its physics |", "|---|---|---|---|---|---|---|"]
    for env_id, v in vectors.items():
        lines.append(f"| `{env_id}` | {v['vector']:.0f} | {v['sync']:.0f} | {v['vector'] / v['sync']:.2f} | "
                     f"{v['physics']:.0f} | {v['physics'] / v['sync']:.2f} | {v['vector'] / v['physics']:.2f} |")
    lines += ["", "## With the realistic device", "",
              "The suppress suite and the training configs run the realistic sensors, actuator and cuff "
              "(`sensors=\"realistic\", actuator=\"realistic\", cuff=\"realistic\"`): one env (the same rounds "
              "as above) and the vector env at 64 envs.", "",
              "| id | env steps/s | ÷ IDP-v5 | ÷ the ideal device's | vector env steps/s | SyncVectorEnv steps/s | "
              "ratio |", "|---|---|---|---|---|---|---|"]
    for env_id in REALISTIC_IDS:
        one, v = rows[env_id]["realistic_steps_per_s"], realistic[env_id]
        lines.append(f"| `{env_id}` | {one:.0f} | {one / idp:.2f} | {one / rows[env_id]['env_steps_per_s']:.2f} | "
                     f"{v['vector']:.0f} | {v['sync']:.0f} | {v['vector'] / v['sync']:.2f} |")
    lines += ["", "## Where the physics' time goes: integrator and time step", "",
              f"Each id's zero-action episode ({steps} control steps, its tremor on) recorded once, then its inputs "
              "replayed open loop by `mujoco.rollout` on the same mechanism built with another integrator or time step "
              "(the package's own rule: the equality time constant is two time steps; as many steps per control step "
              "as the 2 ms period holds): the physics' rate in control steps/s, ÷ the id's own physics, and how far "
              "the wrist's (q1, q2) strays from the env's own over the episode (the largest difference, and the RMS "
              "difference ÷ the RMS of the motion about its mean). Beside them `InvertedDoublePendulum-v5`'s physics: "
              f"{idp_physics['integrator']}, frame skip {idp_physics['frame_skip']}, {idp_physics['rate']:.0f} "
              f"mj_step/s, {idp_physics['rate'] / idp_physics['frame_skip']:.0f} env steps/s. The current ids run "
              "RK4 at 1 ms, two steps a control step (their validation, tuning cards and policies were made on it).",
              "", "| id | physics | steps per control step | control steps/s | ÷ the id's own | max \\|Δq\\|, deg | "
              "RMS Δq ÷ RMS motion, % |", "|---|---|---|---|---|---|---|"]
    for env_id, options in integrators.items():
        own = next(o for o in options if o["own"])
        for o in options:
            error = ("the id's own" if o["own"] else f"{o['max_deg']:.4f}")
            rms = ("—" if o["own"] else f"{o['rms_percent']:.3f}")
            lines.append(f"| `{env_id}` | {o['label']} | {o['substeps']} | {o['rate']:.0f} | "
                         f"{o['rate'] / own['rate']:.2f} | {error} | {rms} |")
    best = {env_id: min((o for o in options if not o["own"]), key=lambda o: o["rms_percent"])
            for env_id, options in integrators.items()}
    fast = {env_id: max((o for o in options if not o["own"]), key=lambda o: o["rate"])
            for env_id, options in integrators.items()}
    lines += ["", "On every id the most faithful of the other options is "
              + ", ".join(sorted({o["label"] for o in best.values()}))
              + f" ({min(o['rate'] / next(p for p in integrators[e] if p['own'])['rate'] for e, o in best.items()):.2f}-"
              f"{max(o['rate'] / next(p for p in integrators[e] if p['own'])['rate'] for e, o in best.items()):.2f}× "
              f"the physics rate, RMS error {min(o['rms_percent'] for o in best.values()):.3f}-"
              f"{max(o['rms_percent'] for o in best.values()):.3f} % of the motion), and the fastest is "
              + ", ".join(sorted({o["label"] for o in fast.values()}))
              + f" (RMS error {min(o['rms_percent'] for o in fast.values()):.2f}-"
              f"{max(o['rms_percent'] for o in fast.values()):.2f} %)."]
    lines += ["", "## One physics step per control step (`sim_dt=0.002`)", "",
              "Every id takes `sim_dt` (the physics time step, s; it must divide the 2 ms control period): "
              "`gymnasium.make(id, sim_dt=0.002)` steps RK4 once per control step instead of twice at 1 ms, the "
              "\"RK4, 2 ms\" row above. The env steps/s come from the same rounds as the first table; the error is "
              "that row's. The defaults stay at 1 ms: the ids' validation, tuning cards, policies and results are "
              "made on them; a policy trained with `sim_dt=0.002` meets a plant that differs from its own by the "
              "error below.", "",
              "| id | env steps/s | ÷ IDP-v5 | ÷ the default `sim_dt` | max \\|Δq\\| over the episode, deg | "
              "RMS Δq ÷ RMS motion, % |", "|---|---|---|---|---|---|"]
    for env_id, r in rows.items():
        option = next(o for o in integrators[env_id] if o["label"] == "RK4, 2 ms")
        one = r["one_step_steps_per_s"]
        lines.append(f"| `{env_id}` | {one:.0f} | {one / idp:.2f} | {one / r['env_steps_per_s']:.2f} | "
                     f"{option['max_deg']:.4f} | {option['rms_percent']:.3f} |")
    lines += ["", "## Controllers on one core", "",
              f"Every controller of each current id's task, as the benchmark builds it (its tuning card, the shipped "
              f"policy trained for the id), one {controller_seconds:g} s episode of the id's defaults (seed 1) "
              "through the rollout, the process pinned to one core, the thread's CPU time around every `act()` "
              "(`python -m studies.controller_timing`). Targets: p99 <= 0.5 of the 2 ms period and maximum <= one "
              "period, the "
              "first step included; `prepare()` computes the first step at reset, before the loop's first period.",
              ""] + controller_timing.markdown(timings)
    if learners:
        lines += ["", "## Learners", "",
                  "Training throughput in policy steps/s on `WristGym/WristSuppress-v1` (`python -m "
                  "studies.learner_speed`), each ÷ the batched training env alone of the same envs under random "
                  "actions, measured alternating in this run; one torch thread. ARS: the `suppress-v1-residual-ars` "
                  "config's iterations; PPO: `suppress-recurrent-ppo` (RecurrentPPO) and the same config with an "
                  "MLP, on the config's one env and on 8 (the rollout's size kept); SAC: `suppress-v1-residual-sac` (SB3; sbx's SAC beside it where `sbx-rl` is installed). "
                  "Target: ARS and PPO >= 0.8× their env.", ""] + learner_lines
    pathlib.Path(path).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def single_env_rates(args: argparse.Namespace) -> None:
    """Print the page's one-env table (every current id, IDP-v5 and Reacher-v5 interleaved)."""
    idp, reacher, rows = interleaved_rates(args.steps, args.repeats)
    print(f"InvertedDoublePendulum-v5 {idp:.0f} steps/s, Reacher-v5 {reacher:.0f} steps/s")
    for env_id, r in rows.items():
        print(f"{env_id}: {r['env_steps_per_s']:.0f} steps/s, ÷ IDP-v5 {r['env_steps_per_s'] / idp:.2f}, "
              f"÷ the physics bound {r['env_steps_per_s'] / r['bound_steps_per_s']:.2f} "
              f"(bound {r['bound_steps_per_s']:.0f}, raw mj_step at rest {r['raw_steps_per_s']:.0f})")


def physics_scaling(threads: int, num_envs: int = 64, steps: int = 100, repeats: int = 3) -> tuple[float, float]:
    """Control steps/s of raw ``mj_step`` cycling over ``num_envs`` Wrist-v2 envs on one thread and on ``threads``
    threads (each looping over its share). Their ratio is ~``threads`` when that many cores are free, ~1 when
    other jobs hold them: the ceiling of the vector env's gain from threads on the machine it runs on; the one-thread
    rate is the physics' own one-core ceiling for that many envs (colder caches than one env's)."""
    from concurrent.futures import ThreadPoolExecutor
    envs = [gymnasium.make("WristGym/Wrist-v2").unwrapped for _ in range(num_envs)]
    for env in envs:
        env.reset(seed=0)
    bounds = np.linspace(0, num_envs, threads + 1).round().astype(int)
    chunks = [envs[a:b] for a, b in zip(bounds[:-1], bounds[1:])]

    def run(chunk: list) -> None:
        for _ in range(steps):
            for env in chunk:
                mujoco.mj_step(env.model, env.data, nstep=env.substeps)
    with ThreadPoolExecutor(threads) as pool:
        best = {1: 0.0, threads: 0.0}
        for _ in range(repeats):
            start = time.perf_counter()
            run(envs)
            best[1] = max(best[1], steps / (time.perf_counter() - start))
            start = time.perf_counter()
            list(pool.map(run, chunks))
            best[threads] = max(best[threads], steps / (time.perf_counter() - start))
    return best[1] * num_envs, best[threads] * num_envs


def vector_table(args: argparse.Namespace) -> None:
    threads = args.threads or _default_threads()
    if threads > 1:
        one, many = physics_scaling(threads)
        print(f"\nraw mj_step cycling over 64 Wrist-v2 envs: {one:.0f} control steps/s on 1 thread, {many:.0f} on "
              f"{threads} threads, ratio {many / one:.2f} (the most the vector env's threads can give now; {_load()})")
    print(f"\nbatched vector env (wrist_gym.vector, {threads} threads) vs SyncVectorEnv, total env steps/s, "
          f"(at most one per env), zero actions, best of {args.repeats}; {_load()}")
    print("| env | envs | vector env steps/s | SyncVectorEnv steps/s | ratio |")
    print("|---|---|---|---|---|")
    for env_id in args.vector_ids:
        for n in args.vector_envs:
            rates = vector_rates(env_id, n, args.steps, args.repeats, args.threads)
            print(f"| {env_id.split('/')[1]} | {n} | {rates['vector']:.0f} | {rates['sync']:.0f} | "
                  f"{rates['vector'] / rates['sync']:.2f} |", flush=True)
    print(f"(after: {_load()})")
    if threads > 1:
        one, many = physics_scaling(threads)
        print(f"raw mj_step cycling over 64 Wrist-v2 envs after the table: {one:.0f} control steps/s on 1 thread, "
              f"{many:.0f} on {threads} threads, ratio {many / one:.2f}")


if __name__ == "__main__":
    main()
