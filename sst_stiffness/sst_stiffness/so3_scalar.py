"""Plain-float SO(3) helpers (nested 3x3 lists) for the scalar path; :mod:`math` only."""

from __future__ import annotations

import math


def exp_rotvec(x: float, y: float, z: float) -> list[list[float]]:
    """Exp: rotation matrix of the rotation vector (x, y, z) in rad (Rodrigues)."""
    a2 = x * x + y * y + z * z
    if a2 < 1e-16:
        s, c = 1.0 - a2 / 6.0, 0.5 - a2 / 24.0
    else:
        a = math.sqrt(a2)
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a2
    return [[1.0 - c * (y * y + z * z), c * x * y - s * z, c * x * z + s * y],
            [c * x * y + s * z, 1.0 - c * (x * x + z * z), c * y * z - s * x],
            [c * x * z - s * y, c * y * z + s * x, 1.0 - c * (x * x + y * y)]]


def matmul(A, B) -> list[list[float]]:
    """A B for 3x3 nested sequences."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = B
    return [[a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22],
            [a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22],
            [a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22]]


def rotation_angle(R) -> float:
    """Rotation angle of R in [0, pi] rad, accurate near 0."""
    x, y, z = R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]
    return math.atan2(0.5 * math.sqrt(x * x + y * y + z * z), 0.5 * (R[0][0] + R[1][1] + R[2][2] - 1.0))
