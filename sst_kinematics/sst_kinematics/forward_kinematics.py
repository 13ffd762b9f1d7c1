"""Numerical forward kinematics of the SST manipulator: Newton on SO(3), batched.

Given actuator angles gamma (..., 3), find R with f_i(R) = r_i(gamma_i) . t_i(R) = 0
(Eq. 13). With the platform perturbed as R <- Exp(dw) R (dw a rotation vector in the
base frame), dt_i = dw x t_i, so f_i(Exp(dw) R) = f_i - (r_i x t_i) . dw + O(dw^2):
the Newton step solves N dw = f with N = [r_i x t_i] = -J2 (Eq. 19).

Assembly modes: r_i . t_i = 0 has several solutions R for one gamma (the forward
position problem of the SST has multiple assembly modes). The solver follows the
straight actuator path from the start pose (``initial``, e.g. the previous pose, or
the home pose) to gamma in steps of at most ``max_step`` rad, Newton-correcting at
each step, so it returns the mode connected to the start pose along that path
(the one the device itself reaches when it moves from there without crossing a
singularity). A pose is accepted only if the residuals are below ``tol`` and it
reproduces gamma through Eq. 15: r_i . t_i = 0 is also solved by gamma_i + pi, the other
branch of the atan2 (equivalently c_i = (r_i x t_i) . w_i < 0).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .design import SSTDesign
from .inverse_kinematics import _inverse_kinematics, branch_normals
from .rotations import _matrix_to_quaternion, _quaternion_to_matrix, _rotvec_to_matrix, as_rotation_matrix, rotation_zyz

FK_TOL = 1e-12
"""Convergence tolerance on the residuals |r_i . t_i| (Eq. 13), batch and scalar FK."""
BRANCH_TOL = 1e-9
"""The solved pose must reproduce gamma through Eq. 15 to this many rad (wrapped)."""
FK_MAX_ITER = 50
"""Newton iterations per solve (per continuation step in the batch FK)."""
FK_MAX_STEP = 0.25
"""Largest Newton rotation step in rad, and the largest actuator change per continuation step of the
batch FK (see docs/kinematics.md, "FK step cap")."""


class ForwardKinematicsError(ValueError):
    """Forward kinematics did not converge for some actuator vectors.

    Attributes:
        indices: list of batch index tuples that did not converge.
    """

    def __init__(self, message: str, indices: list[tuple[int, ...]]) -> None:
        super().__init__(message)
        self.indices = indices


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.remainder(a + np.pi, 2.0 * np.pi) - np.pi


def _residual(design: SSTDesign, R: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _, t = branch_normals(design, R)
    return np.einsum("...ij,...ij->...i", r, t), t


def _newton(design: SSTDesign, R: np.ndarray, gamma: np.ndarray, tol: float, max_iter: int,
            max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Newton iterations on (n, 3, 3) R for (n, 3) gamma; returns (R, residual-converged (n,))."""
    c, s = np.cos(gamma), np.sin(gamma)
    r = c[..., None] * design.v + s[..., None] * design.u
    for _ in range(max_iter):
        f, t = _residual(design, R, r)
        todo = np.max(np.abs(f), axis=-1) > tol
        if not np.any(todo):
            break
        idx = np.nonzero(todo)[0]
        n = np.cross(r[idx], t[idx])
        n1, n2, n3 = n[:, 0], n[:, 1], n[:, 2]
        adj = np.stack([np.cross(n2, n3), np.cross(n3, n1), np.cross(n1, n2)], axis=-1)  # N^-1 det N
        det = np.einsum("ij,ij->i", n1, adj[:, :, 0])
        ok = np.abs(det) > 1e-14
        dw = np.einsum("nij,nj->ni", adj, f[idx]) / np.where(ok, det, 1.0)[:, None]
        dw[~ok] = 0.0
        ang = np.linalg.norm(dw, axis=-1, keepdims=True)
        dw = np.where(ang > max_step, dw * (max_step / np.maximum(ang, 1e-300)), dw)
        R[idx] = _rotvec_to_matrix(dw) @ R[idx]
    R = _quaternion_to_matrix(_matrix_to_quaternion(R))  # re-orthonormalise
    f, _ = _residual(design, R, r)
    return R, np.max(np.abs(f), axis=-1) <= tol


