"""Closed-form eigenvalues of symmetric 3x3 matrices (trigonometric method), batched.

Used for the singular values of the SST Jacobian: sigma_i(J)^2 are the
eigenvalues of a Gram matrix, so the KCI sigma_min / sigma_max (Eq. 22) needs no SVD.
Arrays are given component-wise (six arrays of any common shape) so large batches
stay contiguous and numpy never builds (..., 3, 3) temporaries.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

_SQRT3 = float(np.sqrt(3.0))
_PAIR_MIN = 16.0 * float(np.finfo(float).eps)
"""Refine lambda_min only when lambda_mid lambda_max exceeds this fraction of tr^2: the invariants carry an
absolute error of a few eps tr^2, so below it the matrix is rank <= 1 to rounding."""
_SMALL_PAIR = 1e-2
"""lambda_mid + lambda_min below this fraction of lambda_max: the two small roots come from the invariants."""
_SPLIT_MIN = 1e-4
"""... unless they are this close to a double root ((lambda_mid - lambda_min)^2 < this times their sum^2)."""


def symmetric_eigvals_3x3(a11: ArrayLike, a22: ArrayLike, a33: ArrayLike,
                          a12: ArrayLike, a13: ArrayLike, a23: ArrayLike,
                          det: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues (lambda_min, lambda_mid, lambda_max) of the symmetric matrices [[a11, a12, a13], ...].

    Trigonometric (Smith 1961) method: with q = tr/3, p = sqrt(|A - qI|_F^2 / 6) and
    B = (A - qI)/p, the eigenvalues are q + 2p cos(acos(det(B)/2)/3 + 2k pi/3). The
    acos argument is clamped to [-1, 1] and p = 0 (a multiple of the identity) gives
    three equal roots, so repeated roots never produce NaN.

    lambda_min is then refined as det / (lambda_mid lambda_max) through the invariants
    (trace, sum of principal minors), which keeps it accurate in the relative sense for a
    nearly singular positive semi-definite matrix. Two roots closer than ~1e-8 of the
    spread carry an error of order 1e-8 of the spread (the acos is ill-conditioned there).

    Args:
        a11, a22, a33, a12, a13, a23: array-like, broadcastable; the six distinct entries.
        det: optional determinant of A computed more accurately by the caller.

    Returns:
        three arrays of the broadcast shape, ascending.
    """
    a11, a22, a33, a12, a13, a23 = (np.asarray(a, dtype=float) for a in (a11, a22, a33, a12, a13, a23))
    tr = a11 + a22 + a33
    q = tr * (1.0 / 3.0)
    b11 = a11 - q
    b22 = a22 - q
    b33 = a33 - q
    s12, s13, s23 = a12 * a12, a13 * a13, a23 * a23
    p2 = (b11 * b11 + b22 * b22 + b33 * b33 + 2.0 * (s12 + s13 + s23)) * (1.0 / 6.0)
    p = np.sqrt(p2)
    detb = b11 * (b22 * b33 - s23) - a12 * (a12 * b33 - a23 * a13) + a13 * (a12 * a23 - b22 * a13)
    if det is None:
        det = a11 * (a22 * a33 - s23) - a12 * (a12 * a33 - a23 * a13) + a13 * (a12 * a23 - a22 * a13)
    minors = (a11 * a22 - s12) + (a11 * a33 - s13) + (a22 * a33 - s23)
    # p = 0 (multiple of I): detb = 0 too, so rr = 0 and the three roots equal q.
    rr = detb / np.maximum(2.0 * p * p2, 1e-300)
    np.clip(rr, -1.0, 1.0, out=rr)
    c = np.cos(np.arccos(rr) * (1.0 / 3.0))  # angle in [0, pi/3]: c in [1/2, 1]
    sn = np.sqrt(np.maximum(1.0 - c * c, 0.0))
    lmax = q + 2.0 * p * c
    lmin_t = q - p * (c + _SQRT3 * sn)  # q + 2p cos(angle + 2 pi / 3)
    # refine lambda_min = det / (lambda_mid lambda_max), lambda_mid lambda_max = M2 - lambda_min (tr - lambda_min).
    # With two roots tiny beside lambda_max (J near a singularity) the acos splits their sum wrongly, so there
    # lambda_mid comes from the invariants alone: the larger root of x^2 - s x + p, s = (M2 - det/lambda_max) /
    # lambda_max, p = det / lambda_max; not for a (near) double pair, where that quadratic is ill-conditioned
    with np.errstate(divide="ignore", invalid="ignore"):
        p_low = det / lmax
        s_low = (minors - p_low) / lmax
        disc = s_low * s_low - 4.0 * p_low
        low = (s_low < _SMALL_PAIR * lmax) & (disc > _SPLIT_MIN * (s_low * s_low))
        mid_low = 0.5 * (s_low + np.sqrt(np.maximum(disc, 0.0)))
        pair = np.where(low, mid_low * lmax, minors - lmin_t * (tr - lmin_t))
        lmin = np.where(pair > _PAIR_MIN * (tr * tr), det / pair, lmin_t)
    lmid = tr - lmax - lmin
    return lmin, lmid, lmax
