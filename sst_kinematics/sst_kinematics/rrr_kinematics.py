"""Kinematics of the 3-RRR spherical parallel manipulator: IK (2^3 working modes), FK, Jacobians.

Conventions (see :mod:`.rrr_design` and docs/rrr.md): R maps the platform frame to
the base frame, v_i = R v0_i. The intermediate axis of leg i is
w_i(theta_i) = cos(alpha1) u_i + sin(alpha1) (cos(theta_i) t_i + sin(theta_i) e_i),
so dw_i/dtheta_i = u_i x w_i (theta_i is a right-handed rotation about u_i).

IK: w_i . v_i = cos(alpha2) reads a cos(theta) + b sin(theta) = c with
a = sin(alpha1) t_i . v_i, b = sin(alpha1) e_i . v_i, c = cos(alpha2) - cos(alpha1) u_i . v_i,
so theta_i = atan2(b, a) + m_i acos(c / hypot(a, b)), m_i = +-1 (two solutions per leg,
2^3 working modes). m_i = sign(B_ii) = sign(w_i . (u_i x v_i)): w_i on the left (+1) or
right (-1) of the plane (u_i, v_i). Default mode (+1, +1, +1).

Velocities (Eqs. 4-7): A omega + B theta_dot = 0 with A rows (w_i x v_i)^T and
B = diag((w_i x u_i) . v_i); omega is the platform angular velocity in the base frame.
``jacobian`` returns J = -A^-1 B (omega = J theta_dot, the SST convention);
``inverse_jacobian`` returns the paper's J = -B^-1 A (theta_dot = J^-1 omega, Eq. 5);
the kinematic stiffness is C = J^-T J^-1 (Eq. 10 with the paper's J).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .rotations import as_rotation_matrix, rotvec_to_matrix
from .rrr_design import RRRDesign

DEFAULT_MODE = (1, 1, 1)
"""Default working mode: every w_i on the +(u_i x v_i) side of its leg plane."""

REACH_TOL = 1e-12
"""Tolerance on |c| / hypot(a, b) - 1 for a leg to count as closable."""


def as_mode(mode: ArrayLike | str | None) -> np.ndarray:
    """Working mode as an int array (3,) of +-1, from e.g. (1, -1, 1), "+-+" or None (default).

    Raises:
        ValueError: for anything but three signs.
    """
    if mode is None:
        return np.array(DEFAULT_MODE)
    if isinstance(mode, str):
        if len(mode) != 3 or any(ch not in "+-" for ch in mode):
            raise ValueError(f"working mode string must be three of '+'/'-', e.g. '+++', got {mode!r}")
        return np.array([1 if ch == "+" else -1 for ch in mode])
    m = np.asarray(mode)
    if m.shape != (3,) or not np.all(np.isin(m, (-1, 1))):
        raise ValueError(f"working mode must be three signs +1/-1, got {mode!r}")
    return m.astype(int)


def all_modes() -> list[str]:
    """The 2^3 working modes as strings, '+++' first."""
    return [a + b + c for a in "+-" for b in "+-" for c in "+-"]


@dataclass(frozen=True)
class RRRIKSolution:
    """IK result; leg i at ``[..., i]`` / ``[..., i, :]``.

    Attributes:
        theta: (..., 3) actuated joint angles in rad, in (-pi, pi]; NaN where a leg cannot close.
        w: (..., 3, 3) intermediate axes w_i (NaN where unreachable).
        v: (..., 3, 3) platform axes v_i = R v0_i in the base frame.
        b: (..., 3) the diagonal of B, (w_i x u_i) . v_i (Eq. 7); its sign is the leg's mode.
        margin: (..., 3) 1 - |c| / hypot(a, b): 0 at a leg (serial) singularity, < 0 if not closable.
        reachable: (...) bool, every leg closable.
    """

    theta: np.ndarray
    w: np.ndarray
    v: np.ndarray
    b: np.ndarray
    margin: np.ndarray
    reachable: np.ndarray


def platform_axes(design: RRRDesign, R: np.ndarray) -> np.ndarray:
    """v_i = R v0_i as rows, shape (..., 3, 3); no validation."""
    return np.einsum("...jk,ik->...ij", R, design.v0)


def intermediate_axes(design: RRRDesign, theta: np.ndarray) -> np.ndarray:
    """w_i(theta_i) as rows, shape (..., 3, 3), for theta (..., 3) in rad."""
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    return np.cos(design.alpha1) * design.u + np.sin(design.alpha1) * (c * design.t + s * design.e)


def inverse_kinematics(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> RRRIKSolution:
    """Closed-form IK per leg for orientations R (..., 3, 3) in working mode ``mode``.

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices, or a bad mode.
    """
    return _inverse_kinematics(design, as_rotation_matrix(R), as_mode(mode))


def _inverse_kinematics(design: RRRDesign, R: np.ndarray, m: np.ndarray) -> RRRIKSolution:
    v = platform_axes(design, R)
    sa1 = np.sin(design.alpha1)
    a = sa1 * np.einsum("ij,...ij->...i", design.t, v)
    b = sa1 * np.einsum("ij,...ij->...i", design.e, v)
    c = np.cos(design.alpha2) - np.cos(design.alpha1) * np.einsum("ij,...ij->...i", design.u, v)
    rho = np.hypot(a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(rho > 1e-12, c / rho, np.inf)
    margin = np.where(np.isfinite(ratio), 1.0 - np.abs(ratio), -np.inf)
    closable = margin >= -REACH_TOL
    theta = np.arctan2(b, a) + m * np.arccos(np.clip(ratio, -1.0, 1.0))
    theta = np.where(closable, np.angle(np.exp(1j * theta)), np.nan)
    w = intermediate_axes(design, theta)
    bdiag = np.einsum("...ij,...ij->...i", np.cross(w, design.u), v)
    return RRRIKSolution(theta=theta, w=w, v=v, b=bdiag, margin=margin, reachable=np.all(closable, axis=-1))


def velocity_matrices(u: np.ndarray, w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, b): A (..., 3, 3) rows (w_i x v_i)^T (Eq. 6) and b (..., 3) = diag B (Eq. 7)."""
    A = np.cross(w, v)
    b = np.einsum("...ij,...ij->...i", np.cross(w, u), v)
    return A, b


