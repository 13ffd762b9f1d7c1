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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .array_ns import NUMPY
from .eigen3 import eigvals_3x3
from .linalg3 import cofactors, columns_of, cross, dot, inverse_times_diagonal, rows_of, stack_columns, stack_rows
from .rotations import as_rotation_matrix
from .rrr_design import RRRDesign
from .so3_newton import NewtonSO3, newton_so3

DEFAULT_MODE = (1, 1, 1)
"""Default working mode: every w_i on the +(u_i x v_i) side of its leg plane."""

REACH_TOL = 1e-12
"""Tolerance on |c| / hypot(a, b) - 1 for a leg to count as closable."""
FK_TOL = 1e-12
"""Newton tolerance of the 3-RRR FK on the residuals |w_i . v_i - cos(alpha2)|, batch and per pose."""
FK_MAX_ITER = 50
"""Newton iterations per 3-RRR FK solve (per continuation step of :meth:`.mechanism.RRRMechanism.fk_pose`)."""
FK_MAX_STEP = 0.5
"""Largest Newton rotation step of the 3-RRR FK in rad, batch and per pose."""
FK_CONVERGED_MIN = 1e-10
"""A 3-RRR FK solve counts as converged when its residual is below max(tol, FK_CONVERGED_MIN) (:func:`fk_converged`)."""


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
        A: (..., 3, 3) rows w_i x v_i (A of Eq. 6, NaN where unreachable).
        b: (..., 3) the diagonal of B, (w_i x u_i) . v_i (Eq. 7); its sign is the leg's mode.
        margin: (..., 3) 1 - |c| / hypot(a, b): 0 at a leg (serial) singularity, < 0 if not closable.
        reachable: (...) bool, every leg closable.
    """

    theta: np.ndarray
    w: np.ndarray
    v: np.ndarray
    A: np.ndarray
    b: np.ndarray
    margin: np.ndarray
    reachable: np.ndarray


def platform_axis(design: RRRDesign, i: int, ex: Sequence, ey: Sequence, ez: Sequence) -> tuple:
    """v_i = R v0_i = [ex ey ez] v0_i, 3 components, from the columns ex, ey, ez of R (floats or arrays): the
    one formula of the per-pose IK, the FK's constraints and the batch :func:`platform_axes`."""
    a, b, c = design.v0_rows[i]
    return (ex[0] * a + ey[0] * b + ez[0] * c, ex[1] * a + ey[1] * b + ez[1] * c, ex[2] * a + ey[2] * b + ez[2] * c)


def platform_axes(design: RRRDesign, R: np.ndarray) -> np.ndarray:
    """v_i = R v0_i as rows, shape (..., 3, 3) (:func:`platform_axis`); no validation."""
    cols = columns_of(R)
    return stack_rows([platform_axis(design, i, *cols) for i in range(3)])


def intermediate_axes(design: RRRDesign, theta: np.ndarray) -> np.ndarray:
    """w_i(theta_i) as rows, shape (..., 3, 3), for theta (..., 3) in rad (:func:`intermediate_axis` per leg)."""
    theta = np.asarray(theta, dtype=float)
    return stack_rows([intermediate_axis(NUMPY, design, i, theta[..., i]) for i in range(3)])


