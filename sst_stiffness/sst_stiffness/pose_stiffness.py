"""Stiffness of one pose on plain floats: deflection, loaded orientation, K (the stiffness node's hot path).

A measured orientation arrives at the drive's rate (500 Hz and more), so nothing
here builds small numpy arrays: the orientation stays a unit quaternion (x, y, z, w)
and a nested 3x3 list, the compliance comes from the library's scalar path
(:class:`sst_stiffness.ComplianceModel`, C(R) of Eq. 37, kept for the last R), and
the loaded orientation Exp(delta phi) R is the quaternion product
q(delta phi) * q(R) (:func:`sst_kinematics.rotations.quaternion_multiply`). The KSI
(Eq. 87) is :func:`sst_stiffness.ksi`, called at the diagnostics rate only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from sst_kinematics.rotations import quaternion_multiply as multiply

from sst_kinematics import SSTDesign

from .indices import ksi
from .kernel import ComplianceModel
from .material import Material

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
Rows = list[list[float]]


def quaternion_rows(q: Sequence[float]) -> Rows:
    """Rotation matrix (nested 3x3 rows) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return [[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]]


def rotvec_quaternion(v: Sequence[float]) -> Quat:
    """Unit quaternion (x, y, z, w) of the rotation vector v (rad): Exp(v)."""
    x, y, z = v
    a = math.sqrt(x * x + y * y + z * z)
    h = 0.5 * a
    s = 0.5 - a * a / 48.0 if a < 1e-6 else math.sin(h) / a
    return (s * x, s * y, s * z, math.cos(h))


def rotate(R: Rows, v: Sequence[float]) -> Vec3:
    """R v for nested rows R and a 3-vector v."""
    return (R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2], R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
            R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2])


def inverse_sym3(c11: float, c22: float, c33: float, c12: float, c13: float, c23: float) -> Rows:
    """Inverse of the symmetric 3x3 matrix with these entries (adjugate / determinant)."""
    a11, a22, a33 = c22 * c33 - c23 * c23, c11 * c33 - c13 * c13, c11 * c22 - c12 * c12
    a12, a13, a23 = c13 * c23 - c12 * c33, c12 * c23 - c13 * c22, c12 * c13 - c11 * c23
    det = c11 * a11 + c12 * a12 + c13 * a13
    return [[a11 / det, a12 / det, a13 / det], [a12 / det, a22 / det, a23 / det], [a13 / det, a23 / det, a33 / det]]


def loaded_orientation(deflection: Sequence[float], q: Sequence[float]) -> Quat:
    """The loaded orientation Exp(delta phi) R as the quaternion product q(delta phi) * q(R) (x, y, z, w)."""
    return multiply(rotvec_quaternion(deflection), q)


@dataclass(frozen=True)
class StiffnessResult:
    """delta phi (rad, base frame), loaded orientation Exp(delta phi) R (x, y, z, w), K = C^-1 (N m/rad) rows."""

    deflection: Vec3
    loaded: Quat
    stiffness: Rows


class StiffnessModel:
    """Compliance of one design and material, with C and K kept for the last orientation."""

    def __init__(self, design: SSTDesign, material: Material) -> None:
        self._design = design
        self._material = material
        self._scalar = ComplianceModel(design, material)
        self._key: Quat | None = None
        self._entries: tuple[float, ...] = ()
        self._K: Rows = []

    def set_design(self, design: SSTDesign) -> None:
        self._design = design
        self._scalar = ComplianceModel(design, self._material)
        self._key = None

    def set_material(self, material: Material) -> None:
        self._material = material
        self._scalar = ComplianceModel(self._design, material)
        self._key = None

    def _compliance(self, q: Quat, R: Rows) -> tuple[tuple[float, ...], Rows]:
        if q != self._key:
            entries = self._scalar.entries(R)  # raises SingularConfigurationError
            K = inverse_sym3(*entries)
            self._key, self._entries, self._K = q, entries, K
        return self._entries, self._K

    def evaluate(self, q: Quat, R: Rows, torque: Sequence[float]) -> StiffnessResult:
        """delta phi = C(R) M_e (Eq. 37) for the torque M_e (N m about O, base frame) at q ~ R.

        Raises:
            SingularConfigurationError: where the model is singular (or C is not finite).
        """
        (c11, c22, c33, c12, c13, c23), K = self._compliance(q, R)
        mx, my, mz = torque
        d = (c11 * mx + c12 * my + c13 * mz, c12 * mx + c22 * my + c23 * mz, c13 * mx + c23 * my + c33 * mz)
        if not all(math.isfinite(x) for x in d):
            from .errors import SingularConfigurationError

            raise SingularConfigurationError("compliance is not finite at this orientation")
        return StiffnessResult(deflection=d, loaded=loaded_orientation(d, q), stiffness=K)

    def ksi(self, R: Rows) -> float:
        """KSI = sigma_min / sigma_max of K at R (Eq. 87)."""
        import numpy as np

        return float(ksi(self._design, np.asarray(R, dtype=float), self._material))
