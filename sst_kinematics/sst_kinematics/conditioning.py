"""Jacobian and kinematic conditioning of the SST manipulator (Eqs. 17-22), batched.

Velocity relation (Eq. 17): J1 gamma_dot + J2 omega = 0 with omega the platform's angular
velocity in the base frame, J1 = diag(c_i), c_i = (r_i x t_i) . w_i (Eqs. 18, 20) and
J2 rows -(r_i x t_i)^T (Eq. 19); J = -J2^-1 J1 (Eq. 21), omega = J gamma_dot.
Derivation: f_i = r_i(gamma_i) . t_i(R) = 0 (Eq. 13); dr_i/dgamma_i = w_i x r_i and
dt_i/dt = omega x t_i give df_i = c_i dgamma_i - (r_i x t_i) . omega dt.

KCI = sigma_min / sigma_max of J (Eq. 22, eta_J = 1 / kappa_J). Writing n_i = r_i x t_i
(unit vectors; the kernel uses h_i n_i with h_i = hypot(u_i . t_i, v_i . t_i)) and N = [n_1; n_2; n_3], J = N^-1 diag(c), and J^-1 = diag(1/c) N has the
same KCI. The KCI is sqrt(lambda_min / lambda_max) of the Gram matrix of the rows
n_i / c_i, scaled by (c_1 c_2 c_3)^2 (entries |n_i|^2 (c_j c_k)^2 on the diagonal and
(n_i . n_j) c_i c_j c_k^2 off it, det = (c_1 c_2 c_3)^4 (det N)^2), from closed-form eigenvalues
(:mod:`.eigen3`). Both singularity types (some c_i = 0, or det N = 0) give KCI = 0 with no
division by zero.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .design import SSTDesign
from .eigen3 import symmetric_eigvals_3x3
from .inverse_kinematics import STROKE_TOL, _inverse_kinematics
from .rotations import ROTATION_TOL, as_rotation_matrix

ASSEMBLY_TOL = 1e-9
"""Tolerance on (s x r_i) . t_i (unit vectors) for the Eq. 1 branch test."""
CHUNK = 1 << 14
"""Orientations per chunk in the batched kernel (keeps temporaries in cache)."""


class IKConditioning(NamedTuple):
    """IK and conditioning of a batch of orientations; leg i at ``[..., i]``.

    Attributes:
        gamma: (..., 3) actuator angles in rad (Eq. 15).
        reachable: (...) bool, every gamma_i within its stroke (tolerance 1e-9 rad).
        violation: (..., 3) signed excess over the strokes in rad (0 inside).
        kci: (...) sigma_min / sigma_max of J (Eq. 22), 0 at a singularity.
        assembled: (...) bool, every r_i lies on its star branch E R_i as Eq. 1 requires,
            (s x r_i) . t_i >= 0. Eq. 15 alone also admits r_i on the branch's backward
            extension through E (s then lies outside the base triangle); such poses are
            stroke-feasible but not physical. The workspace counts ``reachable & assembled``.
    """

    gamma: np.ndarray
    reachable: np.ndarray
    violation: np.ndarray
    kci: np.ndarray
    assembled: np.ndarray


def _leg_constants(design: SSTDesign) -> list[tuple]:
    """Per leg: (a, b, v, u, w) with t_i = a R e_y - b R e_x (Eqs. 6, 9-10; s x t_1 = -R e_x)."""
    a1, a2, a3 = (float(x) for x in design.alpha)
    coeffs = [(1.0, 0.0), (np.cos(a3), np.sin(a3)), (np.cos(a2), -np.sin(a2))]
    legs = []
    for i, (a, b) in enumerate(coeffs):
        legs.append((float(a), float(b), tuple(map(float, design.v[i])), tuple(map(float, design.u[i])),
                     tuple(map(float, design.w[i]))))
    return legs


def _lin(coeffs: tuple, arrays: tuple) -> np.ndarray | float:
    """sum_k coeffs[k] * arrays[k], skipping exact zeros and unit factors (specialises to the design)."""
    out = None
    for c, a in zip(coeffs, arrays):
        if c == 0.0:
            continue
        term = a if c == 1.0 else (-a if c == -1.0 else c * a)
        out = term if out is None else out + term
    return 0.0 if out is None else out


def _atan2_half(y: np.ndarray, x: np.ndarray, r: np.ndarray, out: np.ndarray) -> np.ndarray:
    """atan2(y, x) with r = hypot(x, y), by the half-angle tangent (np.arctan is ~3x cheaper than np.arctan2).

    tan(a/2) = y / (r + x) for x >= 0 and (r - x) / y for x < 0 (no cancellation either way);
    x = -r, y = -0 gives -pi like atan2, and r = 0 gives 0.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(x >= 0.0, y / (r + x), (r - x) / y)
    np.arctan(t, out=out)
    out *= 2.0
    out[r == 0.0] = 0.0
    return out


