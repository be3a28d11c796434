"""Controllers on Wrist-v1 and TAWE-v1: holding, limits, tracking, tremor suppression, BMFLC, the QP."""
import gymnasium
import numpy as np
import pytest
from scipy.signal import welch

import wrist_gym
from wrist_gym import controllers
from wrist_gym.controllers.bmflc import BMFLC
from wrist_gym.controllers.mpc import MPCController
from wrist_gym.controllers.plant import NominalPlant
from wrist_gym.controllers.rollout import controller_info
from wrist_gym.reduced_model import ReducedWristModel
from wrist_gym.tremor import make_tremor

ENVS = ("WristGym/Wrist-v1", "WristGym/TAWE-v1")
#: the passive impedance off: the wrist the paper's reduced model describes
FREE_HINGE = {"stiffness": (0.0, 0.0), "damping": (0.0, 0.0)}
FS = 500.0


def run(env_id, name, seconds=3.0, seed=0, controller_kwargs=None, **env_kwargs):
    env = gymnasium.make(env_id, episode_seconds=seconds, **env_kwargs)
    ctrl = controllers.make(name, env, **(controller_kwargs or {}))
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    rows = []
    while True:
        action = ctrl.act(obs, info)
        assert np.all(action >= env.action_space.low) and np.all(action <= env.action_space.high)
        obs, reward, terminated, truncated, info = env.step(action)
        np.testing.assert_array_equal(info["applied_torque"], action)      # the env never had to clip
        rows.append(np.concatenate([info["angles"], info["velocities"], info["reference"]]))
        if terminated or truncated:
            break
    assert not terminated and not info["unstable"]
    return np.array(rows), ctrl


def band_power(error, band=(3.0, 6.0)):
    f, p = welch(error, fs=FS, nperseg=512, axis=0)
    inside = (f >= band[0]) & (f <= band[1])
    return p[inside].sum()


def test_unknown_controller_lists_the_valid_ones():
    env = gymnasium.make(ENVS[0])
    listed = ", ".join(controllers.CONTROLLERS + controllers.POLICY_ALGOS)
    assert listed.startswith("none, damping, bmflc, pd-lowpass, pd, computed-torque, mpc")
    with pytest.raises(ValueError, match=f"valid controllers: {listed} "):
        controllers.make("lqr", env)


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("name", ["pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc"])
def test_every_controller_holds_neutral_without_tremor(env_id, name):
    rows, ctrl = run(env_id, name, seconds=2.0, tremor="none")
    after = rows[int(FS):]
    assert np.abs(after[:, :2]).max() < 0.005
    stats = ctrl.stats()
    assert stats["calls"] == len(rows) and stats["p99_s"] >= stats["median_s"] > 0


@pytest.mark.parametrize("env_id", ENVS)
def test_mpc_tracks_eq33(env_id):
    """Eq. 33 peaks at 354°/s in FE, past the paper's 270°/s state limit: with the limit active the MPC keeps
    the limit (and lags); with the limit at 360°/s it tracks within the paper's 0.07 rad."""
    rows, ctrl = run(env_id, "mpc", seconds=4.0, tremor="none", reference="eq33",
                     controller_kwargs={"velocity_limit": 2 * np.pi})
    error = np.abs(rows[int(FS):, :2] - rows[int(FS):, 4:6]).max()
    print(f"{env_id}: MPC max tracking error after 1 s {error:.4f} rad; {ctrl.stats()}")
    assert error <= 0.07
    limited, _ = run(env_id, "mpc", seconds=4.0, tremor="none", reference="eq33")
    assert np.abs(limited[:, 2:4]).max() <= 1.5 * np.pi * 1.02


@pytest.mark.parametrize("env_id", ENVS)
def test_tremor_band_error_mpc_below_pd_and_bmflc_below_mpc(env_id):
    """Holding still under Parkinsonian tremor (the MPC paper's Figs. 6-7, and its stated future work)."""
    power = {}
    for name in ("none", "pd", "mpc", "mpc-bmflc", "pd-bmflc"):
        kwargs = dict(tremor="parkinsonian", seconds=4.0, seed=1)
        if name == "none":      # without control the hand falls: compare against the tremor-free baseline
            kwargs.update(gravity=False, stiffness=(0.992, 2.92), damping=(0.028, 0.082))
            continue
        rows, _ = run(env_id, name, **kwargs)
        power[name] = band_power(rows[int(FS):, :2] - rows[int(FS):, 4:6])
    print(env_id, {k: f"{v:.2e}" for k, v in power.items()})
    assert power["mpc"] < power["pd"]
    assert power["mpc-bmflc"] < power["mpc"]
    assert power["pd-bmflc"] < power["pd"]


