"""Rotation representations: w-v-w (ZYZ) Euler angles, quaternions, rotation vectors.

Quaternions are in ROS order (x, y, z, w) everywhere. All functions are
vectorised over leading batch axes. Public functions validate their input and
raise ``ValueError`` with the reason; the underscored twins skip the checks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

ROTATION_TOL = 1e-6
"""Tolerance on |R^T R - I| and |det R - 1| for accepting a rotation matrix."""


def rotation_zyz(theta: ArrayLike, phi: ArrayLike, psi: ArrayLike) -> np.ndarray:
    """R = Rz(theta) Ry(phi) Rz(psi), Eq. 3 of the SST paper.

    Args:
        theta, phi, psi: array-like, broadcastable, rad.

    Returns:
        array, shape (..., 3, 3).
    """
    theta, phi, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (theta, phi, psi)))
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(phi)) and np.all(np.isfinite(psi))):
        raise ValueError("Euler angles must be finite")
    ct, st = np.cos(theta), np.sin(theta)
    cf, sf = np.cos(phi), np.sin(phi)
    cp, sp = np.cos(psi), np.sin(psi)
    R = np.empty(theta.shape + (3, 3))
    R[..., 0, 0] = ct * cf * cp - st * sp
    R[..., 0, 1] = -ct * cf * sp - st * cp
    R[..., 0, 2] = ct * sf
    R[..., 1, 0] = st * cf * cp + ct * sp
    R[..., 1, 1] = -st * cf * sp + ct * cp
    R[..., 1, 2] = st * sf
    R[..., 2, 0] = -sf * cp
    R[..., 2, 1] = sf * sp
    R[..., 2, 2] = cf
    return R


def zyz_from_matrix(R: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`rotation_zyz`: (theta, phi, psi) in rad with phi in [0, pi].

    At phi = 0 (gimbal lock) psi is set to 0 and theta carries the whole rotation.
    """
    R = as_rotation_matrix(R)
    phi = np.arccos(np.clip(R[..., 2, 2], -1.0, 1.0))
    sf = np.sin(phi)
    lock = sf < 1e-12
    theta = np.where(lock, np.arctan2(R[..., 1, 0], R[..., 0, 0]), np.arctan2(R[..., 1, 2], R[..., 0, 2]))
    psi = np.where(lock, 0.0, np.arctan2(R[..., 2, 1], -R[..., 2, 0]))
    return theta, phi, psi


def as_rotation_matrix(R: ArrayLike, tol: float = ROTATION_TOL) -> np.ndarray:
    """Validate that ``R`` (..., 3, 3) holds proper rotation matrices; return it as float array.

    Raises:
        ValueError: for the wrong shape, NaN/Inf, non-orthonormal or det != +1 input.
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices must have shape (..., 3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("rotation matrix contains NaN or Inf")
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    if np.any(err > tol):
        raise ValueError(f"not a rotation matrix: |R^T R - I| = {float(np.max(err)):.3g} > {tol:g}")
    det = np.linalg.det(R)
    if np.any(np.abs(det - 1.0) > tol):
        raise ValueError("not a proper rotation matrix: det(R) != +1")
    return R


def quaternion_to_matrix(q: ArrayLike, norm_tolerance: float | None = None) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from quaternions (..., 4) in ROS order (x, y, z, w).

    The quaternion is normalised. With ``norm_tolerance`` set, a quaternion whose
    norm differs from 1 by more than it is rejected.

    Raises:
        ValueError: for NaN/Inf, a zero quaternion or (with ``norm_tolerance``) a norm out of tolerance.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4) in (x, y, z, w) order, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("quaternion contains NaN or Inf")
    n = np.linalg.norm(q, axis=-1)
    if np.any(n < 1e-12):
        raise ValueError("zero quaternion is not a rotation")
    if norm_tolerance is not None and np.any(np.abs(n - 1.0) > norm_tolerance):
        raise ValueError(f"quaternion norm {float(np.max(np.abs(n - 1.0)) + 1.0):.6g} is off by more than {norm_tolerance:g}")
    return _quaternion_to_matrix(q / n[..., None])


def _quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quaternion(R: ArrayLike) -> np.ndarray:
    """Quaternions (..., 4) in ROS order (x, y, z, w), w >= 0, from rotation matrices (..., 3, 3).

    Uses the numerically stable branch on the largest diagonal term (Shepperd's method).
    """
    R = as_rotation_matrix(R)
    return _matrix_to_quaternion(R)


def _matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack([tr, m00, m11, m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    # branch w largest
    s0 = np.sqrt(np.maximum(1.0 + tr, 1e-300)) * 2.0
    q0 = np.stack([(R[..., 2, 1] - R[..., 1, 2]) / s0, (R[..., 0, 2] - R[..., 2, 0]) / s0,
                   (R[..., 1, 0] - R[..., 0, 1]) / s0, 0.25 * s0], axis=-1)
    s1 = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 1e-300)) * 2.0
    q1 = np.stack([0.25 * s1, (R[..., 0, 1] + R[..., 1, 0]) / s1, (R[..., 0, 2] + R[..., 2, 0]) / s1,
                   (R[..., 2, 1] - R[..., 1, 2]) / s1], axis=-1)
    s2 = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 1e-300)) * 2.0
    q2 = np.stack([(R[..., 0, 1] + R[..., 1, 0]) / s2, 0.25 * s2, (R[..., 1, 2] + R[..., 2, 1]) / s2,
                   (R[..., 0, 2] - R[..., 2, 0]) / s2], axis=-1)
    s3 = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 1e-300)) * 2.0
    q3 = np.stack([(R[..., 0, 2] + R[..., 2, 0]) / s3, (R[..., 1, 2] + R[..., 2, 1]) / s3, 0.25 * s3,
                   (R[..., 1, 0] - R[..., 0, 1]) / s3], axis=-1)
    q = np.choose(k[..., None], [q0, q1, q2, q3])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def skew(v: ArrayLike) -> np.ndarray:
    """Skew-symmetric matrices [v]x, shape (..., 3, 3), with [v]x a = v x a."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def rotvec_to_matrix(phi: ArrayLike) -> np.ndarray:
    """Exp map: rotation matrices (..., 3, 3) from rotation vectors (..., 3) in rad (Rodrigues, Eq. 4)."""
    phi = np.asarray(phi, dtype=float)
    if phi.shape[-1:] != (3,):
        raise ValueError(f"rotation vectors must have shape (..., 3), got {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise ValueError("rotation vector contains NaN or Inf")
    angle = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = skew(phi)
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    a = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def matrix_to_rotvec(R: ArrayLike) -> np.ndarray:
    """Log map: rotation vectors (..., 3) in rad, angle in [0, pi], from rotation matrices."""
    q = matrix_to_quaternion(R)
    return _quaternion_to_rotvec(q)


def _quaternion_to_rotvec(q: np.ndarray) -> np.ndarray:
    v = q[..., :3]
    w = q[..., 3]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, w)
    small = n < 1e-12
    scale = np.where(small, 2.0 / np.where(w == 0, 1.0, w), angle / np.where(small, 1.0, n))
    return v * scale[..., None]
