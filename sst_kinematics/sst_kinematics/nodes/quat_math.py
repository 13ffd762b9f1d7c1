"""Unit-quaternion arithmetic on plain float tuples (x, y, z, w), for the per-message paths of the nodes.

numpy costs tens of microseconds per call on 4-vectors; these are a few. Same
conventions as :mod:`sst_kinematics.rotations` (ROS order, Hamilton product).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Quat = tuple[float, float, float, float]


def multiply(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product a * b (the rotation b first, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def conjugate(q: Sequence[float]) -> Quat:
    """The inverse rotation of a unit quaternion."""
    x, y, z, w = q
    return (-x, -y, -z, w)


def to_rotvec(q: Sequence[float]) -> tuple[float, float, float]:
    """Rotation vector (rad, angle in [0, pi]) of a unit quaternion (the Log map)."""
    x, y, z, w = q
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        k = 2.0 / w if w > 0.0 else 2.0
    else:
        k = 2.0 * math.atan2(n, w) / n
    return (x * k, y * k, z * k)


def rotvec_between(q_from: Sequence[float], q_to: Sequence[float]) -> tuple[float, float, float]:
    """phi (rad, base frame) with R_to = Exp(phi) R_from: Log(q_to * conj(q_from))."""
    return to_rotvec(multiply(q_to, conjugate(q_from)))
