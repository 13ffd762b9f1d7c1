"""Per-message 3-RRR kinematics on Python floats, for ik_node and fk_node with ``mechanism: rrr``.

The batched numpy kernels cost ~0.5-1 ms per call on a single pose; these take tens of
microseconds. Same equations and conventions as :mod:`sst_kinematics.rrr_kinematics`
(Liu, Jin, Gao, "Optimum design of 3-DOF spherical parallel manipulators with respect
to the conditioning and stiffness indices"): per leg a cos(theta) + b sin(theta) = c,
theta_i = atan2(b, a) + m_i acos(c / hypot(a, b)); KCI = sigma_min / sigma_max of the
inverse Jacobian -B^-1 A (Eqs. 5-7); FK Newton on SO(3) with A delta = f. The tests
check them against the batched library.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from ..mechanism import RRRMechanism
from ..rrr_design import closure_interval
from ..rrr_kinematics import REACH_TOL
from ..scalar import _orthonormalise, _quat_columns, _quaternion_from_columns, _rotate, _solve3

Vec3 = tuple[float, float, float]
_TWO_PI_3 = 2.0 * math.pi / 3.0


class ScalarRRRIK(NamedTuple):
    """IK of one pose: theta (rad, (-pi, pi], NaN for a leg that cannot close), violation (rad, signed
    excess of angle(u_i, v_i) over the dyad's closure interval), reachable, kci (0 if singular/unreachable)."""

    theta: Vec3
    violation: Vec3
    reachable: bool
    kci: float


class ScalarRRRFK(NamedTuple):
    """FK of one joint vector: quaternion (x, y, z, w), converged (max |w_i . v_i - cos alpha2| < tol), iterations."""

    quaternion: tuple[float, float, float, float]
    converged: bool
    iterations: int


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _kci_rows(rows: Sequence[Vec3]) -> float:
    """sigma_min / sigma_max of the 3x3 matrix with these rows (eigenvalues of its Gram matrix, Smith's method)."""
    r0, r1, r2 = rows
    g00, g11, g22 = _dot(r0, r0), _dot(r1, r1), _dot(r2, r2)
    g01, g02, g12 = _dot(r0, r1), _dot(r0, r2), _dot(r1, r2)
    tr = g00 + g11 + g22
    if not tr > 0.0 or not math.isfinite(tr):
        return 0.0
    q = tr / 3.0
    p1 = g01 * g01 + g02 * g02 + g12 * g12
    p2 = (g00 - q) ** 2 + (g11 - q) ** 2 + (g22 - q) ** 2 + 2.0 * p1
    if p2 <= 1e-30 * tr * tr:
        return 1.0
    p = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (g00 - q) / p, (g11 - q) / p, (g22 - q) / p
    b01, b02, b12 = g01 / p, g02 / p, g12 / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    phi = math.acos(max(-1.0, min(1.0, r))) / 3.0
    lam_max = q + 2.0 * p * math.cos(phi)
    lam_min = q + 2.0 * p * math.cos(phi + _TWO_PI_3)
    lam_mid = tr - lam_max - lam_min
    if lam_mid * lam_max > 1e-10 * tr * tr:
        det = _dot(r0, _cross(r1, r2))
        lam_min = det * det / (lam_mid * lam_max)  # relative accuracy near a singularity
    return min(1.0, math.sqrt(max(lam_min, 0.0) / lam_max))


class ScalarRRR:
    """The 3-RRR of ``mech`` (design and working mode) with its constants cached as float tuples."""

    def __init__(self, mech: RRRMechanism) -> None:
        d = mech.design
        self.mechanism = mech
        self._legs = [(tuple(map(float, d.u[i])), tuple(map(float, d.t[i])), tuple(map(float, d.e[i])),
                       tuple(map(float, d.v0[i])), float(mech.mode[i])) for i in range(3)]
        self._ca1, self._sa1, self._ca2 = math.cos(d.alpha1), math.sin(d.alpha1), math.cos(d.alpha2)
        self._lo, self._hi = closure_interval(d.alpha1, d.alpha2)

    def _axes(self, ex: Vec3, ey: Vec3) -> list[Vec3]:
        ez = _cross(ex, ey)
        return [(ex[0] * v0[0] + ey[0] * v0[1] + ez[0] * v0[2], ex[1] * v0[0] + ey[1] * v0[1] + ez[1] * v0[2],
                 ex[2] * v0[0] + ey[2] * v0[1] + ez[2] * v0[2]) for _, _, _, v0, _ in self._legs]

    def _w(self, leg: tuple, theta: float) -> Vec3:
        u, t, e, _, _ = leg
        c, s = math.cos(theta), math.sin(theta)
        ca1, sa1 = self._ca1, self._sa1
        return tuple(ca1 * u[k] + sa1 * (c * t[k] + s * e[k]) for k in range(3))

    def solve_quaternion(self, q: Sequence[float]) -> ScalarRRRIK:
        """IK, closure violation and KCI of the orientation q (x, y, z, w; normalised here).

        Raises:
            ValueError: for a non-finite or zero quaternion.
        """
        ex, ey = _quat_columns(q)
        vs = self._axes(ex, ey)
        theta, viol, rows, bs = [], [], [], []
        for leg, v in zip(self._legs, vs):
            u, t, e, _, m = leg
            a, b = self._sa1 * _dot(t, v), self._sa1 * _dot(e, v)
            c = self._ca2 - self._ca1 * _dot(u, v)
            rho = math.hypot(a, b)
            ratio = c / rho if rho > 1e-12 else math.inf
            closable = math.isfinite(ratio) and 1.0 - abs(ratio) >= -REACH_TOL
            d = math.acos(max(-1.0, min(1.0, _dot(u, v))))
            viol.append(d - self._lo if d < self._lo else (d - self._hi if d > self._hi else 0.0))
            if not closable:
                theta.append(math.nan)
                continue
            th = math.atan2(b, a) + m * math.acos(max(-1.0, min(1.0, ratio)))
            th = math.atan2(math.sin(th), math.cos(th))
            theta.append(th)
            w = self._w(leg, th)
            rows.append(_cross(w, v))
            bs.append(_dot(_cross(w, u), v))
        reachable = len(rows) == 3
        kci = 0.0
        if reachable:
            b0, b1, b2 = bs
            # rows of (b1 b2 b3) B^-1 A: the inverse Jacobian up to a common factor (same condition number)
            scale = (b1 * b2, b2 * b0, b0 * b1)
            kci = _kci_rows([tuple(s * x for x in r) for s, r in zip(scale, rows)])
        return ScalarRRRIK(tuple(theta), tuple(viol), reachable, kci)

    def fk(self, theta: Sequence[float], initial: Sequence[float], tol: float = 1e-12, max_iter: int = 50,
           max_step: float = 0.5) -> ScalarRRRFK:
        """Newton on SO(3) for w_i(theta_i) . R v0_i = cos(alpha2), from the quaternion ``initial`` (x, y, z, w).

        Raises:
            ValueError: for non-finite theta or a bad initial quaternion.
        """
        th = tuple(float(x) for x in theta)
        if len(th) != 3 or not all(math.isfinite(x) for x in th):
            raise ValueError(f"theta must be 3 finite angles in rad, got {tuple(theta)!r}")
        ex, ey = _quat_columns(initial)
        ws = [self._w(leg, x) for leg, x in zip(self._legs, th)]
        ca2 = self._ca2
        it = 0
        res = math.inf
        for it in range(max_iter + 1):
            vs = self._axes(ex, ey)
            f = [_dot(w, v) - ca2 for w, v in zip(ws, vs)]
            res = max(abs(f[0]), abs(f[1]), abs(f[2]))
            if res < tol or it == max_iter:
                break
            step = _solve3([_cross(w, v) for w, v in zip(ws, vs)], f)  # A delta = f
            if step is None:
                break
            ang = math.sqrt(_dot(step, step))
            if ang > max_step:
                step = tuple(x * (max_step / ang) for x in step)
                ang = max_step
            ex, ey = _orthonormalise(_rotate(step, ang, ex), _rotate(step, ang, ey))
        return ScalarRRRFK(_quaternion_from_columns(ex, ey), res < max(tol, 1e-10), it)
