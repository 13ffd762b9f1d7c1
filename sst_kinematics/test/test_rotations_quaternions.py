"""The SO(3) formulas of sst_kinematics.rotations against independent constructions.

Each formula has one implementation (component-wise, floats or arrays); these tests check it
against a second derivation written here: elementary rotation matrices, Rodrigues' formula from
axis and angle, the matrix product, known quaternions of half turns.
"""

import math

import numpy as np
import pytest
from sst_kinematics.array_ns import SCALAR
from sst_kinematics.rotations import (
    quaternion_columns,
    quaternion_from_columns,
    quaternion_multiply,
    quaternion_to_rotvec,
    rotation_angle,
    rotvec_between,
    rotvec_matrix,
)

from sst_kinematics import (
    matrix_to_quaternion,
    matrix_to_rotvec,
    quaternion_to_matrix,
    rotation_zyz,
    rotvec_to_matrix,
)

multiply = quaternion_multiply


def to_rotvec(q):
    return quaternion_to_rotvec(SCALAR, *q)


def _rodrigues(axis, angle):
    """R = cos a I + sin a [k]x + (1 - cos a) k k^T (second derivation, from axis and angle)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return math.cos(angle) * np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * np.outer(k, k)


def _axis_angle_cases(n=50, seed=8):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    angles = np.concatenate([rng.uniform(0.0, math.pi, n - 4), [0.0, 1e-9, math.pi - 1e-9, math.pi]])
    return axes, angles


def test_quaternion_columns_is_rodrigues():
    for axis, a in zip(*_axis_angle_cases()):
        k = axis / np.linalg.norm(axis)
        x, y, z = math.sin(a / 2) * k
        w = math.cos(a / 2)
        for scale in (1.0, 0.3, 7.0):  # any non-zero quaternion: s = 2 / |q|^2
            q = (scale * x, scale * y, scale * z, scale * w)
            cols = quaternion_columns(*q, 2.0 / sum(c * c for c in q))
            np.testing.assert_allclose(np.array(cols).T, _rodrigues(axis, a), atol=1e-14)
        np.testing.assert_allclose(quaternion_to_matrix([x, y, z, w]), _rodrigues(axis, a), atol=1e-14)


@pytest.mark.parametrize("axis, q", [((1, 0, 0), (1.0, 0.0, 0.0, 0.0)), ((0, 1, 0), (0.0, 1.0, 0.0, 0.0)),
                                     ((0, 0, 1), (0.0, 0.0, 1.0, 0.0)), ((1, 1, 0), (0.5**0.5, 0.5**0.5, 0.0, 0.0))])
def test_quaternion_from_columns_half_turns(axis, q):
    """Half turns exercise the x, y and z branches of Shepperd's method (the trace is -1 there)."""
    R = _rodrigues(axis, math.pi)
    got = quaternion_from_columns(SCALAR, tuple(R[:, 0]), tuple(R[:, 1]), tuple(R[:, 2]))
    assert np.allclose(got, q, atol=1e-12) or np.allclose(got, -np.array(q), atol=1e-12)
    np.testing.assert_allclose(np.abs(matrix_to_quaternion(R)), np.abs(q), atol=1e-12)


def test_quaternion_from_columns_recovers_axis_angle():
    for axis, a in zip(*_axis_angle_cases(seed=9)):
        R = _rodrigues(axis, a)
        k = axis / np.linalg.norm(axis)
        want = np.append(math.sin(a / 2) * k, math.cos(a / 2))  # w >= 0 for a in [0, pi]
        got = quaternion_from_columns(SCALAR, tuple(R[:, 0]), tuple(R[:, 1]), tuple(R[:, 2]))
        if a < math.pi - 1e-6:
            np.testing.assert_allclose(got, want, atol=1e-12)
        np.testing.assert_allclose(matrix_to_quaternion(R), got, atol=1e-12)


