"""The nodes' scalar quaternion helpers against the library's matrix formulation."""

import numpy as np
from sst_kinematics.nodes.quat_math import multiply, rotvec_between, to_rotvec

from sst_kinematics import matrix_to_quaternion, matrix_to_rotvec, quaternion_to_matrix, rotvec_to_matrix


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
