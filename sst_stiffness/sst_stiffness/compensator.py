"""Per-target deflection compensation (the compensator node's library call), every failure mode one exception.

:class:`Compensator` solves Exp(C(R_cmd) M_e) R_cmd = R_target with the library's
scalar fixed-point path (:meth:`sst_stiffness.ComplianceModel.compensate`, fast for
the small deflections of a real load) and, if that does not converge (a large
load), with :func:`sst_stiffness.compensate` (Newton on SO(3)). No solution,
an unreachable one, a singular configuration or a non-rotation result raise
:class:`CompensationError`: the node then publishes nothing.
"""

from __future__ import annotations

import numpy as np

from sst_kinematics import SSTDesign, inverse_kinematics

from .compensation import compensate
from .kernel import ComplianceModel
from .material import Material

TOLERANCE = 1e-12
"""Residual tolerance in rad of the compensation (|Log(Exp(C M) R_cmd R_target^T)|)."""


class CompensationError(ValueError):
    """No commanded orientation compensates the deflection (unreachable, singular or not converged)."""


class Compensator:
    """Compensation for one design and material (the scalar model is built once)."""

    def __init__(self, design: SSTDesign, material: Material) -> None:
        self.design = design
        self.material = material
        self._model = ComplianceModel(design, material)

    def orientation(self, R_target: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """R_cmd (3, 3) whose loaded orientation is R_target (3, 3) under the torque (3,) N m about O, base frame.

        Raises:
            CompensationError: with the reason (unreachable, not converged, singular).
        """
        try:
            R, converged, _, residual, reachable = self._model.compensate(R_target, torque, tol=TOLERANCE)
            R_cmd = np.array(R, dtype=float)
            if not converged:
                result = compensate(self.design, R_target, torque, self.material, tol=TOLERANCE)
                R_cmd, converged = np.asarray(result.R_cmd, dtype=float), bool(result.converged)
                residual, reachable = float(result.residual), bool(result.reachable)
        except ValueError as exc:  # SingularConfigurationError is a ValueError
            raise CompensationError(f"no compensating orientation: {exc}") from exc
        if not converged:
            raise CompensationError(f"compensation did not converge (residual {residual:.3g} rad): load too large?")
        if R_cmd.shape != (3, 3) or not np.all(np.isfinite(R_cmd)):
            raise CompensationError("the compensation did not give a finite rotation matrix")
        if not reachable:
            sol = inverse_kinematics(self.design, R_cmd)
            legs = [f"gamma_{i + 1} off its stroke by {abs(v):.3g} rad"
                    for i, v in enumerate(np.asarray(sol.violation).reshape(-1)) if v != 0.0]
            raise CompensationError("the compensated orientation is unreachable: " + "; ".join(legs))
        return R_cmd
