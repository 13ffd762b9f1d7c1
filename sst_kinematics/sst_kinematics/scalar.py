"""Fast scalar path for one orientation: IK, KCI, stroke check and an FK solve on Python floats.

The ROS nodes call these once per message, where numpy on 3-vectors costs tens of
microseconds per call in overhead alone; here everything is ``math`` on floats with
the design's constants cached as tuples in a :class:`ScalarKinematics` object.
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

from .codegen import linear_source
from .conditioning import ASSEMBLY_TOL
from .design import SSTDesign
from .eigen3 import _PAIR_MIN, _SMALL_PAIR, _SPLIT_MIN
from .inverse_kinematics import STROKE_TOL
from .rotations import ROTATION_TOL

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

FK_TOL = 1e-12
"""Convergence tolerance on the constraint residuals r_i . t_i (Eq. 13)."""
FK_MAX_ITER = 50
FK_MAX_STEP = 0.5
"""Largest Newton rotation step in rad (damping far from the solution)."""
BRANCH_TOL = 1e-9
"""A solved pose must reproduce gamma through Eq. 15 to this many rad (wrapped)."""


class ScalarIK(NamedTuple):
    """IK of one orientation: actuator angles gamma (rad, Eq. 15), signed stroke excess (rad),
    reachable (all legs within strokes, tolerance 1e-9 rad), KCI (Eq. 22, 0 at a singularity)
    and assembled (every r_i on its star branch, Eq. 1 sign; see
    :class:`sst_kinematics.IKConditioning`). ``feasible`` = reachable and assembled."""

    gamma: Vec3
    violation: Vec3
    reachable: bool
    kci: float
    assembled: bool

    @property
    def feasible(self) -> bool:
        """The device can take this pose: within strokes and physically assembled."""
        return self.reachable and self.assembled


class ScalarFK(NamedTuple):
    """FK of one actuator vector: R (3 rows), quaternion (x, y, z, w) with w >= 0, converged, iterations."""

    R: Mat3
    quaternion: tuple[float, float, float, float]
    converged: bool
    iterations: int


def _quat_columns(q: Sequence[float]) -> tuple[Vec3, Vec3]:
    x, y, z, w = (float(c) for c in q)
    n2 = x * x + y * y + z * z + w * w
    if not (math.isfinite(n2) and n2 > 1e-24):
        raise ValueError(f"quaternion must be finite and non-zero, got {tuple(q)!r}")
    s = 2.0 / n2
    ex = (1.0 - s * (y * y + z * z), s * (x * y + z * w), s * (x * z - y * w))
    ey = (s * (x * y - z * w), 1.0 - s * (x * x + z * z), s * (y * z + x * w))
    return ex, ey


def _matrix_columns(R: Sequence[Sequence[float]], check: bool) -> tuple[Vec3, Vec3]:
    """Columns R e_x, R e_y of a rotation given as 3 rows; with ``check``, reject NaN/Inf and
    non-rotations (|R^T R - I| or |R e_x x R e_y - R e_z| above ROTATION_TOL)."""
    if hasattr(R, "tolist"):
        R = R.tolist()
    try:
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    except (TypeError, ValueError):
        raise ValueError("rotation matrix must be 3 rows of 3 floats") from None
    if check:
        err = max(abs(r00 * r00 + r10 * r10 + r20 * r20 - 1.0), abs(r01 * r01 + r11 * r11 + r21 * r21 - 1.0),
                  abs(r00 * r01 + r10 * r11 + r20 * r21), abs(r10 * r21 - r20 * r11 - r02),
                  abs(r20 * r01 - r00 * r21 - r12), abs(r00 * r11 - r10 * r01 - r22))
        if not err <= ROTATION_TOL:  # also catches NaN / Inf
            raise ValueError(f"not a proper rotation matrix (orthonormality/handedness error {err:.3g})")
    return (r00, r10, r20), (r01, r11, r21)


def _quaternion_from_columns(ex: Vec3, ey: Vec3) -> tuple[float, float, float, float]:
    ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
    m00, m10, m20 = ex
    m01, m11, m21 = ey
    m02, m12, m22 = ez
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 >= m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0.0:
        n = -n
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


def _lin_src(coeffs: Sequence[float], names: Sequence[str]) -> str:
    """Source of sum_k coeffs[k] * names[k] (see :func:`.codegen.linear_source`)."""
    return linear_source(zip(coeffs, names))


_QUAT_PROLOGUE = """
    n2 = x * x + y * y + z * z + w * w
    if not 1e-24 < n2 < _INF:
        raise ValueError(f"quaternion must be finite and non-zero, got {(x, y, z, w)!r}")
    s = 2.0 / n2
    xs = x * s
    ys = y * s
    zs = z * s
    xx = x * xs
    yy = y * ys
    zz = z * zs
    xy = x * ys
    xz = x * zs
    yz = y * zs
    wx = w * xs
    wy = w * ys
    wz = w * zs
    ex0 = 1.0 - (yy + zz)
    ex1 = xy + wz
    ex2 = xz - wy
    ey0 = xy - wz
    ey1 = 1.0 - (xx + zz)
    ey2 = yz + wx