def test_quaternion_from_columns_batch_takes_each_poses_own_branch():
    """Batches mixing Shepperd branches (each pose of its own largest diagonal term) give every pose its
    axis-angle quaternion to 1e-15, as one pose alone does: a small turn about x (trace largest) beside
    turns where m00, m11 or m22 is largest; tiny angles are where a wrong branch loses digits."""
    cases = [((1, 0, 0), 1e-7), ((1, 0, 0), 2.5), ((0, 1, 0), 2.7), ((0, 0, 1), 2.9), ((1, 0.2, 0), 3e-8),
             ((1, 1e-6, 0), 2.5), ((1e-6, 0, 1), 2.9)]
    for pick in ([0, 1], [4, 1], [0, 2], [0, 3], [1, 2, 3], [0, 1, 2, 3, 4], [5, 2], [5, 6], [2, 6]):
        sub = [cases[i] for i in pick]
        R = np.stack([_rodrigues(ax, a) for ax, a in sub])
        got = matrix_to_quaternion(R)
        for row, (ax, a) in zip(got, sub):
            k = np.asarray(ax, dtype=float) / np.linalg.norm(ax)
            np.testing.assert_allclose(row, np.append(math.sin(a / 2) * k, math.cos(a / 2)), rtol=0, atol=1e-15)


def test_rotation_zyz_is_the_product_of_elementary_rotations():
    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])

    def ry(a):
        return np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])

    rng = np.random.default_rng(3)
    for th, ph, ps in rng.uniform(-3.0, 3.0, size=(30, 3)):
        np.testing.assert_allclose(rotation_zyz(th, ph, ps), rz(th) @ ry(ph) @ rz(ps), atol=1e-14)


def test_exp_and_log_against_axis_angle():
    for axis, a in zip(*_axis_angle_cases(seed=10)):
        k = axis / np.linalg.norm(axis)
        R = _rodrigues(axis, a)
        np.testing.assert_allclose(rotvec_to_matrix(a * k), R, atol=1e-14)
        np.testing.assert_allclose(rotvec_matrix(*(a * k)), R, atol=1e-14)
        assert abs(rotation_angle(R.tolist()) - a) < 1e-7
        if 1e-6 < a < math.pi - 1e-6:
            np.testing.assert_allclose(matrix_to_rotvec(R), a * k, atol=1e-10)
            q = np.append(math.sin(a / 2) * k, math.cos(a / 2))
            np.testing.assert_allclose(to_rotvec(q), a * k, atol=1e-12)


def test_against_matrices():
    rng = np.random.default_rng(4)
    for _ in range(200):
        a = rng.normal(size=4)
        b = rng.normal(size=4)
        a /= np.linalg.norm(a)
        b /= np.linalg.norm(b)
        Ra, Rb = quaternion_to_matrix(a), quaternion_to_matrix(b)
        assert np.allclose(quaternion_to_matrix(np.array(multiply(a, b))), Ra @ Rb, atol=1e-12)
        phi = np.array(rotvec_between(a, b))
        assert np.allclose(rotvec_to_matrix(phi) @ Ra, Rb, atol=1e-12)
        assert np.allclose(phi, matrix_to_rotvec(Rb @ Ra.T), atol=1e-9)


def test_small_and_half_turn_angles():
    q = matrix_to_quaternion(rotvec_to_matrix([1e-9, -2e-9, 0.5e-9]))
    assert np.allclose(to_rotvec(q), [1e-9, -2e-9, 0.5e-9], atol=1e-18, rtol=1e-6)
    assert np.allclose(to_rotvec((0.0, 0.0, 1.0, 0.0)), [0.0, 0.0, np.pi])
    assert np.allclose(to_rotvec((0.0, 0.0, -0.6, -0.8)), to_rotvec((0.0, 0.0, 0.6, 0.8)))
    # below |q_v| = 1e-12 the series Log(q) = 2 q_v / w (the angle 2 atan2(|q_v|, w) ~ 2 |q_v| / w)
    np.testing.assert_allclose(to_rotvec((1e-13, -2e-13, 0.5e-13, 1.0)), [2e-13, -4e-13, 1e-13], rtol=1e-12)
    np.testing.assert_allclose(matrix_to_rotvec(rotvec_to_matrix([3e-13, 0.0, -1e-13])), [3e-13, 0.0, -1e-13],
                               rtol=1e-3, atol=1e-16)
