"""Closed-form inverse kinematics of the SST manipulator (Eqs. 5-16), batched.

Given the platform orientation R (base frame <- moving frame E(u, v, w)):

* s = R e_z, t_1 = R e_y (Eqs. 5-6);
* t_2 = cos(alpha_3) t_1 + sin(alpha_3) s x t_1, t_3 = cos(alpha_2) t_1 - sin(alpha_2) s x t_1 (Eqs. 9-10);
* gamma_i = atan2(-v_i . t_i, u_i . t_i) with u_i = w_i x v_i (Eq. 15);
* r_i = cos(gamma_i) v_i + sin(gamma_i) u_i (Eq. 12), beta_i = acos(r_i . s) (Eq. 16).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .design import SSTDesign
from .rotations import as_rotation_matrix

STROKE_TOL = 1e-9
"""Tolerance in rad on the stroke limits: gamma within [lo - tol, hi + tol] is reachable."""


@dataclass(frozen=True)
class IKSolution:
    """Inverse-kinematics result; leg i at ``[..., i]`` / ``[..., i, :]``.

    Attributes:
        gamma: (..., 3) actuator angles in rad (Eq. 15), in (-pi, pi].
        beta: (..., 3) arc lengths E R_i of the star branches in rad (Eq. 16).
        r: (..., 3, 3) unit vectors O R_i (Eq. 12).
        t: (..., 3, 3) unit normals t_i of the branch planes O E R_i (Eqs. 6, 9-10).
        s: (..., 3) unit vector O E (Eq. 5).
        reachable: (...) bool, every gamma_i within its stroke (inclusive, tolerance 1e-9 rad).
        violation: (..., 3) signed excess over the stroke in rad (negative below lo,
            positive above hi, 0 inside).
    """

    gamma: np.ndarray
    beta: np.ndarray
    r: np.ndarray
    t: np.ndarray
    s: np.ndarray
    reachable: np.ndarray
    violation: np.ndarray


def branch_normals(design: SSTDesign, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, t) for orientations R (..., 3, 3): s (..., 3) and t (..., 3, 3), Eqs. 5-10."""
    s = R[..., :, 2]
    t1 = R[..., :, 1]
    sxt1 = -R[..., :, 0]  # s x t1 = e_z x e_y rotated = -R e_x
    a1, a2, a3 = design.alpha
    t2 = np.cos(a3) * t1 + np.sin(a3) * sxt1
    t3 = np.cos(a2) * t1 - np.sin(a2) * sxt1
    return s, np.stack([t1, t2, t3], axis=-2)


def stroke_violation(design: SSTDesign, gamma: np.ndarray) -> np.ndarray:
    """Signed excess (..., 3) of gamma over the strokes in rad; 0 inside [lo, hi]."""
    lo = design.strokes[:, 0]
    hi = design.strokes[:, 1]
    return np.where(gamma < lo, gamma - lo, np.where(gamma > hi, gamma - hi, 0.0))


def inverse_kinematics(design: SSTDesign, R: ArrayLike) -> IKSolution:
    """Closed-form IK (Eq. 15) for orientations R, shape (..., 3, 3).

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices.
    """
    R = as_rotation_matrix(R)
    return _inverse_kinematics(design, R)


def _inverse_kinematics(design: SSTDesign, R: np.ndarray) -> IKSolution:
    s, t = branch_normals(design, R)
    vt = np.einsum("ij,...ij->...i", design.v, t)
    ut = np.einsum("ij,...ij->...i", design.u, t)
    gamma = np.arctan2(-vt, ut)
    c, sn = np.cos(gamma), np.sin(gamma)
    r = c[..., None] * design.v + sn[..., None] * design.u
    beta = np.arccos(np.clip(np.einsum("...ij,...j->...i", r, s), -1.0, 1.0))
    violation = stroke_violation(design, gamma)
    reachable = np.all(np.abs(violation) <= STROKE_TOL, axis=-1)
    violation = np.where(np.abs(violation) <= STROKE_TOL, 0.0, violation)
    return IKSolution(gamma=gamma, beta=beta, r=r, t=t, s=s, reachable=reachable, violation=violation)