def _kernel(design: SSTDesign, legs: list[tuple], ex: np.ndarray, ey: np.ndarray,
            want_kci: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """IK (+ KCI) from the columns R e_x, R e_y, each (3, n) component-major.

    Returns gamma (3, n), violation (3, n), kci (n,) or None, assembled (n,) bool.
    """
    n = ex.shape[1]
    gamma = np.empty((3, n))
    assembled = np.ones(n, dtype=bool)
    normals = []
    cs = []
    hs = []
    exc = (ex[0], ex[1], ex[2])
    eyc = (ey[0], ey[1], ey[2])
    for i, (a, b, v, u, w) in enumerate(legs):
        t = tuple(_lin((a, -b), (eyc[k], exc[k])) for k in range(3))
        vt = _lin(v, t)
        ut = _lin(u, t)
        h = ut * ut + vt * vt
        rh = np.sqrt(h)
        _atan2_half(-vt, ut, rh, out=gamma[i])
        # Eq. 1 sign: (s x r_i) . t_i = r_i . (t_i x s) = r_i . (a R e_x + b R e_y) >= 0
        dv = _lin(tuple(a * v[k] for k in range(3)) + tuple(b * v[k] for k in range(3)), exc + eyc)
        du = _lin(tuple(a * u[k] for k in range(3)) + tuple(b * u[k] for k in range(3)), exc + eyc)
        side = ut * dv - vt * du  # h (s x r_i) . t_i
        rh *= -ASSEMBLY_TOL
        assembled &= side >= rh
        if not want_kci:
            continue
        # h r_i = ut v - vt u (Eq. 12 with cos/sin of Eq. 15, h = hypot(ut, vt)); the KCI is
        # invariant to the per-leg scale h, so r_i is left unnormalised: n_i = h r_i x t_i.
        r = tuple(_lin((v[k], -u[k]), (ut, vt)) for k in range(3))
        hs.append(h)
        nv = (r[1] * t[2] - r[2] * t[1], r[2] * t[0] - r[0] * t[2], r[0] * t[1] - r[1] * t[0])
        normals.append(nv)
        cs.append(_lin(w, nv))
    violation = gamma - np.clip(gamma, design.strokes[:, 0:1], design.strokes[:, 1:2])
    violation *= np.abs(violation) > STROKE_TOL
    if not want_kci:
        return gamma, violation, None, assembled
    # Gram matrix of J^-1 = diag(1/c) N (rows n_i / c_i), scaled by (c1 c2 c3)^2 so that a
    # zero c_i gives a rank drop instead of a division by zero.
    c1, c2, c3 = cs
    n1, n2, n3 = normals
    c12, c13, c23 = c1 * c2, c1 * c3, c2 * c3
    d12 = n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2]
    d13 = n1[0] * n3[0] + n1[1] * n3[1] + n1[2] * n3[2]
    d23 = n2[0] * n3[0] + n2[1] * n3[1] + n2[2] * n3[2]
    detn = (n1[0] * (n2[1] * n3[2] - n2[2] * n3[1]) + n1[1] * (n2[2] * n3[0] - n2[0] * n3[2])
            + n1[2] * (n2[0] * n3[1] - n2[1] * n3[0]))
    detg = c12 * c3
    detg *= detg
    detg *= detn
    detg *= detg
    c12 *= c12
    c13 *= c13
    c23 *= c23
    lmin, _, lmax = symmetric_eigvals_3x3(hs[0] * c23, hs[1] * c13, hs[2] * c12,
                                          d12 * c1 * c2 * (c3 * c3), d13 * c1 * c3 * (c2 * c2),
                                          d23 * c2 * c3 * (c1 * c1), det=detg)
    with np.errstate(divide="ignore", invalid="ignore"):
        kci = lmin / lmax
    # fmax/fmin drop NaN (0/0 for a zero Gram matrix): KCI 0 there
    np.fmax(kci, 0.0, out=kci)
    np.fmin(kci, 1.0, out=kci)
    np.sqrt(kci, out=kci)
    return gamma, violation, kci, assembled