"""


def _generate(legs: tuple, lo: tuple, hi: tuple) -> dict:
    """Compile IK / IK+KCI functions specialised to one design (zero coefficients dropped).

    Returns a namespace with ``gamma_cols(ex0, ex1, ex2, ey0, ey1, ey2)``,
    ``gamma_quat(x, y, z, w)``, ``solve_cols(...)`` and ``solve_quat(...)``.
    """
    ik_lines, solve_lines = [], []
    cols = ("ex0", "ex1", "ex2", "ey0", "ey1", "ey2")
    for i, (a, b, v, u, w) in enumerate(legs):
        # v . t_i = sum_k (a v_k) ey_k - (b v_k) ex_k  (t_i = a R e_y - b R e_x, Eqs. 6, 9-10)
        vc = [-b * v[k] for k in range(3)] + [a * v[k] for k in range(3)]
        uc = [-b * u[k] for k in range(3)] + [a * u[k] for k in range(3)]
        ik_lines.append(f"    vt{i} = {_lin_src(vc, cols)}")
        ik_lines.append(f"    ut{i} = {_lin_src(uc, cols)}")
        ik_lines.append(f"    g{i} = atan2(-vt{i}, ut{i})")
        for k in range(3):
            solve_lines.append(f"    t{i}{k} = {_lin_src((-b, a), (cols[k], cols[3 + k]))}")
        for k in range(3):
            solve_lines.append(f"    r{i}{k} = {_lin_src((v[k], -u[k]), (f'ut{i}', f'vt{i}'))}")
        solve_lines.append(f"    h{i} = ut{i} * ut{i} + vt{i} * vt{i}")
        dvc = [a * v[k] for k in range(3)] + [b * v[k] for k in range(3)]
        duc = [a * u[k] for k in range(3)] + [b * u[k] for k in range(3)]
        solve_lines.append(f"    side{i} = ut{i} * ({_lin_src(dvc, cols)}) - vt{i} * ({_lin_src(duc, cols)})")
        solve_lines.append(f"    n{i}0 = r{i}1 * t{i}2 - r{i}2 * t{i}1")
        solve_lines.append(f"    n{i}1 = r{i}2 * t{i}0 - r{i}0 * t{i}2")
        solve_lines.append(f"    n{i}2 = r{i}0 * t{i}1 - r{i}1 * t{i}0")
        solve_lines.append(f"    c{i} = {_lin_src(w, (f'n{i}0', f'n{i}1', f'n{i}2'))}")
    viol = []
    for i in range(3):
        viol.append(f"    e{i} = g{i} - {lo[i]!r} if g{i} < {lo[i]!r} else (g{i} - {hi[i]!r} if g{i} > {hi[i]!r} else 0.0)")
        viol.append(f"    if -{STROKE_TOL!r} <= e{i} <= {STROKE_TOL!r}:\n        e{i} = 0.0")
    finish = [_KCI_SRC.rstrip("\n"),
              "    return _ScalarIK((g0, g1, g2), (e0, e1, e2), e0 == 0.0 and e1 == 0.0 and e2 == 0.0, kci,",
              f"                     side0 >= -{ASSEMBLY_TOL!r} * sqrt(h0) and side1 >= -{ASSEMBLY_TOL!r} * sqrt(h1)"
              f" and side2 >= -{ASSEMBLY_TOL!r} * sqrt(h2))"]
    ik_body = "\n".join(ik_lines) + "\n    return (g0, g1, g2)\n"
    solve_body = "\n".join(ik_lines + solve_lines + viol + finish) + "\n"
    src = ("def gamma_cols(ex0, ex1, ex2, ey0, ey1, ey2):\n" + ik_body
           + "def gamma_quat(x, y, z, w):\n" + _QUAT_PROLOGUE + ik_body
           + "def solve_cols(ex0, ex1, ex2, ey0, ey1, ey2):\n" + solve_body
           + "def solve_quat(x, y, z, w):\n" + _QUAT_PROLOGUE + solve_body)
    ns: dict = dict(_KCI_NS, atan2=math.atan2, _INF=math.inf, _ScalarIK=ScalarIK)
    exec(compile(src, "<sst_kinematics.scalar generated>", "exec"), ns)
    ns["__source__"] = src
    return ns


class ScalarKinematics:
    """Per-design cache of constants (Python tuples) and the scalar IK / KCI / FK routines.

    Orientations are rotation matrices R (3 rows of 3 floats, base <- platform frame) or
    quaternions (x, y, z, w); angles in rad.
    """

    __slots__ = ("_gen", "_hi", "_legs", "_lo", "design", "home_columns")

    def __init__(self, design: SSTDesign) -> None:
        a1, a2, a3 = (float(x) for x in design.alpha)
        coeffs = ((1.0, 0.0), (math.cos(a3), math.sin(a3)), (math.cos(a2), -math.sin(a2)))
        self._legs = tuple(
            (a, b, tuple(map(float, design.v[i])), tuple(map(float, design.u[i])), tuple(map(float, design.w[i])))
            for i, (a, b) in enumerate(coeffs))
        self._lo = tuple(float(x) for x in design.strokes[:, 0])
        self._hi = tuple(float(x) for x in design.strokes[:, 1])
        self.design = design
        self._gen = _generate(self._legs, self._lo, self._hi)
        th, ph, ps = design.home_orientation_zyz
        ct, st, cf, sf, cp, sp = (math.cos(th), math.sin(th), math.cos(ph), math.sin(ph), math.cos(ps), math.sin(ps))
        self.home_columns = ((ct * cf * cp - st * sp, st * cf * cp + ct * sp, -sf * cp),
                             (-ct * cf * sp - st * cp, -st * cf * sp + ct * cp, sf * sp))

    # ------------------------------------------------------------------ IK
    def _gamma(self, ex: Vec3, ey: Vec3) -> Vec3:
        return self._gen["gamma_cols"](*ex, *ey)

    def ik(self, R: Sequence[Sequence[float]], check: bool = True) -> Vec3:
        """gamma (rad, Eq. 15) for a rotation matrix R (3 rows). Raises ValueError for a non-rotation."""
        ex, ey = _matrix_columns(R, check)
        return self._gen["gamma_cols"](*ex, *ey)

    def ik_quaternion(self, q: Sequence[float]) -> Vec3:
        """gamma (rad, Eq. 15) for a quaternion (x, y, z, w) (normalised here). Raises ValueError for NaN/zero."""
        x, y, z, w = q
        return self._gen["gamma_quat"](float(x), float(y), float(z), float(w))

    def solve(self, R: Sequence[Sequence[float]], check: bool = True) -> ScalarIK:
        """IK, stroke check and KCI for a rotation matrix R (3 rows)."""
        ex, ey = _matrix_columns(R, check)
        return self._gen["solve_cols"](*ex, *ey)

    def solve_quaternion(self, q: Sequence[float]) -> ScalarIK:
        """IK, stroke check and KCI for a quaternion (x, y, z, w)."""
        x, y, z, w = q
        return self._gen["solve_quat"](float(x), float(y), float(z), float(w))

    @property
    def generated_source(self) -> str:
        """The Python source of the design-specialised IK functions (for inspection)."""
        return self._gen["__source__"]

    # ------------------------------------------------------------------ FK
    def fk(self, gamma: Sequence[float], initial: Sequence[float] | Sequence[Sequence[float]] | None = None,
           tol: float = FK_TOL, max_iter: int = FK_MAX_ITER) -> ScalarFK:
        """Newton on SO(3) for the pose with actuator angles gamma (rad), from ``initial``.

        ``initial`` is the previous pose (quaternion (x, y, z, w) or 3 rows) or None for
        the home pose. Warm-starting from the previous pose keeps the nearby assembly mode.
        Same iteration as :func:`sst_kinematics.forward_kinematics` (one pose, no continuation):
        ``converged`` is True only if the residuals are below ``tol`` and the pose
        reproduces gamma through Eq. 15.

        Raises:
            ValueError: for non-finite gamma or a bad initial orientation.
        """
        g = tuple(float(x) for x in gamma)
        if len(g) != 3 or not all(math.isfinite(x) for x in g):
            raise ValueError(f"gamma must be 3 finite angles in rad, got {tuple(gamma)!r}")
        if initial is None:
            ex, ey = self.home_columns
        elif len(initial) == 4:
            ex, ey = _quat_columns(initial)
        else:
            ex, ey = _matrix_columns(initial, True)
        rs = []
        for (_, _, v, u, _), gi in zip(self._legs, g):
            c, s = math.cos(gi), math.sin(gi)
            rs.append((c * v[0] + s * u[0], c * v[1] + s * u[1], c * v[2] + s * u[2]))
        converged = False
        it = 0
        for it in range(max_iter + 1):
            f = []
            ns = []
            for (a, b, _, _, _), r in zip(self._legs, rs):
                t = (a * ey[0] - b * ex[0], a * ey[1] - b * ex[1], a * ey[2] - b * ex[2])
                f.append(r[0] * t[0] + r[1] * t[1] + r[2] * t[2])
                ns.append((r[1] * t[2] - r[2] * t[1], r[2] * t[0] - r[0] * t[2], r[0] * t[1] - r[1] * t[0]))
            if max(abs(f[0]), abs(f[1]), abs(f[2])) <= tol:
                converged = True
                break
            if it == max_iter:
                break
            # f(Exp(dw) R) ~ f - N dw  =>  N dw = f (Cramer's rule)
            d = _solve3(ns, f)
            if d is None:
                break
            ang = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            if ang > FK_MAX_STEP:
                k = FK_MAX_STEP / ang
                d = (d[0] * k, d[1] * k, d[2] * k)
                ang = FK_MAX_STEP
            ex, ey = _rotate(d, ang, ex), _rotate(d, ang, ey)
            ex, ey = _orthonormalise(ex, ey)
        if converged:
            back = self._gamma(ex, ey)
            converged = all(abs(_wrap(x - y)) <= BRANCH_TOL for x, y in zip(back, g))
        ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
        R = ((ex[0], ey[0], ez[0]), (ex[1], ey[1], ez[1]), (ex[2], ey[2], ez[2]))
        return ScalarFK(R, _quaternion_from_columns(ex, ey), converged, it)

    def jacobian(self, R: Sequence[Sequence[float]], check: bool = True) -> Mat3:
        """J (3 rows) with omega = J gamma_dot (Eq. 21). Raises ValueError at a parallel singularity (det J2 = 0)."""
        ex, ey = _matrix_columns(R, check)
        ns, cs = [], []
        for a, b, v, u, w in self._legs:
            t = (a * ey[0] - b * ex[0], a * ey[1] - b * ex[1], a * ey[2] - b * ex[2])
            vt = v[0] * t[0] + v[1] * t[1] + v[2] * t[2]
            ut = u[0] * t[0] + u[1] * t[1] + u[2] * t[2]
            h = math.hypot(ut, vt)
            r = ((ut * v[0] - vt * u[0]) / h, (ut * v[1] - vt * u[1]) / h, (ut * v[2] - vt * u[2]) / h)
            n = (r[1] * t[2] - r[2] * t[1], r[2] * t[0] - r[0] * t[2], r[0] * t[1] - r[1] * t[0])
            ns.append(n)
            cs.append(n[0] * w[0] + n[1] * w[1] + n[2] * w[2])
        cols = []
        for j in range(3):
            e = [0.0, 0.0, 0.0]
            e[j] = cs[j]
            col = _solve3(ns, e)
            if col is None:
                raise ValueError("J2 is singular at this orientation (parallel singularity)")
            cols.append(col)
        return tuple((cols[0][i], cols[1][i], cols[2][i]) for i in range(3))


def _solve3(ns: list, f: Sequence[float]) -> Vec3 | None:
    """x with N x = f, N rows ns (Cramer's rule); None if N is numerically singular."""
    n1, n2, n3 = ns
    c23 = (n2[1] * n3[2] - n2[2] * n3[1], n2[2] * n3[0] - n2[0] * n3[2], n2[0] * n3[1] - n2[1] * n3[0])
    c31 = (n3[1] * n1[2] - n3[2] * n1[1], n3[2] * n1[0] - n3[0] * n1[2], n3[0] * n1[1] - n3[1] * n1[0])
    c12 = (n1[1] * n2[2] - n1[2] * n2[1], n1[2] * n2[0] - n1[0] * n2[2], n1[0] * n2[1] - n1[1] * n2[0])
    det = n1[0] * c23[0] + n1[1] * c23[1] + n1[2] * c23[2]
    if abs(det) < 1e-14:
        return None
    f1, f2, f3 = f
    return ((f1 * c23[0] + f2 * c31[0] + f3 * c12[0]) / det, (f1 * c23[1] + f2 * c31[1] + f3 * c12[1]) / det,
            (f1 * c23[2] + f2 * c31[2] + f3 * c12[2]) / det)


def _rotate(d: Vec3, ang: float, x: Vec3) -> Vec3:
    """Rodrigues (Eq. 4): rotate x by the rotation vector d (|d| = ang, rad)."""
    if ang < 1e-300:
        return x
    k = (d[0] / ang, d[1] / ang, d[2] / ang)
    c, s = math.cos(ang), math.sin(ang)
    kx = k[0] * x[0] + k[1] * x[1] + k[2] * x[2]
    cr = (k[1] * x[2] - k[2] * x[1], k[2] * x[0] - k[0] * x[2], k[0] * x[1] - k[1] * x[0])
    m = kx * (1.0 - c)
    return (x[0] * c + cr[0] * s + k[0] * m, x[1] * c + cr[1] * s + k[1] * m, x[2] * c + cr[2] * s + k[2] * m)


def _orthonormalise(ex: Vec3, ey: Vec3) -> tuple[Vec3, Vec3]:
    nx = math.sqrt(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2])
    ex = (ex[0] / nx, ex[1] / nx, ex[2] / nx)
    p = ex[0] * ey[0] + ex[1] * ey[1] + ex[2] * ey[2]
    ey = (ey[0] - p * ex[0], ey[1] - p * ex[1], ey[2] - p * ex[2])
    ny = math.sqrt(ey[0] * ey[0] + ey[1] * ey[1] + ey[2] * ey[2])
    return ex, (ey[0] / ny, ey[1] / ny, ey[2] / ny)


