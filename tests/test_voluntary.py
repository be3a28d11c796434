"""Voluntary references: analytic derivatives against finite differences, seeding, bad input."""
import numpy as np
import pytest

from wrist_gym.voluntary import REFERENCES, make_reference


@pytest.mark.parametrize("name", REFERENCES)
def test_derivatives_match_finite_differences(name):
    reference = make_reference(name)
    reference.reset(np.random.default_rng(0))
    # off the grid of the reach's movement ends, where the minimum-jerk profile's jerk jumps (ρ̈ has a
    # kink there, so a central difference of ρ̇ is off by ~jerk·h/2 at exactly those instants)
    t = np.linspace(0.0, 7.0, 301) + 0.0013
    h = 1e-5
    rho, drho, ddrho = reference.evaluate(t)
    rho_p, drho_p, _ = reference.evaluate(t + h)
    rho_m, drho_m, _ = reference.evaluate(t - h)
    np.testing.assert_allclose(drho, (rho_p - rho_m) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(ddrho, (drho_p - drho_m) / (2 * h), atol=1e-6)
    single = reference(1.234)
    np.testing.assert_allclose(single[0], reference.evaluate(np.array([1.234]))[0][0])


def test_eq33_values():
    rho, drho, _ = make_reference("eq33")(0.0)
    np.testing.assert_allclose(rho, np.pi / 8 * np.array([1.0, 0.5]))
    np.testing.assert_allclose(drho, np.pi / 8 * np.array([2 * np.pi, -np.pi]))


def test_quasiperiodic_is_seeded_bounded_and_slow():
    a, b = make_reference("quasiperiodic"), make_reference("quasiperiodic")
    a.reset(np.random.default_rng(5))
    b.reset(np.random.default_rng(5))
    t = np.linspace(0, 60, 6001)
    assert np.array_equal(a.evaluate(t)[0], b.evaluate(t)[0])
    rho = a.evaluate(t)[0]
    assert np.abs(rho[:, 0]).max() <= 0.4 + 1e-12 and np.abs(rho[:, 1]).max() <= 0.2 + 1e-12
    assert np.ptp(rho[:, 0]) > 0.2                               # it really moves
    spectrum = np.abs(np.fft.rfft(rho[:, 0]))
    freqs = np.fft.rfftfreq(len(t), t[1] - t[0])
    assert freqs[spectrum.argmax()] < 0.5


def test_hold_and_bad_input():
    rho, drho, ddrho = make_reference("hold", posture=(0.1, -0.2)).evaluate(np.zeros(3))
    np.testing.assert_allclose(rho, [[0.1, -0.2]] * 3)
    assert not drho.any() and not ddrho.any()
    with pytest.raises(ValueError, match="valid references: eq33, quasiperiodic, hold"):
        make_reference("circle")
    with pytest.raises(ValueError, match="bad options"):
        make_reference("eq33", amplitude=2)
