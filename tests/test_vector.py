"""The batched vector env (wrist_gym.vector): the same trajectories as N single envs, Gymnasium's autoreset."""
import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym.vector import WristVectorEnv

IDS = ["WristGym/Wrist-v0", "WristGym/TAWE-v0", "WristGym/Wrist-v1", "WristGym/TAWE-v1", "WristGym/WristSuppress-v0",
       "WristGym/TAWESuppress-v0", "WristGym/Wrist-v2", "WristGym/TAWE-v2", "WristGym/WristSuppress-v1",
       "WristGym/TAWESuppress-v1"]


def _single_runs(env_id, n, seed, actions, **kwargs):
    """N single envs (gymnasium.make) stepped with NEXT_STEP autoreset by hand, as SyncVectorEnv does."""
    envs = [gymnasium.make(env_id, **kwargs) for _ in range(n)]
    obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    done = [False] * n
    log = [np.array(obs)]
    for step_actions in actions:
        rows = [_step_single(env, done[i], step_actions[i]) for i, env in enumerate(envs)]
        done = [te or tr for _, _, te, tr, _ in rows]
        log.append(rows)
    return log


def _step_single(env, ended, action):
    """One step of a single env as the vector env's NEXT_STEP autoreset takes it: a reset (reward 0, neither
    terminated nor truncated) after the env ended, else ``env.step(action)``."""
    if ended:
        o, info = env.reset()
        return o, 0.0, False, False, info
    return env.step(action)


def _assert_row_is_single(obs, reward, terminated, truncated, info, i, o, r, te, tr, single_info):
    """Row i of a vector step holds the bits of the single env's step."""
    assert obs[i].tobytes() == o.tobytes() and reward[i] == r and (terminated[i], truncated[i]) == (te, tr)
    for key, value in single_info.items():
        assert np.asarray(info[key][i]).tobytes() == np.asarray(value, info[key].dtype).tobytes(), key


def _steps_like_singles(vec, singles, rng, steps, bound):
    """Step the vector env and the single envs with the same uniform(−bound, bound) actions for ``steps`` steps (a
    single env that ended resets, as the vector env's autoreset does) and check every row; closes ``vec``."""
    done = [False] * len(singles)
    for _ in range(steps):
        actions = rng.uniform(-bound, bound, (len(singles), 2))
        obs, reward, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr, single_info = _step_single(env, done[i], actions[i])
            done[i] = te or tr
            _assert_row_is_single(obs, reward, terminated, truncated, info, i, o, r, te, tr, single_info)
    vec.close()


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")      # checks an old id on purpose
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_single_envs_bitwise(env_id, threads):
    n, steps = 4, 120          # 4 envs: with threads=2 the pool steps half of them
    kwargs = dict(episode_seconds=0.1, obs_noise=0.01, tremor="parkinsonian", reference="quasiperiodic")
    rng = np.random.default_rng(7)
    vec = gymnasium.make_vec(env_id, n, vectorization_mode="vector_entry_point", threads=threads, **kwargs)
    assert isinstance(vec, WristVectorEnv)
    low, high = vec.single_action_space.low, vec.single_action_space.high
    actions = rng.uniform(low, high, (steps, n, 2)) * 0.3
    single = _single_runs(env_id, n, 11, actions, **kwargs)
    obs, _ = vec.reset(seed=11)
    np.testing.assert_array_equal(obs, single[0])
    ended = 0
    for k in range(steps):
        obs, reward, terminated, truncated, info = vec.step(actions[k])
        for i, (o, r, te, tr, single_info) in enumerate(single[k + 1]):
            assert obs[i].tobytes() == np.asarray(o).tobytes()
            assert np.float64(reward[i]).tobytes() == np.float64(r).tobytes()
            assert terminated[i] == te and truncated[i] == tr
            assert set(single_info) == {key for key in info if not key.startswith("_")}
            for key, value in single_info.items():         # every info value, bitwise, for every env
                assert info["_" + key][i], key
                assert np.asarray(info[key][i]).tobytes() == np.asarray(value, dtype=info[key].dtype).tobytes(), key
        ended += int((terminated | truncated).sum())
    assert ended >= n          # episodes of 50 steps: every env was autoreset at least once
    vec.close()


def test_vector_env_reset_mask_and_spaces():
    vec = gymnasium.make_vec("WristGym/Wrist-v1", 4, vectorization_mode="vector_entry_point", threads=2)
    assert vec.observation_space.shape == (4, 8) and vec.action_space.shape == (4, 2)
    assert vec.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    first, _ = vec.reset(seed=0)
    vec.step(np.zeros((4, 2)))
    mask = np.array([True, False, True, False])
    again, info = vec.reset(seed=0, options={"reset_mask": mask})
    np.testing.assert_array_equal(again[mask], first[mask])
    assert info["_time"].tolist() == mask.tolist()
    with pytest.raises(ValueError, match="finite"):
        vec.step(np.full((4, 2), np.nan))
    vec.close()


