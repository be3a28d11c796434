"""Closed-form wrist kinematics of the ellipsoidal-joint paper [Wang2020] and of the universal-joint variants.

All functions take the generalized coordinates ``q = (q1, q2) = (FE, RUD)`` in radians and return
quantities in the fixed frame (see :mod:`wrist_gym.parameters`). They are written with plain numpy
arithmetic (no ``abs``, ``conj`` or ``linalg``) so that they also accept complex input: the reduced
dynamics differentiates them a second time by the complex-step method, which is exact to round-off.

Rotation models ([Wang2020] Eqs. 1-4):

=====================  ==============================================  ====================
joint                  hand rotation R(q)                              constraint (Eq.)
=====================  ==============================================  ====================
``ellipsoidal``        Rz(θz) Ry(q1) Rx(q2), tan(θz/2)=tan(q1/2)tan(q2/2)  Eq. 5 (no twist)
``fe-rud``             Ry(q1) Rx(q2)                                   Eq. 2 / 6
``rud-fe``             Rx(q2) Ry(q1)                                   Eq. 3 / 7
``double-universal``   Ry(q1/2) Rx(q2/2) Ry(q1/2) Rx(q2/2)             Eq. 4 / 8
=====================  ==============================================  ====================

Translation (Eqs. 9-11): the fixed origin O lies on the hand's ellipsoid and the surface normal there is
the fixed ``z`` axis. The ellipsoid centre is then ``q_d = R D Rᵀ ẑ / sqrt(ẑᵀ R D Rᵀ ẑ)`` with
``D = diag(ca², cb², cc²)`` (the point of an ellipsoid whose normal is ν is ``D ν / sqrt(νᵀ D ν)``);
:func:`centre_eq28` is the paper's own expanded form for the spheroid, used as an independent check.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .parameters import JOINT_TYPES

if TYPE_CHECKING:
    from typing import Any

    import numpy.typing as npt

_E = np.eye(3)


def check_joint(joint: str) -> str:
    """``joint`` if it is a joint model of :data:`wrist_gym.parameters.JOINT_TYPES`.

    :param joint: the joint's name.
    :returns: ``joint``.
    :raises ValueError: for an unknown joint.
    """
    if joint not in JOINT_TYPES:
        raise ValueError(f"unknown joint {joint!r}; valid joints: {', '.join(JOINT_TYPES)}")
    return joint


def elementary_rotation(axis: int, angle: complex) -> np.ndarray:
    """Rotation matrix about fixed axis 0 (x), 1 (y) or 2 (z) by ``angle`` (rad); complex-safe.

    :param axis: 0, 1 or 2.
    :param angle: the angle, rad (real or complex).
    :returns: the (3, 3) matrix.
    """
    c, s = np.cos(angle), np.sin(angle)
    if isinstance(c, np.generic):           # one angle: plain 1 and 0 (the same entries, no *_like arrays)
        one, zero = 1.0, 0.0
    else:
        one, zero = np.ones_like(c), np.zeros_like(c)
    if axis == 0:
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == 1:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.array(rows)


def twist_eq5(q1: npt.ArrayLike, q2: npt.ArrayLike) -> np.ndarray:
    """θz satisfying the quaternion constraint Eq. 5 for θy = q1, θx = q2 (Eq. 28's θz,0), rad.

    :param q1: FE, rad.
    :param q2: RUD, rad.
    :returns: θz, rad.
    """
    return 2.0 * np.arctan(np.tan(q1 / 2.0) * np.tan(q2 / 2.0))


def twist_eq5_gradient(q1: npt.ArrayLike, q2: npt.ArrayLike) -> np.ndarray:
    """∂θz/∂(q1, q2) of :func:`twist_eq5`.

    :param q1: FE, rad.
    :param q2: RUD, rad.
    :returns: the two partial derivatives.
    """
    t1, t2 = np.tan(q1 / 2.0), np.tan(q2 / 2.0)
    denom = 1.0 + (t1 * t2) ** 2
    return np.array([(1.0 + t1 * t1) * t2 / denom, (1.0 + t2 * t2) * t1 / denom])


#: ∂q1/∂q and ∂q2/∂q (read-only: :func:`rotation_factors` hands them out)
_E1, _E2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
_E1.flags.writeable = _E2.flags.writeable = False


def rotation_factors(joint: str, q: npt.ArrayLike, gradients: bool = True) -> list[tuple[int, Any, Any]]:
    """The hand rotation as a product of elementary rotations.

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q: (q1, q2) = (FE, RUD), rad.
    :param gradients: False: the ellipsoid's ∂θz/∂q is not computed (None in its place; the rotation alone).
    :returns: [(axis, angle, ∂angle/∂q), ...], left to right.
    """
    q1, q2 = q[0], q[1]
    e1, e2 = _E1, _E2
    if joint == "ellipsoidal":
        return [(2, twist_eq5(q1, q2), twist_eq5_gradient(q1, q2) if gradients else None), (1, q1, e1), (0, q2, e2)]
    if joint == "fe-rud":
        return [(1, q1, e1), (0, q2, e2)]
    if joint == "rud-fe":
        return [(0, q2, e2), (1, q1, e1)]
    if joint == "double-universal":
        return [(1, q1 / 2, e1 / 2), (0, q2 / 2, e2 / 2), (1, q1 / 2, e1 / 2), (0, q2 / 2, e2 / 2)]
    check_joint(joint)
    raise AssertionError("unreachable")


def rotation_and_angular_jacobian(joint: str, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Hand rotation R and the world-frame angular-velocity Jacobian J_ω: ω = J_ω q̇.

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q: (q1, q2) = (FE, RUD), rad.
    :returns: R (3, 3) and J_ω (3, 2).
    """
    rotation = np.eye(3, dtype=np.result_type(q[0], q[1], float))
    jacobian = np.zeros((3, 2), dtype=rotation.dtype)
    for axis, angle, gradient in rotation_factors(joint, q):
        jacobian = jacobian + rotation[:, axis, None] * gradient      # np.outer's product
        rotation = rotation @ elementary_rotation(axis, angle)
    return rotation, jacobian


def hand_rotation(joint: str, q: npt.ArrayLike) -> np.ndarray:
    """Hand orientation in the fixed frame for the given joint model.

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q: (q1, q2) = (FE, RUD), rad.
    :returns: R (3, 3), the bits of :func:`rotation_and_angular_jacobian`'s R (the same products, no J_ω).
    """
    rotation = np.eye(3, dtype=np.result_type(q[0], q[1], float))
    for axis, angle, _ in rotation_factors(joint, q, gradients=False):
        rotation = rotation @ elementary_rotation(axis, angle)
    return rotation


def zyx_angles(rotation: npt.ArrayLike) -> np.ndarray:
    """(θx, θy, θz) with R = Rz(θz) Ry(θy) Rx(θx) (Eq. 1), real rotation matrices only.

    :param rotation: one R (3, 3) or a stack (..., 3, 3).
    :returns: (3,) for one R, (..., 3) for a stack.
    """
    rotation = np.asarray(rotation)
    theta_y = -np.arcsin(np.clip(rotation[..., 2, 0], -1.0, 1.0))
    theta_x = np.arctan2(rotation[..., 2, 1], rotation[..., 2, 2])
    theta_z = np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0])
    return np.stack([theta_x, theta_y, theta_z], axis=-1)


