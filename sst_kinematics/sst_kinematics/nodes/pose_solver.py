"""The two kinematics calls the nodes make: IK with KCI for a target, FK warm-started from the last pose.

Thin wrappers so each node calls one function; they use the library's scalar IK
/ ``forward_kinematics`` / ``kci`` when present and otherwise the batched
closed-form IK (Eq. 15) with the velocity Jacobian below.

The Jacobian: gamma_i = atan2(-v_i . t_i, u_i . t_i) (Eq. 15) and, for an angular
velocity omega (base frame), dt_i/dt = omega x t_i, so
d gamma_i / d omega = [(v_i . t_i)(t_i x u_i) - (u_i . t_i)(t_i x v_i)] / ((u_i . t_i)^2 + (v_i . t_i)^2).
The KCI is sigma_min / sigma_max of that 3x3 matrix (the conditioning index of
Liu, Jin, Gao, "Optimum design of 3-DOF spherical parallel manipulators with respect
to the conditioning and stiffness indices"), 1 at an isotropic pose, 0 at a singularity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import SSTDesign
from ..inverse_kinematics import branch_normals, inverse_kinematics
from ..rotations import rotvec_to_matrix


@dataclass(frozen=True)
class IKResult:
    """IK of one orientation: gamma (3,) rad, reachable, violation (3,) rad, kci in [0, 1]."""

    gamma: np.ndarray
    reachable: bool
    violation: np.ndarray
    kci: float


def gamma_jacobian(design: SSTDesign, R: np.ndarray) -> np.ndarray:
    """d gamma / d omega, shape (..., 3, 3) (row i: leg i), omega in the base frame, for R (..., 3, 3)."""
    _, t = branch_normals(design, R)
    ut = np.einsum("ij,...ij->...i", design.u, t)
    vt = np.einsum("ij,...ij->...i", design.v, t)
    txv = np.cross(t, design.v)
    txu = np.cross(t, design.u)
    den = (ut**2 + vt**2)[..., None]
    return (vt[..., None] * txu - ut[..., None] * txv) / den


def kci_of(design: SSTDesign, R: np.ndarray) -> np.ndarray:
    """KCI = sigma_min / sigma_max of :func:`gamma_jacobian`, shape (...)."""
    sv = np.linalg.svd(gamma_jacobian(design, R), compute_uv=False)
    return sv[..., -1] / sv[..., 0]


def solve_ik(design: SSTDesign, R: np.ndarray) -> IKResult:
    """IK and KCI of one rotation matrix R (3, 3) (validated by the library)."""
    sol = inverse_kinematics(design, R)
    return IKResult(gamma=np.asarray(sol.gamma, dtype=float), reachable=bool(sol.reachable),
                    violation=np.asarray(sol.violation, dtype=float), kci=float(kci_of(design, np.asarray(R))))


def solve_fk(design: SSTDesign, gamma: np.ndarray, initial: np.ndarray, tol: float = 1e-12,
             max_iter: int = 20) -> tuple[np.ndarray, bool]:
    """FK by Newton on gamma(R) = gamma from ``initial`` (3, 3): (R, converged).

    Each step R <- Exp(J^-1 (gamma - gamma(R))) R with J = :func:`gamma_jacobian`;
    converged when |gamma - gamma(R)| < ``tol`` rad.
    """
    R = np.array(initial, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    for _ in range(max_iter):
        err = _wrap(gamma - inverse_kinematics(design, R).gamma)
        if np.max(np.abs(err)) < tol:
            return R, True
        J = gamma_jacobian(design, R)
        try:
            step = np.linalg.solve(J, err)
        except np.linalg.LinAlgError:
            return R, False
        if not np.all(np.isfinite(step)):
            return R, False
        n = np.linalg.norm(step)
        if n > 0.5:
            step *= 0.5 / n
        R = rotvec_to_matrix(step) @ R
        # re-orthonormalise against drift
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    err = _wrap(gamma - inverse_kinematics(design, R).gamma)
    return R, bool(np.max(np.abs(err)) < max(tol, 1e-10))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi
