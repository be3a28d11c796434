"""Kinematics of every wrist variant against the paper's equations, right after set_angles."""
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import wrist_gym
from wrist_gym import kinematics
from conftest import rom_grid

TOL = 1e-9


def expected_rotation(joint, q1, q2):
    """Eqs. 1-4 written independently with scipy (intrinsic rotations, upper-case axes)."""
    if joint == "ellipsoidal":
        tz = 2 * np.arctan(np.tan(q1 / 2) * np.tan(q2 / 2))          # Eq. 28's θz,0
        return Rotation.from_euler("ZYX", [tz, q1, q2]).as_matrix()
    if joint == "fe-rud":
        return Rotation.from_euler("YX", [q1, q2]).as_matrix()
    if joint == "rud-fe":
        return Rotation.from_euler("XY", [q2, q1]).as_matrix()
    half = Rotation.from_euler("YX", [q1 / 2, q2 / 2])
    return (half * half).as_matrix()


# Eqs. 6-8: r_zθ(z_θ) equals k·sin(q1/2)·sin(q2/2) for the universal joints, 0 for the ellipsoidal joint.
TWIST_COEFFICIENT = {"ellipsoidal": 0.0, "fe-rud": 1.0, "rud-fe": -1.0, "double-universal": 0.5}


def test_rotation_twist_and_centre_match_the_paper(joint):
    wrist = wrist_gym.Wrist(joint)
    semi = wrist.params.semi_axes
    d_inv = np.diag(1.0 / semi**2)
    for q1, q2 in rom_grid():
        wrist.set_angles(q1, q2)
        np.testing.assert_allclose(wrist.angles(), [q1, q2], atol=TOL)
        rotation = wrist.hand_rotation()
        np.testing.assert_allclose(rotation, expected_rotation(joint, q1, q2), atol=TOL)
        theta_x, theta_y, theta_z = kinematics.zyx_angles(rotation)
        assert wrist.twist() == pytest.approx(theta_z, abs=TOL)
        r_twist = kinematics.twist_constraint_eq5(theta_x, theta_y, theta_z)
        assert r_twist == pytest.approx(TWIST_COEFFICIENT[joint] * np.sin(q1 / 2) * np.sin(q2 / 2), abs=TOL)
        qd = wrist.centre()
        # Eq. 9: the contact point is on the ellipsoid; Eq. 11: its normal is the fixed z axis.
        assert qd @ rotation @ d_inv @ rotation.T @ qd - 1.0 == pytest.approx(0.0, abs=TOL)
        normal = rotation @ (2 * d_inv @ rotation.T @ qd)
        np.testing.assert_allclose(normal[:2], 0.0, atol=TOL * np.linalg.norm(normal))
        if joint == "ellipsoidal":
            assert wrist.twist() == pytest.approx(2 * np.arctan(np.tan(q1 / 2) * np.tan(q2 / 2)), abs=TOL)
            c0, kc = wrist.params.c0, wrist.params.kc
            np.testing.assert_allclose(qd, kinematics.centre_eq28(q1, q2, c0, kc), atol=TOL)
        assert wrist.twist_residual() == pytest.approx(r_twist, abs=TOL)


def test_set_angles_puts_every_coordinate_on_the_constraints(joint):
    wrist = wrist_gym.Wrist(joint)
    rng = np.random.default_rng(3)
    for q1, q2 in rom_grid(5):
        dq = rng.uniform(-3, 3, size=2)
        wrist.set_angles(q1, q2, *dq)
        equality = wrist.data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert np.abs(wrist.data.efc_pos[equality]).max() < TOL
        assert np.abs(wrist.data.efc_vel[equality]).max() < 1e-9 * (1 + np.abs(dq).max())
        np.testing.assert_allclose(wrist.velocities(), dq, atol=1e-10)


def test_centre_velocity_matches_finite_differences(joint):
    """The analytic q̇_d (used by the reduced dynamics) against MuJoCo's centre velocity after set_angles."""
    wrist = wrist_gym.Wrist(joint)
    reference = wrist.reference_model()
    for q1, q2 in rom_grid(4):
        dq = np.array([0.7, -0.4])
        wrist.set_angles(q1, q2, *dq)
        rotation, j_omega = kinematics.rotation_and_angular_jacobian(joint, np.array([q1, q2]))
        analytic = kinematics.centre_velocity_jacobian(rotation, j_omega, wrist.params.semi_axes) @ dq
        slides = [wrist.model.joint(n).dofadr[0] for n in ("centre_x", "centre_y", "centre_z")]
        np.testing.assert_allclose(wrist.data.qvel[slides], analytic, atol=1e-10)
        assert reference.jacobians(np.array([q1, q2]))[1].shape == (3, 2)


def test_swing_chain_is_regular_over_the_rom():
    """x-y-x with x3 = x1 (the no-twist body) is not singular at neutral nor anywhere in the ROM."""
    wrist = wrist_gym.Wrist("ellipsoidal")
    m, d = wrist.model, wrist.data
    body = m.body("swing").id
    dofs = [m.joint(n).dofadr[0] for n in ("swing_a", "swing_b", "swing_a3")]
    smallest = np.inf
    for q1, q2 in rom_grid():
        wrist.set_angles(q1, q2)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jacp, jacr, body)
        # angular velocity per (ȧ, ḃ) with ȧ3 = ȧ
        reduced = np.stack([jacr[:, dofs[0]] + jacr[:, dofs[2]], jacr[:, dofs[1]]], axis=1)
        smallest = min(smallest, np.linalg.svd(reduced, compute_uv=False)[-1])
    assert smallest > 0.5