def inverse_jacobian(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """The paper's Jacobian J^-1 = -B^-1 A (Eq. 5), theta_dot = J^-1 omega; shape (..., 3, 3).

    Rows are inf/NaN where a leg is at a serial singularity (B_ii = 0) or not closable.
    """
    sol = inverse_kinematics(design, R, mode)
    A, b = velocity_matrices(design.u, sol.w, sol.v)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -A / b[..., None]


def jacobian(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """J = -A^-1 B with omega = J theta_dot (the SST convention); shape (..., 3, 3).

    Raises:
        ValueError: for bad R or mode, or if some pose is unreachable or parallel-singular (det A = 0).
    """
    sol = inverse_kinematics(design, R, mode)
    if not np.all(sol.reachable):
        raise ValueError("jacobian: some orientations are outside the workspace of this working mode")
    A, b = velocity_matrices(design.u, sol.w, sol.v)
    det = np.linalg.det(A)
    if np.any(np.abs(det) < 1e-12):
        raise ValueError("jacobian: parallel singularity (det A = 0), omega is not determined by theta_dot")
    return -np.linalg.solve(A, b[..., :, None] * np.eye(3))


def stiffness_matrix(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> np.ndarray:
    """Kinematic stiffness C = J^-T J^-1 (Eq. 10 with the paper's J = J^-1), unit actuator stiffness."""
    M = inverse_jacobian(design, R, mode)
    return np.swapaxes(M, -1, -2) @ M


@dataclass(frozen=True)
class RRRFKSolution:
    """FK result.

    Attributes:
        R: (..., 3, 3) platform orientations.
        converged: (...) bool, max |w_i . v_i - cos(alpha2)| < tol.
        residual: (...) that max.
        iterations: Newton iterations used for the whole batch.
    """

    R: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    iterations: int


def forward_kinematics(design: RRRDesign, theta: ArrayLike, R0: ArrayLike | None = None, *,
                       tol: float = 1e-12, max_iter: int = 50, max_step: float = 0.5) -> RRRFKSolution:
    """Numeric FK: Newton on SO(3) for w_i(theta_i) . R v0_i = cos(alpha2), from R0 (default home I).

    The step solves A delta = f (f = constraint residuals, A of Eq. 6), R <- Exp(delta) R,
    with |delta| limited to ``max_step`` rad and a tiny damping near parallel singularities.
    Which assembly mode is found depends on R0.

    Args:
        theta: (..., 3) joint angles in rad.
        R0: (..., 3, 3) or (3, 3) initial orientations.

    Raises:
        ValueError: for non-finite theta or a bad R0.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.shape[-1:] != (3,) or not np.all(np.isfinite(theta)):
        raise ValueError(f"theta must be finite joint angles in rad, shape (..., 3), got shape {theta.shape}")
    batch = theta.shape[:-1]
    R = np.broadcast_to(np.eye(3) if R0 is None else as_rotation_matrix(R0), batch + (3, 3)).copy()
    w = intermediate_axes(design, theta)
    ca2 = np.cos(design.alpha2)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        v = platform_axes(design, R)
        f = np.einsum("...ij,...ij->...i", w, v) - ca2
        res = np.max(np.abs(f), axis=-1)
        if np.all(res < tol):
            break
        A = np.cross(w, v)
        At = np.swapaxes(A, -1, -2)
        delta = (At @ np.linalg.solve(A @ At + 1e-14 * np.eye(3), f[..., None]))[..., 0]
        n = np.linalg.norm(delta, axis=-1, keepdims=True)
        delta = np.where(n > max_step, delta * (max_step / np.maximum(n, 1e-300)), delta)
        delta = np.where((res < tol)[..., None], 0.0, delta)
        R = rotvec_to_matrix(delta) @ R
        # re-orthonormalise (polar factor) to stop drift
        U, _, Vt = np.linalg.svd(R)
        R = U @ Vt
    v = platform_axes(design, R)
    res = np.max(np.abs(np.einsum("...ij,...ij->...i", w, v) - ca2), axis=-1)
    return RRRFKSolution(R=R, converged=res < max(tol, 1e-10), residual=res, iterations=it)
