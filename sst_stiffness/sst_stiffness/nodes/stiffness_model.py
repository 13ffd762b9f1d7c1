"""The per-message library calls of the stiffness node: C(R) once per orientation, then delta phi and K.

A node receives the same orientation many times (a drive at rest publishes at
its full rate), so the compliance of the last orientation is kept and reused;
everything else is the library: its scalar fast path
(:class:`sst_stiffness.ComplianceModel`) and :func:`sst_stiffness.ksi` (Eq. 87).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sst_kinematics import SSTDesign

from ..errors import SingularConfigurationError
from ..indices import ksi
from ..kernel import ComplianceModel
from ..material import Material


@dataclass(frozen=True)
class StiffnessResult:
    """delta phi (3,) rad (base frame), C (3, 3) rad/(N m), K = C^-1 (3, 3) N m/rad."""

    deflection: np.ndarray
    compliance: np.ndarray
    stiffness: np.ndarray


class StiffnessModel:
    """Compliance of one design and material with a one-entry cache keyed by R."""

    def __init__(self, design: SSTDesign, material: Material) -> None:
        self._design = design
        self._material = material
        self._scalar = None
        self._key: bytes | None = None
        self._C: np.ndarray | None = None
        self._K: np.ndarray | None = None

    def set_design(self, design: SSTDesign) -> None:
        self._design = design
        self._key = self._scalar = None

    def set_material(self, material: Material) -> None:
        self._material = material
        self._key = self._scalar = None

    def _compliance(self, R: np.ndarray) -> np.ndarray:
        if self._scalar is None:
            self._scalar = ComplianceModel(self._design, self._material)
        return np.array(self._scalar.compliance(R), dtype=float)

    def compliance(self, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C, K) at R (3, 3). Raises SingularConfigurationError where the model is singular."""
        key = np.ascontiguousarray(R, dtype=float).tobytes()
        if key != self._key:
            C = self._compliance(R)
            if not np.all(np.isfinite(C)):
                raise SingularConfigurationError("compliance is not finite at this orientation")
            K = np.linalg.inv(C)
            self._key, self._C, self._K = key, C, K
        return self._C, self._K

    def evaluate(self, R: np.ndarray, torque: np.ndarray) -> StiffnessResult:
        """delta phi = C(R) M_e (Eq. 37) for the torque M_e (3,) N m about O, base frame."""
        C, K = self.compliance(R)
        return StiffnessResult(deflection=C @ np.asarray(torque, dtype=float), compliance=C, stiffness=K)

    def ksi(self, R: np.ndarray) -> float:
        """KSI = sigma_min / sigma_max of K at R (Eq. 87)."""
        return float(ksi(self._design, R, self._material))
