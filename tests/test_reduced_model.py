"""Properties of the analytic reduced model (the oracle itself must be right)."""
import numpy as np
import pytest

import wrist_gym
from wrist_gym.parameters import make_parameters
from wrist_gym.reduced_model import ReducedWristModel
from conftest import rom_grid


@pytest.fixture(params=["paper", "tawe"])
def reference(request, joint):
    return ReducedWristModel(joint, make_parameters(request.param))


def test_mass_matrix_is_symmetric_positive_definite(reference):
    for q in rom_grid(7):
        mass = reference.mass_matrix(q)
        np.testing.assert_allclose(mass, mass.T, atol=1e-15)
        assert np.linalg.eigvalsh(mass)[0] > 0


def test_mdot_minus_2c_is_skew_symmetric(reference):
    rng = np.random.default_rng(0)
    for q in rom_grid(5):
        qd = rng.uniform(-4, 4, size=2)
        skew = reference.mass_matrix_rate(q, qd) - 2 * reference.coriolis_matrix(q, qd)
        np.testing.assert_allclose(skew + skew.T, 0.0, atol=1e-12)


def test_mass_matrix_derivative_matches_finite_differences(reference):
    h = 1e-6
    for q in rom_grid(4):
        exact = reference.mass_matrix_derivatives(q)
        for k in range(2):
            step = np.eye(2)[k] * h
            central = (reference.mass_matrix(q + step) - reference.mass_matrix(q - step)) / (2 * h)
            np.testing.assert_allclose(exact[:, :, k], central, atol=1e-9)


def test_free_motion_conserves_kinetic_energy(joint):
    """No gravity, no input: the kinetic energy is constant (checks the Coriolis terms)."""
    reference = ReducedWristModel(joint, make_parameters("paper", gravity=False))
    q0, dq0 = np.array([0.3, -0.2]), np.array([1.2, -0.9])
    states = reference.simulate(q0, dq0, lambda t, q, dq: np.zeros(2), dt=0.001, steps=500)
    energy = np.array([reference.kinetic_energy(x[:2], x[2:]) for x in states])
    assert np.ptp(states[:, 2:], axis=0).max() > 0.05     # the velocities really changed
    assert np.ptp(energy) < 1e-9 * energy[0]


def test_gravity_torque_is_minus_the_potential_gradient(reference):
    h = 1e-6
    for q in rom_grid(4):
        gradient = [(reference.potential_energy(q + h * e) - reference.potential_energy(q - h * e)) / (2 * h)
                    for e in np.eye(2)]
        np.testing.assert_allclose(reference.gravity_torque(q), -np.array(gradient), atol=1e-7)


def test_variants_agree_at_small_angles():
    """All rotation models coincide to first order (paper Sec. 2.1): M(0) is the same for every joint."""
    params = make_parameters("paper")
    masses = [ReducedWristModel(j, params).mass_matrix(np.zeros(2)) for j in wrist_gym.JOINT_TYPES]
    for mass in masses[1:]:
        np.testing.assert_allclose(mass, masses[0], rtol=1e-12)
    # and they differ at large angles (otherwise the comparison of Sec. 4.2 would be empty)
    q = np.array([1.0, -0.6])
    far = [ReducedWristModel(j, params).mass_matrix(q) for j in wrist_gym.JOINT_TYPES]
    assert np.abs(far[1] - far[2]).max() > 1e-5


@pytest.mark.parametrize("joint", ["ellipsoidal", "fe-rud", "rud-fe", "double-universal"])
@pytest.mark.parametrize("hand", ["paper", "human"])
def test_inverse_dynamics_of_many_states_is_each_states_bitwise(joint, hand):
    """The person's knots come in chunks: ``inverse_dynamics_many`` row by row has the bits of
    ``inverse_dynamics`` (itself M q̈ + C q̇ − g − the passive torque), on both hands and every joint."""
    model = ReducedWristModel(joint, make_parameters(hand=hand, **wrist_gym.COUPLED_PASSIVE_IMPEDANCE)
                              if hand == "human" else make_parameters())
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.uniform(-1.2, 1.2, (64, 2)), rng.uniform(-3, 3, (64, 2)), rng.uniform(-30, 30, (64, 2))
    many = model.inverse_dynamics_many(q, qd, qdd)
    for i in range(len(q)):
        one = model.inverse_dynamics(q[i], qd[i], qdd[i])
        assert np.array_equal(many[i], one)
        expected = (model.mass_matrix(q[i]) @ qdd[i] + model.coriolis_matrix(q[i], qd[i]) @ qd[i]
                    - model.gravity_torque(q[i]) - model.passive_torque(q[i], qd[i]))
        assert np.array_equal(one, expected)