def inverse_kinematics(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> RRRIKSolution:
    """Closed-form IK per leg for orientations R (..., 3, 3) in working mode ``mode``.

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices, or a bad mode.
    """
    return _inverse_kinematics(design, as_rotation_matrix(R), as_mode(mode))


class LegIK(NamedTuple):
    """IK of one leg (components: floats for one pose, arrays for a batch).

    theta (rad, (-pi, pi], NaN if the leg cannot close), w (3 components of w_i(theta_i), NaN if
    open), row (3 components of w_i x v_i, row i of A, Eq. 6), b ((w_i x u_i) . v_i = B_ii, Eq. 7),
    margin (1 - |c| / hypot(a, b): 0 at a leg singularity, < 0 if the leg cannot close), closable.
    """

    theta: Any
    w: tuple
    row: tuple
    b: Any
    margin: Any
    closable: Any


def intermediate_axis(xp: Any, design: RRRDesign, i: int, theta: Any) -> tuple:
    """w_i(theta_i) = cos(alpha1) u_i + sin(alpha1) (cos(theta_i) t_i + sin(theta_i) e_i), 3 components.

    dw_i/dtheta_i = u_i x w_i: theta_i is a right-handed rotation about u_i (floats or arrays, ``xp``).
    """
    u, t, e = design.u_rows[i], design.t_rows[i], design.e_rows[i]
    ca1, sa1, _ = design.trig
    ct, st = xp.cos(theta), xp.sin(theta)
    return (ca1 * u[0] + sa1 * (ct * t[0] + st * e[0]), ca1 * u[1] + sa1 * (ct * t[1] + st * e[1]),
            ca1 * u[2] + sa1 * (ct * t[2] + st * e[2]))


def leg_ik(xp: Any, design: RRRDesign, i: int, m: float, v: Sequence) -> LegIK:
    """Closed-form IK of leg i in mode m (+-1) for the platform axis v = (v_x, v_y, v_z) = R v0_i.

    w_i . v_i = cos(alpha2) reads a cos(theta) + b sin(theta) = c with a = sin(alpha1) t_i . v_i,
    b = sin(alpha1) e_i . v_i, c = cos(alpha2) - cos(alpha1) u_i . v_i, so
    theta_i = atan2(b, a) + m acos(c / hypot(a, b)). ``xp`` is :data:`~.array_ns.SCALAR` (v of floats) or
    :data:`~.array_ns.NUMPY` (v of arrays): the one implementation of both paths.
    """
    u, t, e = design.u_rows[i], design.t_rows[i], design.e_rows[i]
    ca1, sa1, ca2 = design.trig
    v0, v1, v2 = v
    a = sa1 * (t[0] * v0 + t[1] * v1 + t[2] * v2)
    bb = sa1 * (e[0] * v0 + e[1] * v1 + e[2] * v2)
    c = ca2 - ca1 * (u[0] * v0 + u[1] * v1 + u[2] * v2)
    rho = xp.hypot(a, bb)
    ok = rho > 1e-12
    ratio = xp.div_where(ok, c, rho, math.inf)
    margin = xp.where(ok, 1.0 - abs(ratio), -math.inf)
    closable = margin >= -REACH_TOL
    th = xp.atan2(bb, a) + m * xp.acos(xp.clip(ratio, -1.0, 1.0))
    th = xp.atan2(xp.sin(th), xp.cos(th))
    theta = xp.where(closable, th, math.nan)
    w0, w1, w2 = w = intermediate_axis(xp, design, i, theta)
    wu = (w1 * u[2] - w2 * u[1], w2 * u[0] - w0 * u[2], w0 * u[1] - w1 * u[0])
    return LegIK(theta, w, (w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0),
                 wu[0] * v0 + wu[1] * v1 + wu[2] * v2, margin, closable)


def closure_violation(xp: Any, design: RRRDesign, i: int, v: Sequence) -> Any:
    """How far angle(u_i, v_i) lies outside [|a1 - a2|, min(a1 + a2, 2 pi - a1 - a2)], rad (signed, 0 inside).

    The circles of w_i about u_i (radius alpha1) and about v_i (radius alpha2) meet iff their centre
    distance is in that interval: a second formulation of :func:`leg_ik`'s |c| <= hypot(a, b) (they
    differ only at v_i = +-u_i, a leg singularity).
    """
    lo, hi = design.closure
    d = xp.acos(xp.clip(dot(design.u_rows[i], v), -1.0, 1.0))
    return xp.where(d < lo, d - lo, xp.where(d > hi, d - hi, 0.0))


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


def kci_of_rows(rows: Sequence[Sequence], xp: Any = NUMPY) -> Any:
    """sigma_min / sigma_max of the 3x3 matrices with these rows (components) in [0, 1]; 0 if rank deficient.

    From the eigenvalues of the Gram matrix (:func:`.eigen3.eigvals_3x3` over ``xp``, with det(M)^2 for
    relative accuracy near a singularity); NaN entries give 0. ``xp`` = :data:`~.array_ns.SCALAR` for
    one matrix of floats (a float out), :data:`~.array_ns.NUMPY` for arrays.
    """
    r0, r1, r2 = rows
    det = dot(r0, cross(r1, r2))
    lmin, _, lmax = eigvals_3x3(xp, dot(r0, r0), dot(r1, r1), dot(r2, r2), dot(r0, r1), dot(r0, r2),
                                dot(r1, r2), det * det)
    return xp.sqrt(xp.unit_clip(xp.div_where(lmax > 0.0, lmin, lmax, 0.0)))


def _inverse_kinematics(design: RRRDesign, R: np.ndarray, m: np.ndarray) -> RRRIKSolution:
    cols = columns_of(R)
    vs = [platform_axis(design, i, *cols) for i in range(3)]
    v = stack_rows(vs)
    with np.errstate(invalid="ignore"):
        legs = [leg_ik(NUMPY, design, i, float(m[i]), vs[i]) for i in range(3)]
    theta = np.stack([leg.theta for leg in legs], axis=-1)
    w = stack_rows([leg.w for leg in legs])
    A = stack_rows([leg.row for leg in legs])
    bdiag = np.stack([leg.b for leg in legs], axis=-1)
    margin = np.stack([leg.margin for leg in legs], axis=-1)
    closable = np.stack([leg.closable for leg in legs], axis=-1)
    return RRRIKSolution(theta=theta, w=w, v=v, A=A, b=bdiag, margin=margin, reachable=np.all(closable, axis=-1))


def jacobian_from_velocity_matrices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """J = -A^-1 B = A^-1 diag(-b) (omega = J theta_dot, :func:`.linalg3.inverse_times_diagonal`) from A (..., 3, 3)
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
                       tol: float = FK_TOL, max_iter: int = FK_MAX_ITER, max_step: float = FK_MAX_STEP
                       ) -> RRRFKSolution:
    """Numeric FK: Newton on SO(3) for w_i(theta_i) . R v0_i = cos(alpha2), from R0 (default home I).

    :func:`fk_columns` on numpy arrays (the batch). Which assembly mode is found depends on R0.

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
    R = np.broadcast_to(np.eye(3) if R0 is None else as_rotation_matrix(R0), batch + (3, 3))
    cols = columns_of(R)
    with np.errstate(invalid="ignore", divide="ignore"):
        sol = fk_columns(NUMPY, design, [theta[..., i] for i in range(3)], *cols, tol=tol, max_iter=max_iter,
                         max_step=max_step)
    R = stack_columns((sol.ex, sol.ey, sol.ez))
    res = np.broadcast_to(sol.residual, batch)
    return RRRFKSolution(R=R, converged=fk_converged(res, tol), residual=res, iterations=sol.iterations)


def fk_converged(residual: Any, tol: float) -> Any:
    """residual < max(tol, :data:`FK_CONVERGED_MIN`): the 3-RRR FK's convergence test (float or array)."""
    return residual < max(tol, FK_CONVERGED_MIN)


def fk_columns(xp: Any, design: RRRDesign, theta: Sequence, ex: tuple, ey: tuple, ez: tuple, *, tol: float,
               max_iter: int, max_step: float) -> NewtonSO3:
    """The 3-RRR FK over ``xp`` from R = [ex ey ez]: :func:`.so3_newton.newton_so3` on the constraints
    f_i = w_i(theta_i) . R v0_i - cos(alpha2), whose rows are n_i = w_i x v_i (row i of A, Eq. 6):
    f(Exp(dw) R) = f - A dw to first order. ``theta``: three angles in rad (floats or arrays)."""
    legs = [intermediate_axis(xp, design, i, theta[i]) for i in range(3)]
    ca2 = design.trig[2]

    def constraints(ex: tuple, ey: tuple, ez: tuple) -> tuple[tuple, tuple]:
        f, rows = [], []
        for i, (w0, w1, w2) in enumerate(legs):
            v0, v1, v2 = platform_axis(design, i, ex, ey, ez)
            f.append(w0 * v0 + w1 * v1 + w2 * v2 - ca2)
            rows.append((w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0))
        return f, rows

    return newton_so3(xp, constraints, ex, ey, ez, tol=tol, max_iter=max_iter, max_step=max_step)