@pytest.mark.parametrize("joint", ["double-universal", "rud-fe"])
def test_vector_env_equals_single_envs_for_other_joints(joint):
    """The vectorised state read repeats Wrist.read_state for angle maps of two terms per angle (and swapped)."""
    kwargs = dict(joint=joint, episode_seconds=0.04, obs_noise=0.01, reference="quasiperiodic")
    vec = gymnasium.make_vec("WristGym/Wrist-v1", 4, vectorization_mode="vector_entry_point", threads=2, **kwargs)
    actions = np.random.default_rng(4).uniform(-2, 2, (30, 4, 2))
    single = _single_runs("WristGym/Wrist-v1", 4, 1, actions, **kwargs)
    obs, _ = vec.reset(seed=1)
    np.testing.assert_array_equal(obs, single[0])
    for k in range(30):
        obs, reward, terminated, truncated, info = vec.step(actions[k])
        for i, (o, r, te, tr, single_info) in enumerate(single[k + 1]):
            assert obs[i].tobytes() == o.tobytes() and reward[i] == r and (terminated[i], truncated[i]) == (te, tr)
            assert info["velocities"][i].tobytes() == single_info["velocities"].tobytes()
    vec.close()


def test_vector_env_mixes_the_vectorised_and_the_per_env_path_bitwise():
    """from_envs with one env outside the vectorised path (an oscillator tremor reacts to the limb): both paths
    in one step, the same trajectories and infos as the single envs."""
    tremors = ("parkinsonian", "oscillator", "essential")
    kwargs = dict(episode_seconds=0.06, obs_noise=0.01, reference="quasiperiodic")
    vec = WristVectorEnv.from_envs([gymnasium.make("WristGym/Wrist-v1", tremor=t, **kwargs) for t in tremors],
                                   threads=2)
    singles = [gymnasium.make("WristGym/Wrist-v1", tremor=t, **kwargs) for t in tremors]
    obs, _ = vec.reset(seed=3)
    assert [p.stateful_tremor for p in vec.physics.physics] == [False, True, False]   # its own before_step
    expected = [env.reset(seed=3 + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, expected)
    _steps_like_singles(vec, singles, np.random.default_rng(2), 70, 3.0)


REALISTIC = dict(sensors="realistic", actuator="realistic", cuff="realistic")


@pytest.mark.parametrize("env_id, devices", [
    *[(env_id, REALISTIC) for env_id in ("WristGym/Wrist-v2", "WristGym/WristSuppress-v1", "WristGym/TAWE-v2",
                                         "WristGym/TAWESuppress-v1", "WristGym/Wrist-v1", "WristGym/TAWESuppress-v0")],
    ("WristGym/TAWESuppress-v1", dict(REALISTIC, cuff="ideal")),         # motors = the delivered torque
    ("WristGym/TAWE-v2", dict(sensors="realistic")),                     # encoders alone
    ("WristGym/TAWE-v2", dict(sensors={"kind": "encoder", "forward_kinematics": 0}, actuator="realistic")),
])
def test_vector_env_with_device_models_equals_single_envs_bitwise(env_id, devices):
    """Realistic sensors, actuator and cuff: the batch's device chain over arrays (devices.DeviceBatch; on TAWE
    with J_u solved for all rows, the cuff on J_uᵀ u, the motors' J_u⁻ᵀ τ and the encoders' rates and latency
    batched) gives the single envs' bits, across the episodes' autoresets (5 envs on 2 threads: the pool runs)."""
    kwargs = dict(episode_seconds=0.04, obs_noise=0.01, **devices)
    vec = gymnasium.make_vec(env_id, 5, vectorization_mode="vector_entry_point", threads=2, **kwargs)
    assert vec.physics._devices is not None
    actions = np.random.default_rng(5).uniform(-2, 2, (45, 5, 2))
    single = _single_runs(env_id, 5, 8, actions, **kwargs)
    obs, _ = vec.reset(seed=8)
    np.testing.assert_array_equal(obs, single[0])
    for k in range(45):
        obs, reward, terminated, truncated, info = vec.step(actions[k])
        for i, (o, r, te, tr, single_info) in enumerate(single[k + 1]):
            _assert_row_is_single(obs, reward, terminated, truncated, info, i, o, r, te, tr, single_info)
    vec.close()


@pytest.mark.parametrize("persons", [
    ({}, {"short_latency_stiffness": 0.7}, {"motor_noise": 0.05, "cocontraction": 0.2}),     # one batch of persons
    ({}, {"voluntary_delay": 0.1}, {}),                        # a delay of its own: each person steps alone
])
def test_suppress_vector_env_with_persons_of_their_own_equals_single_envs_bitwise(persons):
    """The suppress task's batched form steps persons of different gains as one PersonBatch, and persons whose
    steps differ in structure one by one: either way the trajectories and infos are the single envs'."""
    kwargs = dict(episode_seconds=0.08, obs_noise=0.01, reference="quasiperiodic", tremor="parkinsonian")
    make = [lambda p=p: gymnasium.make("WristGym/WristSuppress-v1", person_kwargs=p, **kwargs) for p in persons]
    vec = WristVectorEnv.from_envs([m() for m in make], threads=1)
    assert (vec.tasks.persons is None) == ("voluntary_delay" in persons[1])
    singles = [m() for m in make]
    obs, _ = vec.reset(seed=5)
    np.testing.assert_array_equal(obs, [env.reset(seed=5 + i)[0] for i, env in enumerate(singles)])
    _steps_like_singles(vec, singles, np.random.default_rng(4), 90, 2.0)
