"""Jacobians and the KCI of the 3-RRR SPM (Liu, Jin, Gao, Eqs. 4-10), batch and per pose.

Velocities (Eqs. 4-7): A omega + B theta_dot = 0 with A rows (w_i x v_i)^T and
B = diag((w_i x u_i) . v_i) (:class:`.ik.RRRIKSolution`); omega is the platform angular velocity in
the base frame. :func:`jacobian` returns J = -A^-1 B (omega = J theta_dot, the SST convention);
:func:`inverse_jacobian` returns the paper's J = -B^-1 A (theta_dot = J^-1 omega, Eq. 5);
the kinematic stiffness is C = J^-T J^-1 (Eq. 10 with the paper's J).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..so3.eigen3 import eigvals_3x3
from ..so3.linalg3 import cofactors, det, inverse_times_diagonal, rows_of, stack_rows
from .design import RRRDesign
from .ik import RRRIKSolution, inverse_kinematics


def scaled_inverse_jacobian(sol: RRRIKSolution) -> np.ndarray:
    """(b1 b2 b3) J^-1 (..., 3, 3) of a batch IK solution (:func:`scaled_inverse_jacobian_rows`)."""
    return stack_rows(scaled_inverse_jacobian_rows(rows_of(sol.A), [sol.b[..., i] for i in range(3)]))


def scaled_inverse_jacobian_rows(rows: Sequence[Sequence], b: Sequence) -> tuple:
    """Rows of (b1 b2 b3) J^-1 = -(b1 b2 b3) B^-1 A (Eq. 5) without division: row i = -(w_i x v_i) b_j b_k.

    ``rows`` are the rows w_i x v_i of A (3 components each), ``b`` the B_ii; floats or arrays.
    Same condition number as the paper's J^-1 (a common factor), finite at serial singularities.
    """
    b0, b1, b2 = b
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = rows
    s0, s1, s2 = -(b1 * b2), -(b2 * b0), -(b0 * b1)
    return ((s0 * x0, s0 * y0, s0 * z0), (s1 * x1, s1 * y1, s1 * z1), (s2 * x2, s2 * y2, s2 * z2))


def kci_of_rows(xp: SimpleNamespace, rows: Sequence[Sequence]) -> Any:
    """sigma_min / sigma_max of the 3x3 matrices with these rows (components) in [0, 1]; 0 if rank deficient.

    From the eigenvalues of the Gram matrix (:func:`..so3.eigen3.eigvals_3x3` over ``xp``, with det(M)^2 for
    relative accuracy near a singularity); NaN entries give 0. ``xp`` = :data:`~..so3.array_ns.SCALAR` for
    one matrix of floats (a float out), :data:`~..so3.array_ns.NUMPY` for arrays.
    """
    r0, r1, r2 = rows
    d = det(r0, r1, r2)
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = rows  # the Gram matrix's dot products written out: per pose
    lmin, _, lmax = eigvals_3x3(xp, a0 * a0 + a1 * a1 + a2 * a2, b0 * b0 + b1 * b1 + b2 * b2,
                                c0 * c0 + c1 * c1 + c2 * c2, a0 * b0 + a1 * b1 + a2 * b2,
                                a0 * c0 + a1 * c1 + a2 * c2, b0 * c0 + b1 * c1 + b2 * c2, d * d)
    return xp.sqrt(xp.unit_clip(xp.div_where(lmax > 0.0, lmin, lmax, 0.0)))


def jacobian_from_velocity_matrices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """J = -A^-1 B = A^-1 diag(-b) (omega = J theta_dot, :func:`..so3.linalg3.inverse_times_diagonal`) from A (..., 3, 3)
    and b = diag B (..., 3) of :class:`RRRIKSolution` (Eqs. 4-7); inf/NaN where det A = 0 (no error)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        adj, det = cofactors(*rows_of(A))
        return stack_rows(inverse_times_diagonal(adj, det, (-b[..., 0], -b[..., 1], -b[..., 2])))


def inverse_jacobian(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """The paper's Jacobian J^-1 = -B^-1 A (Eq. 5), theta_dot = J^-1 omega; shape (..., 3, 3).

    Rows are inf/NaN where a leg is at a serial singularity (B_ii = 0) or not closable.
    """
    sol = inverse_kinematics(design, R, mode)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -sol.A / sol.b[..., None]


def jacobian(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """J = -A^-1 B with omega = J theta_dot (the SST convention); shape (..., 3, 3).

    Raises:
        ValueError: for bad R or mode, or if some pose is unreachable or parallel-singular (det A = 0).
    """
    sol = inverse_kinematics(design, R, mode)
    if not np.all(sol.reachable):
        raise ValueError("jacobian: some orientations are outside the workspace of this working mode")
    if np.any(np.abs(np.linalg.det(sol.A)) < 1e-12):
        raise ValueError("jacobian: parallel singularity (det A = 0), omega is not determined by theta_dot")
    return jacobian_from_velocity_matrices(sol.A, sol.b)


def stiffness_matrix(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """Kinematic stiffness C = J^-T J^-1 (Eq. 10 with the paper's J = J^-1), unit actuator stiffness."""
    M = inverse_jacobian(design, R, mode)
    return np.swapaxes(M, -1, -2) @ M
