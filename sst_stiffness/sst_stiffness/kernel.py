"""Component-wise compliance kernel: the same model as :mod:`.compliance`, written entry by entry.

Used twice: on (n,) numpy arrays for workspace grids (GSI, KSI maps; no (n, 3, 3)
temporaries, no batched inverse) and on plain floats with :mod:`math` for the scalar path a
node calls per message (:class:`ComplianceModel`). The formulas are those of
:mod:`.compliance` with the 3x3 inverses written as cross products:

* rows of [n1 n2 n3]^-1 (columns n_i = r_i x t_i) are (n_j x n_k) / det N (i, j, k cyclic),
  so a_i = -(n_j x n_k) / (r det N)                                           (Eq. 32);
* rows of [r1 r2 r3]^-1 are rho_i = (r_j x r_k) / det[r], and b_i = -sum_k (rho_i . t_k) a_k (Eq. 33);
* C = sum_i k_a,i a_i a_i^T + k_b,i b_i b_i^T with k_a, k_b of :mod:`.compliance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sst_kinematics import SSTDesign

from .errors import SingularConfigurationError
from .forces import SINGULAR_DET_TOL
from .integrals import sin2_integral, sin4_half_integral
from .material import Material
from .so3_scalar import exp_rotvec, matmul, rotation_angle


@dataclass(frozen=True)
class KernelConstants:
    """Design and material constants of the kernel (floats), built once by :func:`kernel_constants`."""

    legs: tuple  # per leg: (a, b, v, u, w), t_i = a R e_y - b R e_x
    radius: float
    bend: float  # r^3 / (E I_s), multiplies S2(beta)
    tors: float  # 4 r^3 / (G J_s), multiplies S4(beta)
    link_bend: float  # L^3 / (3 E I_l)
    link_axial: float  # L / (E A_l)
    motor: tuple  # r^2 / k_i per leg (0 for rigid motors)


def kernel_constants(design: SSTDesign, material: Material) -> KernelConstants:
    """Precompute the constants of the kernel for one design and material."""
    if not isinstance(material, Material):
        raise ValueError(f"material must be a sst_stiffness.Material, got {type(material).__name__}")
    a1, a2, a3 = (float(x) for x in design.alpha)
    coeffs = [(1.0, 0.0), (math.cos(a3), math.sin(a3)), (math.cos(a2), -math.sin(a2))]
    legs = tuple((a, b, tuple(map(float, design.v[i])), tuple(map(float, design.u[i])),
                  tuple(map(float, design.w[i]))) for i, (a, b) in enumerate(coeffs))
    r = float(design.radius)
    E, G = material.youngs_modulus, material.shear_modulus
    bs, ls = material.branch_section, material.link_section
    L = r if material.link_length is None else material.link_length
    return KernelConstants(legs=legs, radius=r, bend=r**3 / (E * bs.inertia), tors=4.0 * r**3 / (G * bs.polar),
                           link_bend=L**3 / (3.0 * E * ls.inertia), link_axial=L / (E * ls.area),
                           motor=tuple(r * r / float(k) for k in material.motor_stiffness_array))


def _s2_scalar(b: float) -> float:
    if b < 0.01:
        b2 = b * b
        return b**3 * (1.0 / 3.0 - b2 * (1.0 / 15.0 - 2.0 * b2 / 315.0))
    return 0.5 * b - 0.25 * math.sin(2.0 * b)


def _s4_scalar(b: float) -> float:
    if b < 0.1:
        b2 = b * b
        return b**5 * (1.0 / 80.0 - b2 * (1.0 / 672.0 - b2 / 11520.0))
    return 0.375 * b - 0.5 * math.sin(b) + 0.0625 * math.sin(2.0 * b)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _entries(k: KernelConstants, ex, ey, ez):
    """Six entries (c11, c22, c33, c12, c13, c23) of C, (det N, det[r]) and gamma (3 arrays) on (n,) arrays."""
    ts, rs, ns, cs, betas, gammas = [], [], [], [], [], []
    for a, b, v, u, w in k.legs:
        t = (a * ey[0] - b * ex[0], a * ey[1] - b * ex[1], a * ey[2] - b * ex[2])
        vt = _dot(v, t)
        ut = _dot(u, t)
        h = np.sqrt(ut * ut + vt * vt)
        gammas.append(np.arctan2(-vt, ut))
        cg, sg = ut / h, -vt / h  # cos, sin of gamma_i = atan2(-v.t, u.t) (Eq. 15)
        r = (cg * v[0] + sg * u[0], cg * v[1] + sg * u[1], cg * v[2] + sg * u[2])
        n = _cross(r, t)
        rs.append(r)
        ts.append(t)
        ns.append(n)
        cs.append(_dot(n, w))
        betas.append(np.arccos(np.clip(_dot(r, ez), -1.0, 1.0)))  # Eq. 16
    m1, m2, m3 = _cross(ns[1], ns[2]), _cross(ns[2], ns[0]), _cross(ns[0], ns[1])
    detn = _dot(ns[0], m1)
    p1, p2, p3 = _cross(rs[1], rs[2]), _cross(rs[2], rs[0]), _cross(rs[0], rs[1])
    detr = _dot(rs[0], p1)
    f = -1.0 / (k.radius * np.where(detn == 0.0, 1.0, detn))
    A = [tuple(f * x for x in m) for m in (m1, m2, m3)]
    g = 1.0 / np.where(detr == 0.0, 1.0, detr)
    Bm = []
    for rho in (p1, p2, p3):
        q = [-g * _dot(rho, ts[j]) for j in range(3)]
        Bm.append(tuple(q[0] * A[0][c] + q[1] * A[1][c] + q[2] * A[2][c] for c in range(3)))
    c11 = c22 = c33 = c12 = c13 = c23 = 0.0
    for i in range(3):
        s2 = sin2_integral(betas[i])
        ka = k.bend * s2 + k.tors * sin4_half_integral(betas[i]) + k.link_bend + k.motor[i] * cs[i] * cs[i]
        kb = k.bend * s2 + k.link_axial
        ai, bi = A[i], Bm[i]
        c11 = c11 + ka * ai[0] * ai[0] + kb * bi[0] * bi[0]
        c22 = c22 + ka * ai[1] * ai[1] + kb * bi[1] * bi[1]
        c33 = c33 + ka * ai[2] * ai[2] + kb * bi[2] * bi[2]
        c12 = c12 + ka * ai[0] * ai[1] + kb * bi[0] * bi[1]
        c13 = c13 + ka * ai[0] * ai[2] + kb * bi[0] * bi[2]
        c23 = c23 + ka * ai[1] * ai[2] + kb * bi[1] * bi[2]
    return (c11, c22, c33, c12, c13, c23), (detn, detr), gammas


def _scalar_entries(k: KernelConstants, R):
    """The same as :func:`_entries` for one rotation R (nested 3x3 floats), unrolled, :mod:`math` only.

    Returns ((c11, c22, c33, c12, c13, c23), (det N, det[r])); entries are None when singular.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    sqrt, acos, sin = math.sqrt, math.acos, math.sin
    T = []
    Rr = []
    Nn = []
    Cc = []
    Bt = []
    for a, b, (vx, vy, vz), (ux, uy, uz), (wx, wy, wz) in k.legs:
        tx = a * r01 - b * r00
        ty = a * r11 - b * r10
        tz = a * r21 - b * r20
        vt = vx * tx + vy * ty + vz * tz
        ut = ux * tx + uy * ty + uz * tz
        h = sqrt(ut * ut + vt * vt)
        if h == 0.0:
            return None, (0.0, 0.0)
        cg = ut / h
        sg = -vt / h
        rx = cg * vx + sg * ux
        ry = cg * vy + sg * uy
        rz = cg * vz + sg * uz
        nx = ry * tz - rz * ty
        ny = rz * tx - rx * tz
        nz = rx * ty - ry * tx
        cb = rx * r02 + ry * r12 + rz * r22
        T.append((tx, ty, tz))
        Rr.append((rx, ry, rz))
        Nn.append((nx, ny, nz))
        Cc.append(nx * wx + ny * wy + nz * wz)
        Bt.append(acos(1.0 if cb > 1.0 else (-1.0 if cb < -1.0 else cb)))
    (n1x, n1y, n1z), (n2x, n2y, n2z), (n3x, n3y, n3z) = Nn
    m1 = (n2y * n3z - n2z * n3y, n2z * n3x - n2x * n3z, n2x * n3y - n2y * n3x)
    m2 = (n3y * n1z - n3z * n1y, n3z * n1x - n3x * n1z, n3x * n1y - n3y * n1x)
    m3 = (n1y * n2z - n1z * n2y, n1z * n2x - n1x * n2z, n1x * n2y - n1y * n2x)
    detn = n1x * m1[0] + n1y * m1[1] + n1z * m1[2]
    (q1x, q1y, q1z), (q2x, q2y, q2z), (q3x, q3y, q3z) = Rr
    p1 = (q2y * q3z - q2z * q3y, q2z * q3x - q2x * q3z, q2x * q3y - q2y * q3x)
    p2 = (q3y * q1z - q3z * q1y, q3z * q1x - q3x * q1z, q3x * q1y - q3y * q1x)
    p3 = (q1y * q2z - q1z * q2y, q1z * q2x - q1x * q2z, q1x * q2y - q1y * q2x)
    detr = q1x * p1[0] + q1y * p1[1] + q1z * p1[2]
    if abs(detn) < SINGULAR_DET_TOL or abs(detr) < SINGULAR_DET_TOL:
        return None, (detn, detr)
    # A = f [m1; m2; m3], B = G A with G_ik = -(p_i . t_k) / det[r]; so
    # C = A^T (diag(k_a) + G^T diag(k_b) G) A = f^2 M^T H M.
    bend, tors, lb, la, mot = k.bend, k.tors, k.link_bend, k.link_axial, k.motor
    ka = []
    kb = []
    for i in range(3):
        b = Bt[i]
        if b < 0.1:
            b2 = b * b
            s4 = b**5 * (1.0 / 80.0 - b2 * (1.0 / 672.0 - b2 / 11520.0))
            s2 = b**3 * (1.0 / 3.0 - b2 * (1.0 / 15.0 - 2.0 * b2 / 315.0)) if b < 0.01 else 0.5 * b - 0.25 * sin(2.0 * b)
        else:
            s2b = sin(2.0 * b)
            s2 = 0.5 * b - 0.25 * s2b
            s4 = 0.375 * b - 0.5 * sin(b) + 0.0625 * s2b
        c = Cc[i]
        ka.append(bend * s2 + tors * s4 + lb + mot[i] * c * c)
        kb.append(bend * s2 + la)
    (t1x, t1y, t1z), (t2x, t2y, t2z), (t3x, t3y, t3z) = T
    g = -1.0 / detr
    h11, h22, h33 = ka
    h12 = h13 = h23 = 0.0
    for (px, py, pz), kbi in zip((p1, p2, p3), kb):
        g1 = g * (px * t1x + py * t1y + pz * t1z)
        g2 = g * (px * t2x + py * t2y + pz * t2z)
        g3 = g * (px * t3x + py * t3y + pz * t3z)
        k1, k2 = kbi * g1, kbi * g2
        h11 += k1 * g1
        h22 += k2 * g2
        h33 += kbi * g3 * g3
        h12 += k1 * g2
        h13 += k1 * g3
        h23 += k2 * g3
    (m1x, m1y, m1z), (m2x, m2y, m2z), (m3x, m3y, m3z) = m1, m2, m3
    # HM = H M (rows k), then C_ab = f^2 sum_k M_ka (HM)_kb
    u1x = h11 * m1x + h12 * m2x + h13 * m3x
    u1y = h11 * m1y + h12 * m2y + h13 * m3y
    u1z = h11 * m1z + h12 * m2z + h13 * m3z
    u2x = h12 * m1x + h22 * m2x + h23 * m3x
    u2y = h12 * m1y + h22 * m2y + h23 * m3y
    u2z = h12 * m1z + h22 * m2z + h23 * m3z
    u3x = h13 * m1x + h23 * m2x + h33 * m3x
    u3y = h13 * m1y + h23 * m2y + h33 * m3y
    u3z = h13 * m1z + h23 * m2z + h33 * m3z
    f2 = 1.0 / (k.radius * detn) ** 2
    return ((f2 * (m1x * u1x + m2x * u2x + m3x * u3x), f2 * (m1y * u1y + m2y * u2y + m3y * u3y),
             f2 * (m1z * u1z + m2z * u2z + m3z * u3z), f2 * (m1x * u1y + m2x * u2y + m3x * u3y),
             f2 * (m1x * u1z + m2x * u2z + m3x * u3z), f2 * (m1y * u1z + m2y * u2z + m3y * u3z)),
            (detn, detr))