_KCI_SRC = """
    d01 = n00 * n10 + n01 * n11 + n02 * n12
    d02 = n00 * n20 + n01 * n21 + n02 * n22
    d12 = n10 * n20 + n11 * n21 + n12 * n22
    detn = (n00 * (n11 * n22 - n12 * n21) + n01 * (n12 * n20 - n10 * n22) + n02 * (n10 * n21 - n11 * n20))
    c01 = c0 * c1
    c02 = c0 * c2
    c12 = c1 * c2
    q2 = c01 * c2
    det = q2 * q2 * detn
    det = det * det
    a11 = h0 * (c12 * c12)
    a22 = h1 * (c02 * c02)
    a33 = h2 * (c01 * c01)
    a12 = d01 * c01 * (c2 * c2)
    a13 = d02 * c02 * (c1 * c1)
    a23 = d12 * c12 * (c0 * c0)
    tr = a11 + a22 + a33
    q = tr * 0.3333333333333333
    b11 = a11 - q
    b22 = a22 - q
    b33 = a33 - q
    s12 = a12 * a12
    s13 = a13 * a13
    s23 = a23 * a23
    p2 = (b11 * b11 + b22 * b22 + b33 * b33 + 2.0 * (s12 + s13 + s23)) * 0.16666666666666666
    p = sqrt(p2)
    detb = b11 * (b22 * b33 - s23) - a12 * (a12 * b33 - a23 * a13) + a13 * (a12 * a23 - b22 * a13)
    minors = (a11 * a22 - s12) + (a11 * a33 - s13) + (a22 * a33 - s23)
    rr = detb / max(2.0 * p * p2, 1e-300)
    rr = -1.0 if rr < -1.0 else (1.0 if rr > 1.0 else rr)
    cc = cos(acos(rr) * 0.3333333333333333)
    sn = sqrt(max(1.0 - cc * cc, 0.0))
    lmax = q + 2.0 * p * cc
    lmin = q - p * (cc + _SQRT3 * sn)
    pair = minors - lmin * (tr - lmin)
    if lmax > 0.0:
        p_low = det / lmax
        s_low = (minors - p_low) / lmax
        disc = s_low * s_low - 4.0 * p_low
        if s_low < _SMALL_PAIR * lmax and disc > _SPLIT_MIN * (s_low * s_low):
            pair = 0.5 * (s_low + sqrt(disc)) * lmax
    if pair > _PAIR_MIN * (tr * tr):
        lmin = det / pair
    if lmax > 0.0 and lmin > 0.0:
        kci = lmin / lmax
        kci = sqrt(kci) if kci < 1.0 else 1.0
    else:
        kci = 0.0
"""
"""KCI from h_i n_i, h_i c_i and h_i^2 (names n{leg}{k}, c{leg}, h{leg}; see :mod:`.conditioning`):
the scalar twin of :func:`sst_kinematics.eigen3.symmetric_eigvals_3x3` (same operations)."""

_KCI_NS: dict = {"sqrt": math.sqrt, "cos": math.cos, "acos": math.acos, "_SQRT3": math.sqrt(3.0),
                 "_PAIR_MIN": _PAIR_MIN, "_SMALL_PAIR": _SMALL_PAIR, "_SPLIT_MIN": _SPLIT_MIN}
exec(compile("def _kci_from_normals(n0, n1, n2, c0, c1, c2, h0, h1, h2):\n"
             "    n00, n01, n02 = n0\n    n10, n11, n12 = n1\n    n20, n21, n22 = n2\n" + _KCI_SRC
             + "    return kci\n", "<sst_kinematics.scalar kci>", "exec"), _KCI_NS)
_kci_from_normals = _KCI_NS["_kci_from_normals"]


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