def twist_constraint_eq5(theta_x: npt.ArrayLike, theta_y: npt.ArrayLike, theta_z: npt.ArrayLike) -> np.ndarray:
    """r_zθ of Eq. 5: the forearm-axis (z) component of the hand's rotation quaternion.

    :param theta_x: θx, rad.
    :param theta_y: θy, rad.
    :param theta_z: θz, rad.
    :returns: r_zθ (zero on the ellipsoidal joint's constraint).
    """
    return (np.cos(theta_z / 2) * np.sin(theta_x / 2) * np.sin(theta_y / 2)
            - np.cos(theta_x / 2) * np.cos(theta_y / 2) * np.sin(theta_z / 2))


def cross_columns(columns: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
    """ω_k × v for each column ω_k of a (3, n) array; complex-safe.

    :param columns: the (3, n) array.
    :param v: the vector (3,).
    :returns: the (3, n) cross products.
    """
    return np.array([columns[1] * v[2] - columns[2] * v[1],
                     columns[2] * v[0] - columns[0] * v[2],
                     columns[0] * v[1] - columns[1] * v[0]])


def centre_from_rotation(rotation: npt.ArrayLike, semi_axes: npt.ArrayLike) -> np.ndarray:
    """Ellipsoid centre q_d in the fixed frame satisfying Eqs. 9 and 11 for the hand rotation R.

    :param rotation: R (3, 3).
    :param semi_axes: the ellipsoid's semi-axes (3,), m.
    :returns: q_d (3,), m.
    """
    d = np.asarray(semi_axes) ** 2
    w = rotation[2, :]                  # Rᵀ ẑ: the fixed z axis in the hand frame
    dw = d * w
    return rotation @ dw / np.sqrt(w @ dw)


def centre_velocity_jacobian(rotation: npt.ArrayLike, angular_jacobian: npt.ArrayLike,
                             semi_axes: npt.ArrayLike) -> np.ndarray:
    """∂q_d/∂q (3, 2) given R and J_ω (world frame), from differentiating :func:`centre_from_rotation`.

    With w = Rᵀẑ and s = sqrt(wᵀDw): q̇_d = ω×(R D w)/s + R D ẇ/s − R D w (wᵀD ẇ)/s³, ẇ = −Rᵀ(ω×ẑ).

    :param rotation: R (3, 3).
    :param angular_jacobian: J_ω (3, 2).
    :param semi_axes: the ellipsoid's semi-axes (3,), m.
    :returns: ∂q_d/∂q (3, 2), m/rad.
    """
    d = np.asarray(semi_axes) ** 2
    w = rotation[2, :]
    dw = d * w
    s2 = w @ dw
    s = np.sqrt(s2)
    omega = angular_jacobian
    omega_cross_z = np.array([omega[1], -omega[0], np.zeros_like(omega[0])])
    w_dot = -rotation.T @ omega_cross_z                       # (3, 2)
    r_dw = rotation @ dw
    return (cross_columns(omega, r_dw) / s + rotation @ (d[:, None] * w_dot) / s
            - r_dw[:, None] * (dw @ w_dot) / (s2 * s))                # np.outer's product


def centre(joint: str, q: npt.ArrayLike, semi_axes: npt.ArrayLike) -> np.ndarray:
    """Ellipsoid centre q_d in the fixed frame (Eqs. 9-11; Eq. 28 for the ellipsoidal joint).

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q: (q1, q2) = (FE, RUD), rad.
    :param semi_axes: the ellipsoid's semi-axes (3,), m.
    :returns: q_d (3,), m.
    """
    return centre_from_rotation(hand_rotation(joint, q), semi_axes)


def centre_eq28(q1: npt.ArrayLike, q2: npt.ArrayLike, c0: float, kc: float) -> np.ndarray:
    """The paper's explicit fixed point q_d,0 of Eq. 28 (ellipsoidal joint, ca = cc = c0, cb = kc·c0).

    :param q1: FE, rad.
    :param q2: RUD, rad.
    :param c0: the semi-axes ca = cc, m.
    :param kc: cb / c0.
    :returns: q_d,0 (3,), m.
    """
    tz = twist_eq5(q1, q2)
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    k2 = kc**2
    cd0 = np.sqrt(-k2 * c2**2 * c1**2 + k2 * c1**2 + c2**2 * c1**2 - c1**2 + 1)
    cdx = -(c0 * c1 * (k2 - 1) * (np.cos(tz) * s1 * c2**2 + s2 * np.sin(tz) * c2 - np.cos(tz) * s1))
    cdy = c0 * c1 * (k2 - 1) * (np.cos(tz) * s2 * c2 - s1 * np.sin(tz) * c2**2 + np.sin(tz) * s1)
    cdz = c0 * np.sqrt(k2 * s2**2 - k2 * s2**2 * s1**2 + s2**2 * s1**2 - s2**2 + 1)
    return np.array([cdx / cd0, cdy / cd0, cdz])


# --- stacks of rotations and MuJoCo's conversions (real input only) -------------------------------------
def elementary_rotations(axis: int, angle: npt.ArrayLike) -> np.ndarray:
    """Elementary rotations about x (0), y (1), z (2) by each of ``angle`` (rad).

    :param axis: 0, 1 or 2.
    :param angle: the angles (...), rad.
    :returns: (..., 3, 3).
    """
    angle = np.asarray(angle, float)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def hand_rotations(joint: str, q1: npt.ArrayLike, q2: npt.ArrayLike) -> np.ndarray:
    """Hand rotations R_j(q) of a joint variant (Eqs. 1-4), vectorised over samples.

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q1: FE per sample (N,), rad.
    :param q2: RUD per sample (N,), rad.
    :returns: (N, 3, 3).
    """
    rot = elementary_rotations
    if joint == "ellipsoidal":
        return rot(2, twist_eq5(q1, q2)) @ rot(1, q1) @ rot(0, q2)
    if joint == "fe-rud":
        return rot(1, q1) @ rot(0, q2)
    if joint == "rud-fe":
        return rot(0, q2) @ rot(1, q1)
    if joint == "double-universal":
        half = rot(1, q1 / 2) @ rot(0, q2 / 2)
        return half @ half
    check_joint(joint)
    raise AssertionError("unreachable")


def small_rotation_vectors(rotation: np.ndarray) -> np.ndarray:
    """The rotation vectors of small rotations, from their skew part (vee of (A − Aᵀ)/2).

    :param rotation: the rotations (N, 3, 3).
    :returns: (N, 3), rad.
    """
    a = rotation
    return 0.5 * np.stack([a[:, 2, 1] - a[:, 1, 2], a[:, 0, 2] - a[:, 2, 0], a[:, 1, 0] - a[:, 0, 1]], axis=1)


def nearest_rotations(matrix: np.ndarray) -> np.ndarray:
    """The rotations nearest (Frobenius) to each matrix of a stack, by SVD.

    :param matrix: the matrices (N, 3, 3).
    :returns: the rotations (N, 3, 3).
    """
    u, _, vt = np.linalg.svd(matrix)
    fix = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= fix[:, None]
    return u @ vt


def rotation_from_vector(vector: npt.ArrayLike) -> np.ndarray:
    """The rotation about ``vector``'s direction by its norm (rad), through MuJoCo's quaternion.

    :param vector: the rotation vector (3,), rad.
    :returns: the (3, 3) rotation.
    """
    vector = np.asarray(vector, float)
    angle = np.linalg.norm(vector)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, vector / (angle or 1.0), angle)
    return quat_to_matrix(quat)


