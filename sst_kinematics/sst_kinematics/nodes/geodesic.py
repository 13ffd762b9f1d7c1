"""Geodesic (slerp) motion between orientations, for ik_node's interpolation. Pure numpy.

R(s) = Exp(s Log(R1 R0^T)) R0, s in [0, 1]: constant angular velocity about a fixed
axis (base frame), the shortest rotation from R0 to R1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..rotations import matrix_to_rotvec, rotvec_to_matrix


def relative_rotvec(R0: ArrayLike, R1: ArrayLike) -> np.ndarray:
    """Rotation vector (3,) rad, base frame, of R1 R0^T (angle in [0, pi])."""
    R0 = np.asarray(R0, dtype=float)
    return matrix_to_rotvec(np.asarray(R1, dtype=float) @ R0.T)


def geodesic(R0: ArrayLike, R1: ArrayLike, s: ArrayLike) -> np.ndarray:
    """Orientations (..., 3, 3) at fractions s (...) of the geodesic from R0 (3, 3) to R1 (3, 3)."""
    R0 = np.asarray(R0, dtype=float)
    phi = relative_rotvec(R0, R1)
    s = np.asarray(s, dtype=float)
    return rotvec_to_matrix(s[..., None] * phi) @ R0


def geodesic_samples(R0: ArrayLike, R1: ArrayLike, max_step: float) -> np.ndarray:
    """(n, 3, 3) orientations along the geodesic, both ends included, at most ``max_step`` rad apart."""
    angle = float(np.linalg.norm(relative_rotvec(R0, R1)))
    n = max(2, int(np.ceil(angle / max_step)) + 1)
    return geodesic(R0, R1, np.linspace(0.0, 1.0, n))