def _ik_kci_columns(design: SSTDesign, ex: np.ndarray, ey: np.ndarray, want_kci: bool = True,
                    chunk: int = CHUNK) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Chunked :func:`_kernel` over (3, n) column arrays; no validation."""
    legs = _leg_constants(design)
    n = ex.shape[1]
    if n <= chunk:
        return _kernel(design, legs, ex, ey, want_kci)
    gamma = np.empty((3, n))
    violation = np.empty((3, n))
    kci = np.empty(n) if want_kci else None
    assembled = np.empty(n, dtype=bool)
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        g, v, k, ok = _kernel(design, legs, ex[:, sl], ey[:, sl], want_kci)
        gamma[:, sl] = g
        violation[:, sl] = v
        assembled[sl] = ok
        if want_kci:
            kci[sl] = k
    return gamma, violation, kci, assembled


def _check_columns(ex: np.ndarray, ey: np.ndarray, ez: np.ndarray) -> None:
    """Reject NaN/Inf and non-rotations from the columns (3, n): unit, orthogonal, right-handed."""
    err = np.abs(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2] - 1.0)
    np.maximum(err, np.abs(ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2] - 1.0), out=err)
    np.maximum(err, np.abs(ex[0] * ey[0] + ex[1] * ey[1] + ex[2] * ey[2]), out=err)
    np.maximum(err, np.abs(ex[1] * ey[2] - ex[2] * ey[1] - ez[0]), out=err)
    np.maximum(err, np.abs(ex[2] * ey[0] - ex[0] * ey[2] - ez[1]), out=err)
    np.maximum(err, np.abs(ex[0] * ey[1] - ex[1] * ey[0] - ez[2]), out=err)
    worst = float(np.max(err, initial=0.0))
    if not worst <= ROTATION_TOL:  # NaN-safe
        if not np.all(np.isfinite(ex)) or not np.all(np.isfinite(ey)) or not np.all(np.isfinite(ez)):
            raise ValueError("rotation matrix contains NaN or Inf")
        raise ValueError(f"not a proper rotation matrix: orthonormality/handedness error {worst:.3g} > {ROTATION_TOL:g}")


def ik_kci(design: SSTDesign, R: ArrayLike, *, validate: bool = True) -> IKConditioning:
    """Batched IK (Eq. 15), stroke check and KCI (Eq. 22) for orientations R, shape (..., 3, 3).

    The fast path for large batches (workspace atlases): no (..., 3, 3) temporaries,
    closed-form singular values. ``validate=False`` skips the rotation-matrix check
    (for orientations the caller generated itself).

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices.
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices must have shape (..., 3, 3), got {R.shape}")
    shape = R.shape[:-2]
    flat = R.reshape(-1, 3, 3)
    cols = np.ascontiguousarray(flat[:, :, :2].transpose(2, 1, 0))  # (2, 3, n): R e_x, R e_y
    ex, ey = cols[0], cols[1]
    if validate:
        _check_columns(ex, ey, flat[:, :, 2].T)
    gamma, violation, kci, assembled = _ik_kci_columns(design, ex, ey)
    reachable = ~np.any(violation != 0.0, axis=0)
    return IKConditioning(gamma=gamma.T.reshape(shape + (3,)), reachable=reachable.reshape(shape),
                          violation=violation.T.reshape(shape + (3,)), kci=kci.reshape(shape),
                          assembled=assembled.reshape(shape))


def jacobian_matrices(design: SSTDesign, R: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(J1, J2) of Eqs. 18-20 for orientations R (..., 3, 3): J1 (..., 3, 3) diagonal, J2 (..., 3, 3)."""
    R = as_rotation_matrix(R)
    sol = _inverse_kinematics(design, R)
    n = np.cross(sol.r, sol.t)
    c = np.einsum("...ij,ij->...i", n, design.w)
    J1 = c[..., :, None] * np.eye(3)
    return J1, -n


def jacobian(design: SSTDesign, R: ArrayLike) -> np.ndarray:
    """J (..., 3, 3) with omega = J gamma_dot, omega in rad/s in the base frame (Eq. 21).

    J = -J2^-1 J1 = N^-1 diag(c). At a parallel singularity (det J2 = 0) the entries are
    not finite; check :func:`kci` (0 there) first.

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices.
    """
    R = as_rotation_matrix(R)
    sol = _inverse_kinematics(design, R)
    n = np.cross(sol.r, sol.t)
    c = np.einsum("...ij,ij->...i", n, design.w)
    n1, n2, n3 = n[..., 0, :], n[..., 1, :], n[..., 2, :]
    adj = np.stack([np.cross(n2, n3), np.cross(n3, n1), np.cross(n1, n2)], axis=-1)  # columns
    det = np.einsum("...i,...i->...", n1, np.cross(n2, n3))
    with np.errstate(divide="ignore", invalid="ignore"):
        return adj * c[..., None, :] / det[..., None, None]


def kci(design: SSTDesign, R: ArrayLike) -> np.ndarray:
    """Kinematic conditioning index sigma_min / sigma_max of J (Eq. 22), shape (...); 0 at singularities.

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices.
    """
    return ik_kci(design, R).kci