def quat_to_matrix(quat: npt.ArrayLike) -> np.ndarray:
    """The rotation of a unit quaternion (w, x, y, z), MuJoCo's convention.

    :param quat: the quaternion (4,).
    :returns: the (3, 3) rotation.
    """
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, float))
    return out.reshape(3, 3)


def matrix_to_quat(matrix: npt.ArrayLike) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation, MuJoCo's convention.

    :param matrix: the (3, 3) rotation.
    :returns: the quaternion (4,).
    """
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(matrix, float).ravel())
    return quat


# --- many postures at once ------------------------------------------------------------------------------
# The functions below repeat the one-posture functions' IEEE operations row by row over a leading axis of n
# postures (elementwise ufuncs, and matmul stacks whose items are the one-posture products), so each row has
# the bits of the one-posture call; ``x ** 2`` of a scalar (libm pow) is taken element by element.
def _scalar_square(values):
    """``v ** 2`` of each element as of a numpy scalar (libm pow for real, numpy's scalar power for complex)."""
    return np.array([v ** 2 for v in values], dtype=values.dtype) if len(values) else values.copy()


def _scalar_mul(x, y):
    """``x * y`` elementwise as numpy's scalars multiply: for complex values the schoolbook product (numpy's
    complex arrays may fuse its multiply-adds, its complex scalars do not); real values as they are."""
    if not (np.iscomplexobj(x) or np.iscomplexobj(y)):
        return x * y
    x, y = np.asarray(x), np.asarray(y)
    xr, xi, yr, yi = x.real, x.imag if np.iscomplexobj(x) else np.zeros_like(x), y.real, \
        y.imag if np.iscomplexobj(y) else np.zeros_like(y)
    out = np.empty(np.broadcast_shapes(x.shape, y.shape), complex)
    out.real = xr * yr - xi * yi
    out.imag = xr * yi + xi * yr
    return out


def _mv(matrices, vectors):
    """``matrices[i] @ vectors[i]`` for a stack: (n, a, b) @ (n, b) -> (n, a)."""
    return np.matmul(matrices, vectors[..., None])[..., 0]


def _elementary_rotations(axis, angles):
    """:func:`elementary_rotation` of each angle of an (n,) array: (n, 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3), dtype=c.dtype)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]          # the plane rotated; the axis itself keeps 1
    out[:, axis, axis] = 1.0
    out[:, i, i], out[:, j, j] = c, c
    out[:, i, j], out[:, j, i] = -s, s
    return out


def rotations_and_angular_jacobians(joint: str, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rotation_and_angular_jacobian` of n postures, row by row the same bits.

    :param joint: the joint model, one of :data:`wrist_gym.parameters.JOINT_TYPES`.
    :param q: (n, 2) postures (FE, RUD), rad (real or complex).
    :returns: R (n, 3, 3) and J_ω (n, 3, 2).
    """
    q = np.asarray(q)
    n = len(q)
    dtype = np.result_type(q.dtype, float)
    rotation = np.broadcast_to(np.eye(3, dtype=dtype), (n, 3, 3))
    jacobian = np.zeros((n, 3, 2), dtype=dtype)
    q1, q2 = q[:, 0], q[:, 1]
    if joint == "ellipsoidal":             # twist_eq5 and its gradient: scalar products in the one-posture call
        t1, t2 = np.tan(q1 / 2.0), np.tan(q2 / 2.0)
        twist = _scalar_mul(2.0, np.arctan(_scalar_mul(t1, t2)))
        denom = 1.0 + _scalar_square(_scalar_mul(t1, t2))
        gradient = np.stack([_scalar_mul(1.0 + _scalar_mul(t1, t1), t2) / denom,
                             _scalar_mul(1.0 + _scalar_mul(t2, t2), t1) / denom], axis=-1)
        factors = [(2, twist, gradient[:, None, :]), (1, q1, _E1), (0, q2, _E2)]
    elif joint == "fe-rud":
        factors = [(1, q1, _E1), (0, q2, _E2)]
    elif joint == "rud-fe":
        factors = [(0, q2, _E2), (1, q1, _E1)]
    elif joint == "double-universal":
        factors = [(1, q1 / 2, _E1 / 2), (0, q2 / 2, _E2 / 2), (1, q1 / 2, _E1 / 2), (0, q2 / 2, _E2 / 2)]
    else:
        check_joint(joint)
        raise AssertionError("unreachable")
    for axis, angle, gradient in factors:
        jacobian = jacobian + rotation[:, :, axis, None] * gradient
        rotation = rotation @ _elementary_rotations(axis, angle)
    return rotation, jacobian


def cross_columns_many(columns: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
    """:func:`cross_columns` of a stack: (n, 3, m) columns and (n, 3) vectors.

    :param columns: the (n, 3, m) arrays.
    :param v: the (n, 3) vectors.
    :returns: the (n, 3, m) cross products.
    """
    v = v[:, :, None]
    return np.stack([columns[:, 1] * v[:, 2] - columns[:, 2] * v[:, 1],
                     columns[:, 2] * v[:, 0] - columns[:, 0] * v[:, 2],
                     columns[:, 0] * v[:, 1] - columns[:, 1] * v[:, 0]], axis=1)


def centre_velocity_jacobians(rotation: npt.ArrayLike, angular_jacobian: npt.ArrayLike,
                              semi_axes: npt.ArrayLike) -> np.ndarray:
    """:func:`centre_velocity_jacobian` of a stack, row by row the same bits.

    :param rotation: R (n, 3, 3).
    :param angular_jacobian: J_ω (n, 3, 2).
    :param semi_axes: the ellipsoid's semi-axes (3,), m.
    :returns: ∂q_d/∂q (n, 3, 2), m/rad.
    """
    d = np.asarray(semi_axes) ** 2
    w = rotation[:, 2, :]
    dw = d * w
    s2 = np.matmul(w[:, None, :], dw[:, :, None])[:, 0, 0]
    s = np.sqrt(s2)[:, None, None]
    omega = angular_jacobian
    omega_cross_z = np.stack([omega[:, 1], -omega[:, 0], np.zeros_like(omega[:, 0])], axis=1)
    w_dot = -np.swapaxes(rotation, 1, 2) @ omega_cross_z
    r_dw = _mv(rotation, dw)
    return (cross_columns_many(omega, r_dw) / s + rotation @ (d[:, None] * w_dot) / s
            - r_dw[:, :, None] * np.matmul(dw[:, None, :], w_dot) / _scalar_mul(s2[:, None, None], s))
