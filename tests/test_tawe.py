"""The forearm-hand-TAWE closed chain and WristGym/TAWE-v1."""
import gymnasium
import mujoco
import numpy as np
import pytest

import wrist_gym
from wrist_gym.tremor import make_tremor
from conftest import rom_grid

CONTROL_DT = 0.002


@pytest.fixture(scope="module")
def tawe():
    return wrist_gym.Wrist(exo="tawe")


def test_set_angles_closes_the_loop_over_the_rom(tawe):
    for q1, q2 in rom_grid(6):
        tawe.set_angles(q1, q2, 0.4, -0.2)
        metres, radians = tawe.loop_closure_error()
        assert metres < 1e-9 and radians < 1e-7
        np.testing.assert_allclose(tawe.angles(), [q1, q2], atol=1e-12)
        np.testing.assert_allclose(tawe.velocities(), [0.4, -0.2], atol=1e-9)
    tawe.set_angles(0.0, 0.0)
    np.testing.assert_allclose(tawe.exo_angles(), np.radians([0, 45, -90, 45, 0, 0]), atol=1e-9)


def test_exactly_two_effective_degrees_of_freedom(tawe):
    for q1, q2 in rom_grid(3):
        tawe.set_angles(q1, q2)
        _, j_eq = tawe._equality_jacobian()
        singular = np.linalg.svd(j_eq, compute_uv=False)
        rank = int((singular > 1e-9 * singular[0]).sum())
        assert tawe.model.nv - rank == 2


def test_input_jacobian_is_well_conditioned_over_the_rom(tawe):
    worst = np.inf
    for q1, q2 in rom_grid(7):
        tawe.set_angles(q1, q2)
        eig = np.abs(np.linalg.eigvals(tawe.input_jacobian()))
        worst = min(worst, eig.min() / eig.max())
    print(f"worst eigenvalue ratio of J_u over the ROM: {worst:.3f}")
    assert worst >= 0.05


def test_input_jacobian_matches_finite_differences_of_the_closure(tawe):
    h = 1e-4                    # central differences: O(h²) = 1e-8 truncation, Newton tolerance / h = 1e-8
    for q in rom_grid(3):
        tawe.set_angles(*q)
        analytic = tawe.input_jacobian()
        columns = []
        for k in range(2):
            tawe.set_angles(*(q + h * np.eye(2)[k]))
            plus = tawe.exo_angles()[:2]
            tawe.set_angles(*(q - h * np.eye(2)[k]))
            columns.append((plus - tawe.exo_angles()[:2]) / (2 * h))
        np.testing.assert_allclose(analytic, np.stack(columns, axis=1), atol=1e-6)


def test_loop_stays_closed_under_tremor_dynamics():
    """5 s, gravity and Parkinsonian tremor on, a PD hold through the exo motors: ≤ 10 µm and 1e-4 rad."""
    wrist = wrist_gym.Wrist(exo="tawe")
    tremor = make_tremor("parkinsonian", rms=0.5).reset(np.random.default_rng(0), 2500, CONTROL_DT)
    hold = np.array([0.2, -0.1])
    wrist.set_angles(*hold)
    worst = np.zeros(2)
    excursion = 0.0
    for k in range(2500):
        q, dq = wrist.angles(), wrist.velocities()
        tau = -8.0 * (q - hold) - 0.2 * dq
        u = np.linalg.solve(wrist.input_jacobian().T, tau)     # motors that make the wrist torque tau
        wrist.apply_exo_torque(*u)
        wrist.apply_muscle_torque(*tremor[k])
        for _ in range(2):
            wrist.step()
            worst = np.maximum(worst, wrist.loop_closure_error())
        excursion = max(excursion, np.abs(q - hold).max())
    print(f"closure error under dynamics: {worst[0] * 1e6:.3f} µm, {worst[1]:.1e} rad; excursion {excursion:.2f} rad")
    assert wrist.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    assert excursion > 0.02
    assert worst[0] <= 10e-6 and worst[1] <= 1e-4


def test_power_balance_without_gravity_and_tremor():
    """Motor work = ΔKE + exo damping losses within 1 %."""
    wrist = wrist_gym.Wrist(exo="tawe", gravity=False)
    m, d = wrist.model, wrist.data
    wrist.set_angles(0.1, -0.1)
    dofs = [m.joint(f"tawe_j{i}").dofadr[0] for i in range(1, 7)]
    damping = m.dof_damping[dofs]
    full = np.zeros((m.nv, m.nv))

    def kinetic():
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        return 0.5 * d.qvel @ full @ d.qvel

    def powers():
        return (d.ctrl[[m.actuator("tawe_j1_motor").id, m.actuator("tawe_j2_motor").id]] @ d.qvel[dofs[:2]],
                damping @ d.qvel[dofs] ** 2)

    start = kinetic()
    work = loss = 0.0
    dt = wrist.timestep
    for k in range(1000):
        t = k * dt
        wrist.apply_exo_torque(0.4 * np.sin(2 * np.pi * 1.5 * t), 0.6 * np.sin(2 * np.pi * 2.0 * t + 0.5))
        p0 = powers()                   # the torque is held over the step: trapezoid with the same torque
        wrist.step()
        p1 = powers()
        work += 0.5 * dt * (p0[0] + p1[0])
        loss += 0.5 * dt * (p0[1] + p1[1])
    change = kinetic() - start
    print(f"motor work {work:.5f} J, ΔKE {change:.5f} J, damping loss {loss:.5f} J")
    assert abs(work) > 1e-3
    assert abs(work - change - loss) <= 0.01 * abs(work)


def test_tawe_env_conformance_and_info():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    env = gymnasium.make("WristGym/TAWE-v1", episode_seconds=0.5)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(gymnasium.make("WristGym/TAWE-v1", episode_seconds=0.5).unwrapped, warn=True)
    low, high = env.action_space.low, env.action_space.high
    assert np.all(low < 0) and np.all(high > 0)
    obs, info = env.reset(seed=3)
    u = np.array([0.5, -0.3])
    wrist = env.unwrapped.wrist
    expected = wrist.input_jacobian().T @ u
    obs, reward, terminated, truncated, info = env.step(u)
    np.testing.assert_allclose(info["wrist_torque_equivalent"], expected, rtol=1e-9)
    assert reward == pytest.approx(info["reward_tracking"] + info["reward_effort"])
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_tawe_env_is_deterministic():
    def run(seed):
        env = gymnasium.make("WristGym/TAWE-v1", episode_seconds=0.3, tremor="jbme")
        obs, _ = env.reset(seed=seed)
        rows = [obs]
        for k in range(150):
            obs, r, te, tr, info = env.step(np.array([0.2 * np.sin(k / 10), 0.1]))
            rows.append(np.concatenate([obs, [r]]))
        return np.concatenate(rows)
    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_bad_exoskeleton_name():
    with pytest.raises(ValueError, match="valid: None, tawe"):
        wrist_gym.Wrist(exo="openwrist")
    with pytest.raises(ValueError, match="needs an exoskeleton"):
        wrist_gym.Wrist().loop_closure_error()