def compliance_columns(k: KernelConstants, R_columns: ArrayLike
                       ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
    """Compliance entries on a batch given component-major: R_columns (3, 3, n) = [R e_x, R e_y, R e_z].

    Returns:
        ((c11, c22, c33, c12, c13, c23), singular, gamma): (n,) arrays in rad/(N m); ``singular``
        (n,) bool marks |det N| or |det[r]| < ``SINGULAR_DET_TOL`` (entries there are not
        meaningful); gamma (3, n) actuator angles in rad (Eq. 15). No validation of R.
    """
    cols = np.asarray(R_columns, dtype=float)
    ex, ey, ez = cols[0], cols[1], cols[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        entries, (detn, detr), gammas = _entries(k, ex, ey, ez)
    singular = ~((np.abs(detn) >= SINGULAR_DET_TOL) & (np.abs(detr) >= SINGULAR_DET_TOL))
    return entries, singular, np.array(gammas)


class ComplianceModel:
    """Fast scalar path for one orientation at a time (pure :mod:`math`; a node calls it per message).

    Same model and conventions as :func:`~sst_stiffness.compliance` (rad/(N m), base frame).

    Example:
        >>> from sst_kinematics import SSTDesign, rotation_zyz
        >>> model = ComplianceModel(SSTDesign.isotropic(), Material.steel_paper())
        >>> dphi = model.deflection(rotation_zyz(0.785, 0.955, 0.0).tolist(), (0.0, 0.0, 10.0))
    """

    def __init__(self, design: SSTDesign, material: Material) -> None:
        self.design = design
        self.material = material
        self._k = kernel_constants(design, material)
        from .scalar_codegen import build_scalar_kernel

        self._entries = build_scalar_kernel(self._k)
        self._strokes = tuple((float(lo), float(hi)) for lo, hi in design.strokes)

    def entries(self, R) -> tuple[float, float, float, float, float, float]:
        """(c11, c22, c33, c12, c13, c23) at the rotation R (nested 3x3 sequence or array; not validated).

        Raises:
            SingularConfigurationError: at a singular configuration.
        """
        if isinstance(R, np.ndarray):
            R = R.tolist()
        entries, (detn, detr) = self._entries(R)
        if entries is None:
            raise SingularConfigurationError(f"singular configuration: det[r1 r2 r3] = {detr:.3g}, "
                                             f"det[r_i x t_i] = {detn:.3g} (E at or near a base vertex?)")
        return entries

    def compliance(self, R) -> tuple[tuple[float, float, float], ...]:
        """C at R as a nested 3x3 tuple, rad/(N m)."""
        c11, c22, c33, c12, c13, c23 = self.entries(R)
        return ((c11, c12, c13), (c12, c22, c23), (c13, c23, c33))

    def deflection(self, R, torque) -> tuple[float, float, float]:
        """delta phi = C(R) M_e (rad, base frame) for a torque (3 floats, N m).

        Raises:
            ValueError: for a NaN/Inf torque; SingularConfigurationError at singular poses.
        """
        mx, my, mz = (float(x) for x in torque)
        if not (math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz)):
            raise ValueError("torque contains NaN or Inf")
        c11, c22, c33, c12, c13, c23 = self.entries(R)
        return (c11 * mx + c12 * my + c13 * mz, c12 * mx + c22 * my + c23 * mz, c13 * mx + c23 * my + c33 * mz)

    def gamma(self, R) -> tuple[float, float, float]:
        """Actuator angles gamma_i in rad (Eq. 15) at R (nested 3x3 floats)."""
        (r00, r01, _), (r10, r11, _), (r20, r21, _) = R
        out = []
        for a, b, v, u, _w in self._k.legs:
            tx, ty, tz = a * r01 - b * r00, a * r11 - b * r10, a * r21 - b * r20
            out.append(math.atan2(-(v[0] * tx + v[1] * ty + v[2] * tz), u[0] * tx + u[1] * ty + u[2] * tz))
        return tuple(out)

    def reachable(self, R) -> bool:
        """True if every gamma_i at R is inside its stroke (tolerance 1e-9 rad)."""
        st = self._strokes
        return all(lo - 1e-9 <= g <= hi + 1e-9 for g, (lo, hi) in zip(self.gamma(R), st))

    def compensate(self, R_target, torque, tol: float = 1e-10, max_iter: int = 50):
        """Scalar fixed-point twin of :func:`~sst_stiffness.compensate` (fast for small deflections).

        Returns:
            (R_cmd nested 3x3 list, converged, iterations, residual in rad, reachable).

        Raises:
            ValueError: NaN/Inf torque; SingularConfigurationError at singular iterates.
        """
        if isinstance(R_target, np.ndarray):
            R_target = R_target.tolist()
        R = R_target
        d_prev = (0.0, 0.0, 0.0)
        res = math.inf
        it = 0
        for it in range(1, max_iter + 1):  # noqa: B007
            d = self.deflection(R, torque)
            # loaded orientation Exp(d) R = Exp(d) Exp(-d_prev) R_target: residual = angle of Exp(d) Exp(-d_prev)
            res = rotation_angle(matmul(exp_rotvec(*d), exp_rotvec(-d_prev[0], -d_prev[1], -d_prev[2])))
            if res <= tol:
                break
            d_prev = d
            R = matmul(exp_rotvec(-d[0], -d[1], -d[2]), R_target)
        return R, res <= tol, it, res, self.reachable(R)
