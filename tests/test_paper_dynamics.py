"""The ellipsoidal-joint paper's Figs. 8-10: universal-joint constraints, inertia ratios, Eq. 39's nonlinear
behaviour (limit cycle and chaotic-like solution) in MuJoCo and in the analytic reduced model."""
import numpy as np
import pytest

from wrist_gym import demo, nonlinear
from wrist_gym.nonlinear import CubicImpedance

PERTURBATIONS = ((0.01, 0.005), (-0.02, 0.01))        # two small q̇(0) perturbations, rad/s


def orbit(t, x, settle_s):
    """Per axis (amplitude, period) of the settled orbit, (2, 2)."""
    settled = t >= settle_s
    return np.array([nonlinear.orbit_amplitude_period(t[settled], x[settled, k]) for k in range(2)])


@pytest.fixture(scope="module")
def mujoco_orbits():
    return [orbit(*nonlinear.simulate_mujoco("limit-cycle", dq0, 8.0), settle_s=3.0) for dq0 in PERTURBATIONS]


def test_limit_cycle_mujoco_orbits_from_two_perturbations_converge(mujoco_orbits):
    first, second = mujoco_orbits
    print("MuJoCo limit cycle (amplitude rad, period s) per axis:", first.round(5), second.round(5))
    np.testing.assert_allclose(first, second, rtol=0.01)
    # Rayleigh oscillator by harmonic balance: peak speed A·ω ≈ sqrt(4·0.5 / (3·100)) = 0.0816 rad/s
    t, x = nonlinear.simulate_mujoco("limit-cycle", PERTURBATIONS[0], 4.0)
    peak_speed = np.abs(x[t >= 3.0, 2:]).max(axis=0)
    np.testing.assert_allclose(peak_speed, np.sqrt(2 * 0.5 / (1.5 * 100)), rtol=0.05)
    assert np.all(first[:, 1] > 0.5) and np.all(first[:, 1] < 2.0)


def test_limit_cycle_reduced_model_converges_to_the_mujoco_orbit(mujoco_orbits):
    reduced = [orbit(*nonlinear.simulate_reduced("limit-cycle", dq0, 6.0, dt=0.004), settle_s=2.5)
               for dq0 in PERTURBATIONS]
    print("reduced limit cycle:", reduced[0].round(5), reduced[1].round(5))
    np.testing.assert_allclose(reduced[0], reduced[1], rtol=0.01)
    np.testing.assert_allclose(reduced[0], mujoco_orbits[0], rtol=0.01)


def test_eq39_as_printed_is_anti_damped():
    """The reading decision: with u_c added as printed (+Kd,3 ε̇³) case (b) has no limit cycle and grows."""
    printed = CubicImpedance(kp=1.0, kd=-0.5, kd3=-100.0, hold=0.001)     # −Kd,3 ε̇³ with Kd,3 = −100
    wrist = nonlinear.paper_wrist()
    wrist.set_angles(0.0, 0.0, *PERTURBATIONS[0])
    peak = 0.0
    for _ in range(1500):
        speed = wrist.velocities()
        peak = max(peak, np.abs(speed).max())
        if peak > 10 * 0.0826:                 # far beyond the cycle of the paper's reading (MuJoCo would
            break                              # eventually reset the diverging state)
        wrist.apply_torque(*printed(0.0, wrist.angles(), speed))
        wrist.step()
    assert peak > 10 * 0.0826


@pytest.mark.parametrize("model", ["mujoco", "reduced"])
def test_chaotic_case_has_a_positive_largest_lyapunov_exponent(model):
    if model == "mujoco":
        chaotic, _ = nonlinear.lyapunov_mujoco("chaotic", PERTURBATIONS[0], 5.0, transient_s=1.0)
        periodic, _ = nonlinear.lyapunov_mujoco("limit-cycle", PERTURBATIONS[0], 5.0, transient_s=1.0)
    else:
        chaotic, _ = nonlinear.lyapunov_reduced("chaotic", PERTURBATIONS[0], 5.0, dt=0.004, transient_s=1.0)
        periodic = None
    print(f"{model}: largest Lyapunov exponent, chaotic {chaotic:.3f} 1/s, limit cycle {periodic}")
    assert chaotic > 0.1
    if periodic is not None:            # a periodic orbit's largest exponent is zero: the estimate must know
        assert periodic < 0.05


def test_cubic_impedance_law_and_its_errors():
    law = CubicImpedance(kp=2.0, kd=0.5, kp3=10.0, kd3=3.0, rho=(0.1, 0.0))
    q, dq = np.array([0.3, -0.2]), np.array([0.5, -1.0])
    e = q - law.rho
    np.testing.assert_allclose(law(0.0, q, dq), -2 * e - 0.5 * dq - 10 * e**3 - 3 * dq**3)
    held = CubicImpedance(kp=2.0, hold=0.01)
    np.testing.assert_allclose(held(0.0, q, dq), -2 * (q + 0.005 * dq))
    with pytest.raises(ValueError, match="valid cases: chaotic, limit-cycle"):
        CubicImpedance.paper("periodic")
    with pytest.raises(ValueError, match="kd3"):
        CubicImpedance(kd3=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="hold"):
        CubicImpedance(hold=-1.0)


def test_fig8_universal_constraints_zero_their_own_twist_only():
    data = demo.universal_constraints(1.0)
    own = {"fe-rud": "theta", "rud-fe": "psi", "double-universal": "kappa"}
    signs = {"fe-rud": 1.0, "rud-fe": -1.0, "double-universal": 0.5}
    for joint, key in own.items():
        d = data[joint]
        assert np.abs(d[key][:, 2]).max() < 1e-6, joint
        others = [k for k in ("theta", "psi") if k != key]
        assert all(np.abs(d[k][:, 2]).max() > 1e-3 for k in others), joint    # the other sequences twist
        np.testing.assert_allclose(d["r_theta"], signs[joint] * np.sin(d["q"][:, 0] / 2) * np.sin(d["q"][:, 1] / 2),
                                   atol=1e-6)
        assert np.abs(d["r_theta"]).max() > 0.005


def test_fig9_inertia_ratios_are_symmetric_and_coupled():
    q1, q2, ratios = demo.inertia_ratios(n1=21, n2=15)
    coupling = ratios[r"$\phi_{1,2}/\sqrt{\phi_{1,1}\phi_{2,2}}$ (coupling)"]
    assert np.abs(coupling).max() > 0.05                      # real coupling away from the axes
    assert np.abs(coupling).max() < 1.0                       # M positive definite
    np.testing.assert_allclose(coupling, -coupling[:, ::-1], atol=1e-12)   # odd in q1 on the symmetric grid


def test_demo_figures_option(tmp_path):
    assert demo.parse_figures("10,8") == (8, 10)
    with pytest.raises(ValueError, match="6,7,8,9,10"):
        demo.parse_figures("5")
    with pytest.raises(SystemExit):
        demo.main(["--figures", "11", "--out", str(tmp_path)])
    assert demo.main(["--figures", "9", "--out", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["fig9_inertia_ratios.png"]
