"""Forward kinematics of the 3-RRR SPM: Newton on SO(3) for w_i(theta_i) . R v0_i = cos(alpha2).

One set of constraints (:func:`fk_columns`) over an array namespace: :func:`forward_kinematics` on numpy
for a batch, :func:`fk_pose` on floats for one pose (warm-started from the last pose, with continuation
along the joint path when the warm start alone leaves the basin of the wanted assembly mode).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..mechanism import PoseFK
from ..so3.array_ns import NUMPY, SCALAR
from ..so3.linalg3 import columns_of, stack_columns
from ..so3.newton import NewtonSO3, newton_so3
from ..so3.quaternions import columns_from_quaternion_tuple, quaternion_from_columns
from ..so3.rotations import as_rotation_matrix
from .conditioning import kci_of_rows, scaled_inverse_jacobian_rows
from .design import RRRDesign
from .ik import intermediate_axis, leg_ik, leg_velocity_terms, platform_axis

FK_TOL = 1e-12
"""Newton tolerance of the 3-RRR FK on the residuals |w_i . v_i - cos(alpha2)|, batch and per pose."""


FK_MAX_ITER = 50
"""Newton iterations per 3-RRR FK solve (per continuation step of :func:`fk_pose`)."""


FK_MAX_STEP = 0.5
"""Largest Newton rotation step of the 3-RRR FK in rad, batch and per pose."""


CONTINUATION_STEPS = 8
"""Sub-steps of the joint path when the warm-started FK of one pose (:func:`fk_pose`) does not converge in one go."""
FK_CONVERGED_MIN = 1e-10
"""A 3-RRR FK solve counts as converged when its residual is below max(tol, FK_CONVERGED_MIN) (:func:`fk_converged`)."""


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


def fk_columns(xp: SimpleNamespace, design: RRRDesign, theta: Sequence, ex: tuple, ey: tuple, ez: tuple, *, tol: float,
               max_iter: int, max_step: float, legs: Sequence | None = None) -> NewtonSO3:
    """The 3-RRR FK over ``xp`` from R = [ex ey ez]: :func:`..so3.newton.newton_so3` on the constraints
    f_i = w_i(theta_i) . R v0_i - cos(alpha2), whose rows are n_i = w_i x v_i (row i of A, Eq. 6):
    f(Exp(dw) R) = f - A dw to first order. ``theta``: three angles in rad (floats or arrays); ``legs``: their
    w_i(theta_i) (:func:`.ik.intermediate_axis`) if the caller has them."""
    if legs is None:
        legs = [intermediate_axis(xp, design, i, theta[i]) for i in range(3)]
    ca2 = [design.trig[i][2] for i in range(3)]

    def constraints(ex: tuple, ey: tuple, ez: tuple) -> tuple[tuple, tuple]:
        f, rows = [], []
        for i, (w0, w1, w2) in enumerate(legs):  # w . v and w x v written out: every per-pose FK iteration
            v0, v1, v2 = platform_axis(design, i, ex, ey, ez)
            f.append(w0 * v0 + w1 * v1 + w2 * v2 - ca2[i])
            rows.append((w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0))
        return f, rows

    return newton_so3(xp, constraints, ex, ey, ez, tol=tol, max_iter=max_iter, max_step=max_step)


def fk_pose(design: RRRDesign, theta: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None,
            mode: Sequence[float], *, tol: float = FK_TOL, max_iter: int = FK_MAX_ITER, kci: bool = False) -> PoseFK:
    """FK of one joint vector theta (3,) rad on floats, warm-started from the quaternion ``warm`` (x, y, z, w).

    Newton from ``warm`` (:func:`fk_columns` over SCALAR); if it does not converge, continuation along the
    joint path from ``previous`` (the joints of the warm pose; None: their IK in ``mode``, three signs), each
    joint the short way round, in CONTINUATION_STEPS steps. With ``kci`` (and converged), also the KCI of the
    pose with these joints (:func:`pose_kci`).

    Raises:
        ValueError: for non-finite joints or a bad warm quaternion.
    """
    if len(theta) != 3:
        raise ValueError(f"theta must be 3 finite angles in rad, got {tuple(theta)!r}")
    theta = (float(theta[0]), float(theta[1]), float(theta[2]))
    if not (math.isfinite(theta[0]) and math.isfinite(theta[1]) and math.isfinite(theta[2])):
        raise ValueError(f"theta must be 3 finite angles in rad, got {theta!r}")
    cols = columns_from_quaternion_tuple(warm)
    legs = [intermediate_axis(SCALAR, design, i, theta[i]) for i in range(3)]
    sol = fk_columns(SCALAR, design, theta, *cols, tol=tol, max_iter=max_iter, max_step=FK_MAX_STEP, legs=legs)
    if fk_converged(sol.residual, tol):
        return PoseFK(quaternion_from_columns(SCALAR, sol.ex, sol.ey, sol.ez), True, False,
                      pose_kci(design, legs, sol.ex, sol.ey, sol.ez) if kci else None)
    if previous is None:
        s0 = tuple(leg_ik(SCALAR, design, i, mode[i], platform_axis(design, i, *cols)).theta for i in range(3))
    else:
        s0 = tuple(float(x) for x in previous)
    if not all(math.isfinite(x) for x in s0):
        return PoseFK(quaternion_from_columns(SCALAR, *cols), False, True)
    step = [math.remainder(t - a, 2.0 * math.pi) for t, a in zip(theta, s0)]
    for k in range(1, CONTINUATION_STEPS + 1):
        s = k / CONTINUATION_STEPS
        sol = fk_columns(SCALAR, design, [a + s * st for a, st in zip(s0, step)], *cols, tol=tol,
                         max_iter=max_iter, max_step=FK_MAX_STEP)
        cols = (sol.ex, sol.ey, sol.ez)
    ok = bool(fk_converged(sol.residual, tol))
    return PoseFK(quaternion_from_columns(SCALAR, *cols), ok, True, pose_kci(design, legs, *cols) if kci and ok else None)


def pose_kci(design: RRRDesign, w: Sequence[Sequence[float]], ex: tuple, ey: tuple, ez: tuple) -> float:
    """The KCI of one pose (columns ex, ey, ez of R, floats) with the legs' intermediate axes w_i (floats, of the
    joints): 1 / kappa of (b1 b2 b3) J^-1 from the rows and B_ii of :func:`.ik.leg_velocity_terms` at w_i and
    v_i = R v0_i."""
    (r0, b0), (r1, b1), (r2, b2) = (leg_velocity_terms(design, i, w[i], platform_axis(design, i, ex, ey, ez))
                                    for i in range(3))
    return float(kci_of_rows(SCALAR, scaled_inverse_jacobian_rows((r0, r1, r2), (b0, b1, b2))))