def home_pose(design: SSTDesign) -> np.ndarray:
    """The design's home orientation R (3, 3): s at the base triangle's centroid, psi = 0."""
    return rotation_zyz(*design.home_orientation_zyz)


def forward_kinematics(design: SSTDesign, gamma: ArrayLike, initial: ArrayLike | None = None,
                       return_status: bool = False, *, tol: float = FK_TOL, max_iter: int = FK_MAX_ITER,
                       max_step: float = FK_MAX_STEP) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Orientations R (..., 3, 3) with actuator angles gamma (..., 3) in rad, by Newton on SO(3).

    Args:
        design: the SST design.
        gamma: (..., 3) actuator angles in rad.
        initial: start pose(s), (..., 3, 3) broadcastable with gamma's batch shape (e.g. the
            previous pose); default the home pose. The solution is the assembly mode reached from it
            along the straight actuator path (see the module docstring).
        return_status: if True return (R, converged) instead of raising.
        tol: residual tolerance |r_i . t_i| (default 1e-12).
        max_iter: Newton iterations per continuation step.
        max_step: largest actuator change per continuation step and largest Newton
            rotation step, rad.

    Returns:
        R (..., 3, 3); with ``return_status`` also converged (...) bool. Unconverged entries
        hold the last iterate; never use them without checking ``converged``.

    Raises:
        ValueError: for non-finite gamma or a bad ``initial``.
        ForwardKinematicsError: (a ValueError) naming the unconverged batch indices,
            unless ``return_status``.
    """
    gamma = np.asarray(gamma, dtype=float)
    if gamma.shape[-1:] != (3,):
        raise ValueError(f"gamma must have shape (..., 3) in rad, got {gamma.shape}")
    if not np.all(np.isfinite(gamma)):
        raise ValueError("gamma contains NaN or Inf")
    R0 = home_pose(design) if initial is None else as_rotation_matrix(initial)
    try:
        batch = np.broadcast_shapes(gamma.shape[:-1], R0.shape[:-2])
    except ValueError:
        raise ValueError(f"initial {R0.shape} and gamma {gamma.shape} batch shapes do not broadcast") from None
    R0 = np.broadcast_to(R0, batch + (3, 3))
    g = np.broadcast_to(gamma, batch + (3,)).reshape(-1, 3)
    R = np.array(R0.reshape(-1, 3, 3), dtype=float)
    g0 = _inverse_kinematics(design, R).gamma
    dg = _wrap(g - g0)
    steps = max(1, int(np.ceil(np.max(np.abs(dg), initial=0.0) / max_step)))
    ok = np.ones(len(g), dtype=bool)
    for k in range(1, steps + 1):
        target = g0 + dg * (k / steps)
        R, step_ok = _newton(design, R, target, tol, max_iter, max_step)
        ok &= step_ok
    back = _inverse_kinematics(design, R).gamma
    ok &= np.all(np.abs(_wrap(back - g)) <= BRANCH_TOL, axis=-1)
    R = R.reshape(batch + (3, 3))
    ok = ok.reshape(batch)
    if return_status:
        return R, ok
    if not np.all(ok):
        bad = [tuple(int(i) for i in ix) for ix in np.argwhere(~ok)] if batch else [()]
        shown = ", ".join(str(b) for b in bad[:10]) + (" ..." if len(bad) > 10 else "")
        raise ForwardKinematicsError(
            f"forward kinematics did not converge to 1e-12 on the Eq. 15 branch for {len(bad)} of "
            f"{max(1, int(np.prod(batch)))} actuator vectors (indices {shown}); singular or unreachable "
            "gamma, or start farther from the solution (pass initial=, or return_status=True)", bad)
    return R