def test_bmflc_estimates_a_known_multisine():
    rng = np.random.default_rng(0)
    tremor = make_tremor("parkinsonian").reset(rng, 10000, 1 / FS)          # 20 s, on the BMFLC's grid too
    estimator = BMFLC(band=(3.0, 6.0), df=0.25, mu=0.01)
    t = np.arange(len(tremor)) / FS
    estimates = np.array([estimator.update(ti, si) for ti, si in zip(t, tremor)])
    late = slice(len(t) // 2, None)
    for axis in range(2):
        correlation = np.corrcoef(estimates[late, axis], tremor[late, axis])[0, 1]
        print(f"BMFLC correlation axis {axis}: {correlation:.4f}")
        assert correlation >= 0.95
    ahead = estimator.predict(t[-1] + np.arange(1, 21) / FS)
    assert ahead.shape == (20, 2) and np.all(np.isfinite(ahead))


@pytest.mark.parametrize("env_id", ENVS)
def test_start_outside_the_state_limits_gives_a_bounded_action_and_feasible_qp(env_id):
    env = gymnasium.make(env_id, tremor="none")
    ctrl = MPCController(env)
    env.reset(seed=0)
    ctrl.reset()
    obs = np.array([1.6, 0.6, 6.0, -6.0, 0.0, 0.0, 0.0, 0.0])             # beyond the ROM and 270°/s
    action = ctrl.act(obs, {"time": 0.0})
    assert np.all(np.isfinite(action))
    assert np.all(action >= env.action_space.low) and np.all(action <= env.action_space.high)
    assert ctrl.stats()["qp_failures"] == 0


def worst_first_move_difference(first, second, seed, steps=300):
    """Largest |a − b| (N·m) between two MPCs fed the same observations; the env follows the second."""
    env = first.env
    obs, info = env.reset(seed=seed)
    first.reset(), second.reset()
    worst = 0.0
    for _ in range(steps):
        a, b = first.act(obs, info), second.act(obs, info)
        worst = max(worst, np.abs(a - b).max())
        obs, reward, terminated, truncated, info = env.step(b)
    return worst


def test_osqp_first_move_matches_a_tight_solve():
    """OSQP's real-time setting (eps 1e-3, no polishing) within 1e-2 N·m of a 1e-10 solve (7.4e-3 measured, 1 %
    of the holding torque); with polishing within 1e-6 N·m (6e-8 measured)."""
    env = gymnasium.make(ENVS[0], tremor="parkinsonian", episode_seconds=1.0)
    tight = dict(backend="osqp", eps=1e-10, max_iter=100000)
    osqp = MPCController(env, backend="osqp")
    assert osqp.backend == "osqp" and MPCController(env).backend == "daqp"        # DAQP is the default
    worst = worst_first_move_difference(MPCController(env, **tight), osqp, seed=2)
    polished = worst_first_move_difference(MPCController(env, **tight),
                                           MPCController(env, backend="osqp", polishing=True), seed=2)
    print(f"first move vs tight solve: {worst:.1e} N·m (real-time OSQP), {polished:.1e} N·m (polished)")
    assert worst < 1e-2
    assert polished < 1e-6


def test_linearisations_agree():
    """Tangent finite differences = projected mjd_transitionFD = the analytic reduced model (Wrist-v1 without
    its passive impedance, which the reduced model leaves out)."""
    env = gymnasium.make(ENVS[0], tremor="none", **FREE_HINGE)
    state, action = np.array([0.4, -0.2, 0.8, -0.5]), np.array([0.3, -0.1])
    tangent = NominalPlant(env, method="tangent").linearize(state, action)
    mjd = NominalPlant(env, method="mjd").linearize(state, action)
    np.testing.assert_allclose(tangent.A, mjd.A, atol=1e-4)
    np.testing.assert_allclose(tangent.B, mjd.B, atol=1e-6)
    # reduced model, semi-implicit Euler at dt: v' = v + dt a(q, v, u)
    wrist = env.unwrapped.wrist
    reduced = ReducedWristModel(wrist.joint, wrist.params)
    dt, h = env.unwrapped.control_dt, 1e-6
    columns = []
    for j in range(4):
        e = np.eye(4)[j] * h
        plus = reduced.acceleration((state + e)[:2], (state + e)[2:], action)
        minus = reduced.acceleration((state - e)[:2], (state - e)[2:], action)
        columns.append((plus - minus) / (2 * h))
    jac = np.stack(columns, axis=1)
    # within 3 % of the largest entry (0.057): the 2 ms implicitfast step and the armature are not in the oracle
    np.testing.assert_allclose(tangent.A[2:], np.hstack([np.zeros((2, 2)), np.eye(2)]) + dt * jac, atol=1.5e-3)
    expected_b = dt * np.linalg.inv(reduced.mass_matrix(state[:2]))
    np.testing.assert_allclose(tangent.B[2:], expected_b, atol=0.02 * np.abs(expected_b).max())


def test_daqp_backend_matches_osqp():
    env = gymnasium.make(ENVS[0], tremor="parkinsonian", episode_seconds=1.0)
    # against the polished OSQP solve (OSQP's real-time setting stops at eps 1e-3 without polishing: ~1e-2 N·m)
    polished = MPCController(env, backend="osqp", polishing=True)
    assert worst_first_move_difference(MPCController(env, backend="daqp"), polished, seed=4) < 1e-4
    with pytest.raises(ValueError, match="valid: osqp, daqp"):
        MPCController(env, backend="qpoases")


def test_daqp_is_the_exact_solve_where_the_state_limits_bind():
    """In suppress with a voluntary motion beyond the 270°/s limit (Eq. 33) the soft state limits bind: fed the
    same observations, DAQP's first moves stay within 1e-4 N·m of a tight polished OSQP solve (6.9e-7 measured
    over 0.8 s), where OSQP's real-time setting is 0.027 N·m off: the default solves the QP it states."""
    env = gymnasium.make("WristGym/TAWESuppress-v1", reference="eq33", tremor="narrowband-parkinsonian",
                         episode_seconds=1.0)
    daqp_ctrl = controllers.make("mpc-bmflc", env)
    tight_ctrl = controllers.make("mpc-bmflc", env, backend="osqp", eps=1e-6, polishing=True, max_iter=100000)
    real_time = controllers.make("mpc-bmflc", env, backend="osqp")
    obs, info = env.reset(seed=1000)
    for c in (daqp_ctrl, tight_ctrl, real_time):
        c.reset(seed=1000)
    worst = {"daqp": 0.0, "real-time osqp": 0.0}
    for _ in range(400):
        seen = controller_info(env, info)
        a, b, c = daqp_ctrl.act(obs, seen), tight_ctrl.act(obs, seen), real_time.act(obs, seen)
        worst["daqp"] = max(worst["daqp"], float(np.abs(a - b).max()))
        worst["real-time osqp"] = max(worst["real-time osqp"], float(np.abs(c - b).max()))
        obs, _, terminated, truncated, info = env.step(b)
        assert not (terminated or truncated)
    print(worst)
    assert worst["daqp"] < 1e-4 and worst["real-time osqp"] > 100 * worst["daqp"]


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")
@pytest.mark.parametrize("env_id, name", [("WristGym/Wrist-v1", "mpc"), ("WristGym/TAWE-v2", "mpc-bmflc"),
                                          ("WristGym/WristSuppress-v1", "mpc-bmflc")])
def test_prepare_computes_the_first_step_at_reset_with_the_same_actions(env_id, name):
    """rollout() calls prepare() after reset: the MPC's first step (linearisation, cold QP) is computed there, and
    the actions are those of a controller that was not prepared; a prepare() with another observation than the
    first act()'s changes nothing either."""
    env = gymnasium.make(env_id, episode_seconds=0.1)
    plain, prepared, misled = (controllers.make(name, env) for _ in range(3))
    assert prepared.prepares_first_step
    obs, info = env.reset(seed=4)
    info = controller_info(env, info)
    for ctrl in (plain, prepared, misled):
        ctrl.reset(seed=4)
    prepared.prepare(obs, info)
    misled.prepare(obs + 1e-3, info)
    for _ in range(30):
        actions = [ctrl.act(obs, info) for ctrl in (plain, prepared, misled)]
        assert actions[0].tobytes() == actions[1].tobytes() == actions[2].tobytes()
        obs, _, terminated, truncated, info = env.step(actions[0])
        info = controller_info(env, info)
        assert not (terminated or truncated)
    assert len(prepared._times) == len(plain._times) == 30
