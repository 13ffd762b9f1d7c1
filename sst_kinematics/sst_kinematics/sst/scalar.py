"""Fast scalar path for one orientation: IK, KCI, stroke check and an FK solve on Python floats.

The ROS nodes call these once per message; everything is ``math`` on floats (no numpy
on 3-vectors; the cost of each is in docs/formulas.md) with the design's constants cached
as tuples in a :class:`ScalarKinematics` object.
Same formulas and conventions as the batched modules (Eqs. 5-21; quaternions in ROS
order (x, y, z, w); R given as 3 rows), so the two paths agree to rounding.

Example::

    kin = ScalarKinematics(SSTDesign.isotropic())
    res = kin.solve_quaternion((0.0, 0.0, 0.0, 1.0))
    res.gamma, res.reachable, res.kci
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..so3.array_ns import SCALAR
from ..so3.linalg3 import cofactors, inverse_times_diagonal
from ..so3.newton import SINGULAR_DET
from ..so3.quaternions import columns_from_quaternion_tuple, quaternion_from_columns
from ..so3.rotations import ROTATION_TOL, columns_from_zyz, rotation_error
from .design import SSTDesign
from .fk import BRANCH_TOL, FK_MAX_ITER, FK_MAX_STEP, FK_TOL, fk_columns
from .legs import dots_kci, jacobian_rows, leg_angles, leg_constants, leg_h2, scaled_r, solve

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class ScalarIK(NamedTuple):
    """IK of one orientation: actuator angles gamma (rad, Eq. 15), signed stroke excess (rad),
    reachable (all legs within strokes, tolerance ``STROKE_TOL``), KCI (Eq. 22, 0 at a singularity)
    and assembled (every r_i on its star branch, Eq. 1 sign; see
    :class:`sst_kinematics.IKConditioning`). ``feasible`` = reachable and assembled. ``hr`` and ``h`` (asked
    for with ``rows=True``, else None): the slider directions the KCI came from, h_i r_i (Eq. 12) and h_i
    (:func:`.legs.solve`), for the load singularity's det[r1 r2 r3] without recomputing r_i from gamma."""

    gamma: Vec3
    violation: Vec3
    reachable: bool
    kci: float
    assembled: bool
    hr: Mat3 | None = None
    h: Vec3 | None = None

    @property
    def feasible(self) -> bool:
        """The device can take this pose: within strokes and physically assembled."""
        return self.reachable and self.assembled


class ScalarFK(NamedTuple):
    """FK of one actuator vector: R (3 rows), quaternion (x, y, z, w) with w >= 0, converged, iterations; kci (Eq. 22)
    of the pose when asked for and converged, else None."""

    R: Mat3
    quaternion: tuple[float, float, float, float]
    converged: bool
    iterations: int
    kci: float | None = None


def matrix_columns(R: Sequence[Sequence[float]], check: bool = True) -> tuple[Vec3, Vec3, Vec3]:
    """Columns (R e_x, R e_y, R e_z) of a rotation given as 3 rows; with ``check``, reject NaN/Inf and
    non-rotations (|R^T R - I| or |R e_x x R e_y - R e_z| above ROTATION_TOL)."""
    if hasattr(R, "tolist"):
        R = R.tolist()
    try:
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    except (TypeError, ValueError):
        raise ValueError("rotation matrix must be 3 rows of 3 floats") from None
    cols = (r00, r10, r20), (r01, r11, r21), (r02, r12, r22)
    if check:
        err = rotation_error(SCALAR, *cols)
        if not err <= ROTATION_TOL:  # NaN for a NaN / Inf entry
            raise ValueError(f"not a proper rotation matrix (orthonormality/handedness error {err:.3g})")
    return cols


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


