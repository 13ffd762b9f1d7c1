"""The SST leg formulas, written once, component-wise over an array namespace (Eqs. 1, 5-22).

Every function takes the columns R e_x, R e_y (and R e_z) of the platform orientation R as
3-tuples of components, each a float (one pose, :data:`~sst_kinematics.so3.array_ns.SCALAR`) or a
numpy array (a batch, :data:`~sst_kinematics.so3.array_ns.NUMPY`), so the nodes' per-message path
and the batched workspace kernels run the same source. Leg i, with the design's constants
(v_i, u_i, w_i) of :class:`LegConstants`:

* t_1 = R e_y, t_2 = cos(alpha_3) t_1 + sin(alpha_3) s x t_1, t_3 = cos(alpha_2) t_1 - sin(alpha_2) s x t_1
  with s = R e_z and s x t_1 = -R e_x (Eqs. 5-10), so t_i = a_i R e_y - b_i R e_x;
* gamma_i = atan2(-v_i . t_i, u_i . t_i) (Eq. 15), h_i = hypot(u_i . t_i, v_i . t_i);
* h_i r_i = (u_i . t_i) v_i - (v_i . t_i) u_i (Eq. 12 with the cos and sin of Eq. 15);
* beta_i = acos(r_i . s) (Eq. 16), the arcs E R_i of the star branches;
* Jacobian rows n_i = r_i x t_i and c_i = n_i . w_i (Eqs. 18-20), J = N^-1 diag(c) (Eq. 21,
  :func:`~sst_kinematics.so3.linalg3.inverse_times_diagonal` of the cofactors of N);
* assembled (the sign of Eq. 1): (s x r_i) . t_i >= 0. With h_i r_i = t_i x w_i this is
  (t_i x w_i) . (t_i x s) / h_i = (w_i . s) / h_i (|t_i| = 1, t_i . s = 0): s on the inner side of
  the base edge P_i P_i+1;
* KCI = sigma_min / sigma_max of J (Eq. 22) = sqrt(lambda_min / lambda_max) of the Gram matrix of
  the rows n_i / c_i of J^-1, scaled by (c_1 c_2 c_3)^2 so a zero c_i is a rank drop, not a
  division by zero. The KCI is invariant to the per-leg scale h_i, so the kernel uses h_i n_i
  and h_i c_i (entries h_i^2 (c_j c_k)^2 on the diagonal, (n_i . n_j) c_i c_j c_k^2 off it,
  det = (c_1 c_2 c_3)^4 (det N)^2), eigenvalues by :func:`~sst_kinematics.so3.eigen3.eigvals_3x3`.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

from ..mechanism import STROKE_TOL
from ..so3.array_ns import SCALAR, fold
from ..so3.eigen3 import eigvals_3x3
from .design import SSTDesign

Vec3 = tuple[float, float, float]

ASSEMBLY_TOL = 1e-9
"""Tolerance on (s x r_i) . t_i (unit vectors) for the Eq. 1 branch test."""


@dataclass(frozen=True)
class LegConstants:
    """Per-design constants of the leg formulas as floats, built once (:func:`leg_constants`).

    Attributes:
        v, u, w: per leg, the unit vectors v_i, u_i = w_i x v_i, w_i (Eqs. 2, 12) as 3-tuples.
        t23: ((a_2, b_2), (a_3, b_3)) with t_i = a_i R e_y - b_i R e_x (Eqs. 9-10).
        lo, hi: stroke limits of gamma_i in rad.
    """

    v: tuple[Vec3, Vec3, Vec3]
    u: tuple[Vec3, Vec3, Vec3]
    w: tuple[Vec3, Vec3, Vec3]
    t23: tuple[tuple[float, float], tuple[float, float]]
    lo: Vec3
    hi: Vec3


def leg_constants(design: SSTDesign, folded: bool = False) -> LegConstants:
    """The :class:`LegConstants` of ``design``, built once and cached on the design object.

    ``folded``: v, u, w entries exactly 0 or 1 as :data:`~sst_kinematics.so3.array_ns.ZERO` /
    :data:`~sst_kinematics.so3.array_ns.ONE` (for :data:`~sst_kinematics.so3.array_ns.NUMPY_FAST`).
    """
    attr = "_leg_constants_folded" if folded else "_leg_constants"
    k = design.__dict__.get(attr)
    if k is None:
        _, a2, a3 = (float(x) for x in design.alpha)
        conv = fold if folded else float

        def rows(m):
            return tuple(tuple(conv(float(x)) for x in row) for row in m)

        k = LegConstants(v=rows(design.v), u=rows(design.u), w=rows(design.w),
                         t23=star_coefficients(SCALAR, a2, a3),
                         lo=tuple(float(x) for x in design.strokes[:, 0]),
                         hi=tuple(float(x) for x in design.strokes[:, 1]))
        object.__setattr__(design, attr, k)
    return k


def star_coefficients(xp: SimpleNamespace, alpha_2: object, alpha_3: object) -> tuple[tuple, tuple]:
    """((a_2, b_2), (a_3, b_3)) = ((cos alpha_3, sin alpha_3), (cos alpha_2, -sin alpha_2)): t_i = a_i R e_y - b_i R e_x
    (Eqs. 9-10) from the star angles in rad (floats, or arrays / complex over ``xp`` for the error model's complex step)."""
    return (xp.cos(alpha_3), xp.sin(alpha_3)), (xp.cos(alpha_2), -xp.sin(alpha_2))


def branch_normals(k: LegConstants, ex: tuple, ey: tuple) -> tuple[tuple, tuple, tuple]:
    """(t_1, t_2, t_3): the unit normals t_i = a_i R e_y - b_i R e_x of the branch planes O E R_i
    (Eqs. 6, 9-10), each 3 components."""
    (a2, b2), (a3, b3) = k.t23
    ex0, ex1, ex2 = ex
    ey0, ey1, ey2 = ey
    return (ey, (a2 * ey0 - b2 * ex0, a2 * ey1 - b2 * ex1, a2 * ey2 - b2 * ex2),
            (a3 * ey0 - b3 * ex0, a3 * ey1 - b3 * ex1, a3 * ey2 - b3 * ex2))


def leg_dots(k: LegConstants, ex: tuple, ey: tuple) -> tuple[tuple, tuple, tuple]:
    """(t, vt, ut): the normals t_i of :func:`branch_normals` and vt_i = v_i . t_i, ut_i = u_i . t_i."""
    t = branch_normals(k, ex, ey)
    (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = k.v
    (u00, u01, u02), (u10, u11, u12), (u20, u21, u22) = k.u
    (t00, t01, t02), (t10, t11, t12), (t20, t21, t22) = t
    return t, (v00 * t00 + v01 * t01 + v02 * t02, v10 * t10 + v11 * t11 + v12 * t12,
               v20 * t20 + v21 * t21 + v22 * t22), (u00 * t00 + u01 * t01 + u02 * t02,
                                                     u10 * t10 + u11 * t11 + u12 * t12,
                                                     u20 * t20 + u21 * t21 + u22 * t22)


def leg_angles(xp: SimpleNamespace, k: LegConstants, ex: tuple, ey: tuple) -> tuple[tuple, tuple, tuple, tuple]:
    """(t, vt, ut, gamma): :func:`leg_dots` and the actuator angles of :func:`leg_gamma`."""
    t, vts, uts = leg_dots(k, ex, ey)
    return t, vts, uts, leg_gamma(xp, vts, uts)


def leg_gamma(xp: SimpleNamespace, vts: tuple, uts: tuple) -> tuple:
    """gamma_i = atan2(-v_i . t_i, u_i . t_i) in rad, in (-pi, pi] (Eq. 15)."""
    atan2 = xp.atan2
    return (atan2(-vts[0], uts[0]), atan2(-vts[1], uts[1]), atan2(-vts[2], uts[2]))


def scaled_r(k: LegConstants, vts: tuple, uts: tuple) -> tuple:
    """h_i r_i = (u_i . t_i) v_i - (v_i . t_i) u_i: Eq. 12 with the cos and sin of Eq. 15 times h_i."""
    (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = k.v
    (u00, u01, u02), (u10, u11, u12), (u20, u21, u22) = k.u
    vt0, vt1, vt2 = vts
    ut0, ut1, ut2 = uts
    return ((v00 * ut0 - u00 * vt0, v01 * ut0 - u01 * vt0, v02 * ut0 - u02 * vt0),
            (v10 * ut1 - u10 * vt1, v11 * ut1 - u11 * vt1, v12 * ut1 - u12 * vt1),
            (v20 * ut2 - u20 * vt2, v21 * ut2 - u21 * vt2, v22 * ut2 - u22 * vt2))


def slider_directions(xp: SimpleNamespace, k: LegConstants, gamma: tuple) -> tuple:
    """r_i = cos(gamma_i) v_i + sin(gamma_i) u_i (Eq. 12) from the actuator angles gamma (rad): the unit
    vectors O R_i of the sliders, three 3-tuples of components (floats or arrays over ``xp``).

    The same vectors as :func:`unit_r`, which takes cos and sin of gamma from the pose (Eq. 15)
    instead: FK, drawing and the load singularity start from gamma, IK from the pose.
    """
    (v00, v01, v02), (v10, v11, v12), (v20, v21, v22) = k.v
    (u00, u01, u02), (u10, u11, u12), (u20, u21, u22) = k.u
    cos, sin = xp.cos, xp.sin
    g0, g1, g2 = gamma
    c0, s0, c1, s1, c2, s2 = cos(g0), sin(g0), cos(g1), sin(g1), cos(g2), sin(g2)
    return ((c0 * v00 + s0 * u00, c0 * v01 + s0 * u01, c0 * v02 + s0 * u02),
            (c1 * v10 + s1 * u10, c1 * v11 + s1 * u11, c1 * v12 + s1 * u12),
            (c2 * v20 + s2 * u20, c2 * v21 + s2 * u21, c2 * v22 + s2 * u22))


def unit_r(xp: SimpleNamespace, k: LegConstants, vts: tuple, uts: tuple) -> tuple[tuple, tuple]:
    """(r, h): the unit vectors r_i (Eq. 12, :func:`scaled_r` / h_i) and h_i = hypot(u_i . t_i, v_i . t_i).

    Where t_i is along w_i (h_i = 0, gamma_i = atan2(0, 0) = 0), r_i = v_i.
    """
    sqrt = xp.sqrt
    (vt0, vt1, vt2), (ut0, ut1, ut2) = vts, uts
    h0, h1, h2 = sqrt(ut0 * ut0 + vt0 * vt0), sqrt(ut1 * ut1 + vt1 * vt1), sqrt(ut2 * ut2 + vt2 * vt2)
    z0, z1, z2 = h0 == 0.0, h1 == 0.0, h2 == 0.0  # then ut = vt = 0: r_i = (1 v_i - 0 u_i) / 1
    (x0, y0, w0), (x1, y1, w1), (x2, y2, w2) = scaled_r(k, vts, (ut0 + z0, ut1 + z1, ut2 + z2))
    d0, d1, d2 = h0 + z0, h1 + z1, h2 + z2
    return ((x0 / d0, y0 / d0, w0 / d0), (x1 / d1, y1 / d1, w1 / d1), (x2 / d2, y2 / d2, w2 / d2)), (h0, h1, h2)


def branch_arcs(xp: SimpleNamespace, rs: tuple, ez: tuple) -> tuple:
    """beta_i = acos(r_i . s) in rad (Eq. 16): the arcs E R_i of the star branches, from the unit r_i and
    s = R e_z (components; the dot product clipped to [-1, 1])."""
    acos, clip = xp.acos, xp.clip
    (q00, q01, q02), (q10, q11, q12), (q20, q21, q22) = rs
    ez0, ez1, ez2 = ez
    return (acos(clip(q00 * ez0 + q01 * ez1 + q02 * ez2, -1.0, 1.0)),
            acos(clip(q10 * ez0 + q11 * ez1 + q12 * ez2, -1.0, 1.0)), acos(clip(q20 * ez0 + q21 * ez1 + q22 * ez2, -1.0, 1.0)))


def normal_rows(k: LegConstants, t: tuple, rs: tuple) -> tuple[tuple, tuple]:
    """(n, c): n_i = r_i x t_i, the rows of N = -J2 (Eq. 19), and c_i = n_i . w_i (J1 = diag(c), Eqs. 18, 20)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rs
    (t00, t01, t02), (t10, t11, t12), (t20, t21, t22) = t
    (w00, w01, w02), (w10, w11, w12), (w20, w21, w22) = k.w
    # the three cross products written out (no linalg3.cross calls): this is the per-pose IK path
    n00 = r01 * t02 - r02 * t01
    n01 = r02 * t00 - r00 * t02
    n02 = r00 * t01 - r01 * t00
    n10 = r11 * t12 - r12 * t11
    n11 = r12 * t10 - r10 * t12
    n12 = r10 * t11 - r11 * t10
    n20 = r21 * t22 - r22 * t21
    n21 = r22 * t20 - r20 * t22
    n22 = r20 * t21 - r21 * t20
    return (((n00, n01, n02), (n10, n11, n12), (n20, n21, n22)),
            (w00 * n00 + w01 * n01 + w02 * n02, w10 * n10 + w11 * n11 + w12 * n12, w20 * n20 + w21 * n21 + w22 * n22))


def jacobian_rows(xp: SimpleNamespace, k: LegConstants, ex: tuple, ey: tuple) -> tuple[tuple, tuple]:
    """(n, c) of :func:`normal_rows` with the unit r_i: J = N^-1 diag(c) (Eq. 21)."""
    t, vts, uts = leg_dots(k, ex, ey)
    return normal_rows(k, t, unit_r(xp, k, vts, uts)[0])


def assembled(k: LegConstants, ez: tuple, hs: tuple) -> object:
    """Eq. 1's sign for every leg: (s x r_i) . t_i = (w_i . s) / h_i >= -ASSEMBLY_TOL (module docstring)."""
    ez0, ez1, ez2 = ez
    (w00, w01, w02), (w10, w11, w12), (w20, w21, w22) = k.w
    h0, h1, h2 = hs
    return ((w00 * ez0 + w01 * ez1 + w02 * ez2 >= -ASSEMBLY_TOL * h0)
            & (w10 * ez0 + w11 * ez1 + w12 * ez2 >= -ASSEMBLY_TOL * h1)
            & (w20 * ez0 + w21 * ez1 + w22 * ez2 >= -ASSEMBLY_TOL * h2))


def stroke_excess(xp: SimpleNamespace, k: LegConstants, gamma: tuple) -> tuple:
    """Signed excess of each gamma_i over its stroke in rad (below lo: negative); 0 within STROKE_TOL."""
    clip = xp.clip
    g0, g1, g2 = gamma
    (lo0, lo1, lo2), (hi0, hi1, hi2) = k.lo, k.hi
    e0 = g0 - clip(g0, lo0, hi0)
    e1 = g1 - clip(g1, lo1, hi1)
    e2 = g2 - clip(g2, lo2, hi2)
    # + 0.0: -0.0 -> 0.0
    return (e0 * (abs(e0) > STROKE_TOL) + 0.0, e1 * (abs(e1) > STROKE_TOL) + 0.0, e2 * (abs(e2) > STROKE_TOL) + 0.0)


def solve(xp: SimpleNamespace, k: LegConstants, ex: tuple, ey: tuple, ez: tuple, want_kci: bool = True,
          want_rows: bool = False) -> tuple[tuple, tuple, object, object, object, tuple | None, tuple | None]:
    """IK (Eq. 15), stroke excess, reachable, KCI (Eq. 22; None without ``want_kci``) and assembled (Eq. 1).

    Returns (gamma, violation, reachable, kci, assembled, hr, h): gamma and violation 3-tuples in rad; with
    ``want_rows`` (and ``want_kci``) the slider directions the KCI was built from, as hr = (h_1 r_1, h_2 r_2,
    h_3 r_3) (:func:`scaled_r`) and h = (h_1, h_2, h_3) (:func:`unit_r`), so a caller needs no second r_i from
    gamma; else None, None (a result kept per pose then holds no rows).
    """
    t, vts, uts = leg_dots(k, ex, ey)
    gamma = leg_gamma(xp, vts, uts)
    h2 = leg_h2(vts, uts)
    sqrt = xp.sqrt
    h = (sqrt(h2[0]), sqrt(h2[1]), sqrt(h2[2]))
    ok = assembled(k, ez, h)
    violation = e0, e1, e2 = stroke_excess(xp, k, gamma)
    reachable = (e0 == 0.0) & (e1 == 0.0) & (e2 == 0.0)
    if not (want_kci and want_rows):  # no rows kept alive: on a batch they are chunk-sized arrays
        h = None
        if not want_kci:
            return gamma, violation, reachable, None, ok, None, None
        return gamma, violation, reachable, dots_kci(xp, k, t, scaled_r(k, vts, uts), h2), ok, None, None
    hr = scaled_r(k, vts, uts)
    return gamma, violation, reachable, dots_kci(xp, k, t, hr, h2), ok, hr, h


def leg_h2(vts: tuple, uts: tuple) -> tuple:
    """h_i^2 = (u_i . t_i)^2 + (v_i . t_i)^2 (the squared norms of :func:`scaled_r`'s h_i r_i)."""
    (vt0, vt1, vt2), (ut0, ut1, ut2) = vts, uts
    return (ut0 * ut0 + vt0 * vt0, ut1 * ut1 + vt1 * vt1, ut2 * ut2 + vt2 * vt2)


def dots_kci(xp: SimpleNamespace, k: LegConstants, t: tuple, hr: tuple, h2: tuple) -> object:
    """KCI (Eq. 22) from the normals t_i, the rows h_i r_i (:func:`scaled_r`) and h_i^2 (:func:`leg_h2`) of a pose:
    :func:`solve`'s, and the per-pose FK's from its branch check (:meth:`.scalar.ScalarKinematics.fk`)."""
    ns, cs = normal_rows(k, t, hr)
    return kci_from_normals(xp, ns, cs, h2)


def kci_from_normals(xp: SimpleNamespace, normals: tuple, cs: tuple, hs: tuple) -> object:
    """KCI (Eq. 22) from the rows h_i n_i, h_i c_i and h_i^2 of the three legs (see the module docstring)."""
    (n00, n01, n02), (n10, n11, n12), (n20, n21, n22) = normals
    c0, c1, c2 = cs
    h0, h1, h2 = hs
    d01 = n00 * n10 + n01 * n11 + n02 * n12
    d02 = n00 * n20 + n01 * n21 + n02 * n22
    d12 = n10 * n20 + n11 * n21 + n12 * n22
    # det N written out (no linalg3.det call): the per-pose IK + KCI path
    detn = (n00 * (n11 * n22 - n12 * n21) + n01 * (n12 * n20 - n10 * n22) + n02 * (n10 * n21 - n11 * n20))
    c01 = c0 * c1
    c02 = c0 * c2
    c12 = c1 * c2
    q2 = c01 * c2
    gram_det = q2 * q2 * detn
    lmin, _, lmax = eigvals_3x3(xp, h0 * (c12 * c12), h1 * (c02 * c02), h2 * (c01 * c01),
                                d01 * c01 * (c2 * c2), d02 * c02 * (c1 * c1), d12 * c12 * (c0 * c0),
                                gram_det * gram_det)
    return xp.sqrt(xp.unit_clip(xp.div_where(lmax > 0.0, lmin, lmax, 0.0)))