class ScalarKinematics:
    """The scalar IK / KCI / FK routines of one design (constants cached as float tuples).

    Orientations are rotation matrices R (3 rows of 3 floats, base <- platform frame) or
    quaternions (x, y, z, w); angles in rad. The formulas are those of :mod:`.legs` on
    :data:`~sst_kinematics.so3.array_ns.SCALAR`.
    """

    __slots__ = ("_k", "design", "home_columns")

    def __init__(self, design: SSTDesign) -> None:
        self.design = design
        self._k = leg_constants(design)
        th, ph, ps = design.home_orientation_zyz
        self.home_columns = columns_from_zyz(math.cos(th), math.sin(th), math.cos(ph), math.sin(ph), math.cos(ps),
                                        math.sin(ps))

    # ------------------------------------------------------------------ IK
    def ik(self, R: Sequence[Sequence[float]], check: bool = True) -> Vec3:
        """gamma (rad, Eq. 15) for a rotation matrix R (3 rows). Raises ValueError for a non-rotation."""
        ex, ey, _ = matrix_columns(R, check)
        return leg_angles(SCALAR, self._k, ex, ey)[3]

    def ik_quaternion(self, q: Sequence[float]) -> Vec3:
        """gamma (rad, Eq. 15) for a quaternion (x, y, z, w) (normalised here). Raises ValueError for NaN/zero."""
        ex, ey, _ = columns_from_quaternion_tuple(q)
        return leg_angles(SCALAR, self._k, ex, ey)[3]

    def solve(self, R: Sequence[Sequence[float]], check: bool = True) -> ScalarIK:
        """IK, stroke check, KCI and the Eq. 1 check for a rotation matrix R (3 rows)."""
        return ScalarIK(*solve(SCALAR, self._k, *matrix_columns(R, check)))

    def solve_quaternion(self, q: Sequence[float], *, unit: bool = False, rows: bool = False) -> ScalarIK:
        """IK, stroke check, KCI and the Eq. 1 check for a quaternion (x, y, z, w) (normalised here; with
        ``unit``, a quaternion the caller has validated: not checked again); ``rows``: also the r_i rows.

        Raises:
            ValueError: (not ``unit``) for NaN/Inf or a zero quaternion.
        """
        return ScalarIK(*solve(SCALAR, self._k, *columns_from_quaternion_tuple(q, check=not unit), True, rows))

    # ------------------------------------------------------------------ FK
    def fk(self, gamma: Sequence[float], initial: Sequence[float] | Sequence[Sequence[float]] | None = None,
           tol: float = FK_TOL, max_iter: int = FK_MAX_ITER, kci: bool = False) -> ScalarFK:
        """Newton on SO(3) for the pose with actuator angles gamma (rad), from ``initial``.

        ``initial`` is the previous pose (quaternion (x, y, z, w) or 3 rows) or None for
        the home pose. Warm-starting from the previous pose keeps the nearby assembly mode.
        The iteration of :func:`sst_kinematics.sst.fk` for one pose without the
        continuation: ``converged`` is True only if the residuals are below ``tol`` and the pose
        reproduces gamma through Eq. 15. With ``kci``, also the KCI of the pose (Eq. 22, from that check's leg
        dots: :func:`.legs.dots_kci`, as :meth:`solve_quaternion` computes it).

        Raises:
            ValueError: for non-finite gamma or a bad initial orientation.
        """
        g = tuple(map(float, gamma))
        if len(g) != 3 or not (math.isfinite(g[0]) and math.isfinite(g[1]) and math.isfinite(g[2])):
            raise ValueError(f"gamma must be 3 finite angles in rad, got {tuple(gamma)!r}")
        if initial is None:
            ex, ey, ez = self.home_columns
        elif len(initial) == 4:
            ex, ey, ez = columns_from_quaternion_tuple(initial)
        else:
            ex, ey, ez = matrix_columns(initial, True)
        sol = fk_columns(SCALAR, self._k, g, ex, ey, ez, tol=tol, max_iter=max_iter, max_step=FK_MAX_STEP)
        ex, ey, ez, it = sol.ex, sol.ey, sol.ez, sol.iterations
        converged = sol.residual <= tol
        k = None
        if converged:
            t, vts, uts, (b0, b1, b2) = leg_angles(SCALAR, self._k, ex, ey)
            converged = (abs(_wrap(b0 - g[0])) <= BRANCH_TOL and abs(_wrap(b1 - g[1])) <= BRANCH_TOL
                         and abs(_wrap(b2 - g[2])) <= BRANCH_TOL)
            if converged and kci:
                k = dots_kci(SCALAR, self._k, t, scaled_r(self._k, vts, uts), leg_h2(vts, uts))
        R = ((ex[0], ey[0], ez[0]), (ex[1], ey[1], ez[1]), (ex[2], ey[2], ez[2]))
        return ScalarFK(R, quaternion_from_columns(SCALAR, ex, ey, ez), converged, it, k)

    def jacobian(self, R: Sequence[Sequence[float]], check: bool = True) -> Mat3:
        """J (3 rows) with omega = J gamma_dot (Eq. 21). Raises ValueError at a parallel singularity (det J2 = 0)."""
        ex, ey, _ = matrix_columns(R, check)
        ns, cs = jacobian_rows(SCALAR, self._k, ex, ey)
        adj, det = cofactors(*ns)  # N^-1 = adj(N) / det N (Cramer)
        if abs(det) < SINGULAR_DET:
            raise ValueError("J2 is singular at this orientation (parallel singularity)")
        return inverse_times_diagonal(adj, det, cs)  # J = N^-1 diag(c), Eq. 21


_CACHE_ATTR = "_scalar_kinematics"


def scalar_kinematics(design: SSTDesign) -> ScalarKinematics:
    """The :class:`ScalarKinematics` of ``design``, built once and cached on the design object."""
    kin = design.__dict__.get(_CACHE_ATTR)
    if kin is None:
        kin = ScalarKinematics(design)
        object.__setattr__(design, _CACHE_ATTR, kin)
    return kin


def ik_scalar(design: SSTDesign, orientation: Sequence) -> ScalarIK:
    """IK + stroke check + KCI of one orientation: a quaternion (x, y, z, w) or a 3x3 rotation (rows).

    Raises:
        ValueError: for NaN/Inf, a zero quaternion or a non-rotation matrix.
    """
    kin = scalar_kinematics(design)
    if len(orientation) == 4:
        return kin.solve_quaternion(orientation)
    return kin.solve(orientation)


def fk_scalar(design: SSTDesign, gamma: Sequence[float], initial: Sequence | None = None) -> ScalarFK:
    """Scalar FK (see :meth:`ScalarKinematics.fk`): warm-start from ``initial`` (quaternion or rows) or home."""
    return scalar_kinematics(design).fk(gamma, initial)
