"""Inverse kinematics of the 3-RRR spherical parallel manipulator: 2^3 working modes, batch and per leg.

Conventions (see :mod:`.design` and docs/rrr.md): R maps the platform frame to
the base frame, v_i = R v0_i. The intermediate axis of leg i is
w_i(theta_i) = cos(alpha1) u_i + sin(alpha1) (cos(theta_i) t_i + sin(theta_i) e_i) (alpha1, alpha2 the leg's
own: ``design.trig[i]``), so dw_i/dtheta_i = u_i x w_i (theta_i is a right-handed rotation about u_i).

IK: w_i . v_i = cos(alpha2) reads a cos(theta) + b sin(theta) = c with
a = sin(alpha1) t_i . v_i, b = sin(alpha1) e_i . v_i, c = cos(alpha2) - cos(alpha1) u_i . v_i,
so theta_i = atan2(b, a) + m_i acos(c / hypot(a, b)), m_i = +-1 (two solutions per leg,
2^3 working modes). m_i = sign(B_ii) = sign(w_i . (u_i x v_i)): w_i on the left (+1) or
right (-1) of the plane (u_i, v_i). Default mode (+1, +1, +1). The velocity matrices A and B of
Eqs. 4-7 come with the solution; the Jacobians built from them are in :mod:`.conditioning`, the FK in
:mod:`.fk`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..so3.array_ns import NUMPY
from ..so3.linalg3 import columns_of, dot, stack_rows
from ..so3.rotations import as_rotation_matrix
from .design import RRRDesign

DEFAULT_MODE = (1, 1, 1)
"""Default working mode: every w_i on the +(u_i x v_i) side of its leg plane."""

REACH_TOL = 1e-12
"""Tolerance on |c| / hypot(a, b) - 1 for a leg to count as closable."""


def as_mode(mode: ArrayLike | str | None) -> np.ndarray:
    """Working mode as an int array (3,) of +-1, from e.g. (1, -1, 1), "+-+" or None (default).

    Raises:
        ValueError: for anything but three signs.
    """
    if mode is None:
        return np.array(DEFAULT_MODE)
    if isinstance(mode, str):
        if len(mode) != 3 or any(ch not in "+-" for ch in mode):
            raise ValueError(f"working mode string must be three of '+'/'-', e.g. '+++', got {mode!r}")
        return np.array([1 if ch == "+" else -1 for ch in mode])
    m = np.asarray(mode)
    if m.shape != (3,) or not np.all(np.isin(m, (-1, 1))):
        raise ValueError(f"working mode must be three signs +1/-1, got {mode!r}")
    return m.astype(int)


def all_modes() -> list[str]:
    """The 2^3 working modes as strings, '+++' first."""
    return [a + b + c for a in "+-" for b in "+-" for c in "+-"]


@dataclass(frozen=True)
class RRRIKSolution:
    """IK result; leg i at ``[..., i]`` / ``[..., i, :]``.

    Attributes:
        theta: (..., 3) actuated joint angles in rad, in (-pi, pi]; NaN where a leg cannot close.
        w: (..., 3, 3) intermediate axes w_i (NaN where unreachable).
        v: (..., 3, 3) platform axes v_i = R v0_i in the base frame.
        A: (..., 3, 3) rows w_i x v_i (A of Eq. 6, NaN where unreachable).
        b: (..., 3) the diagonal of B, (w_i x u_i) . v_i (Eq. 7); its sign is the leg's mode.
        margin: (..., 3) 1 - |c| / hypot(a, b): 0 at a leg (serial) singularity, < 0 if not closable.
        reachable: (...) bool, every leg closable.
    """

    theta: np.ndarray
    w: np.ndarray
    v: np.ndarray
    A: np.ndarray
    b: np.ndarray
    margin: np.ndarray
    reachable: np.ndarray


def platform_axis(design: RRRDesign, i: int, ex: Sequence, ey: Sequence, ez: Sequence) -> tuple:
    """v_i = R v0_i = [ex ey ez] v0_i, 3 components, from the columns ex, ey, ez of R (floats or arrays): the
    one formula of the per-pose IK, the FK's constraints and the batch :func:`platform_axes`."""
    a, b, c = design.v0_rows[i]
    return (ex[0] * a + ey[0] * b + ez[0] * c, ex[1] * a + ey[1] * b + ez[1] * c, ex[2] * a + ey[2] * b + ez[2] * c)


def platform_axes(design: RRRDesign, R: np.ndarray) -> np.ndarray:
    """v_i = R v0_i as rows, shape (..., 3, 3) (:func:`platform_axis`); no validation."""
    cols = columns_of(R)
    return stack_rows([platform_axis(design, i, *cols) for i in range(3)])


def intermediate_axes(design: RRRDesign, theta: np.ndarray) -> np.ndarray:
    """w_i(theta_i) as rows, shape (..., 3, 3), for theta (..., 3) in rad (:func:`intermediate_axis` per leg)."""
    theta = np.asarray(theta, dtype=float)
    return stack_rows([intermediate_axis(NUMPY, design, i, theta[..., i]) for i in range(3)])


def inverse_kinematics(design: RRRDesign, R: ArrayLike, mode: ArrayLike | str | None = None) -> RRRIKSolution:
    """Closed-form IK per leg for orientations R (..., 3, 3) in working mode ``mode``.

    Raises:
        ValueError: if R is not a (batch of) proper rotation matrices, or a bad mode.
    """
    return inverse_kinematics_unchecked(design, as_rotation_matrix(R), as_mode(mode))


class LegIK(NamedTuple):
    """IK of one leg (components: floats for one pose, arrays for a batch).

    theta (rad, (-pi, pi], NaN if the leg cannot close), w (3 components of w_i(theta_i), NaN if
    open), row (3 components of w_i x v_i, row i of A, Eq. 6), b ((w_i x u_i) . v_i = B_ii, Eq. 7),
    margin (1 - |c| / hypot(a, b): 0 at a leg singularity, < 0 if the leg cannot close), closable.
    """

    theta: Any
    w: tuple
    row: tuple
    b: Any
    margin: Any
    closable: Any


def intermediate_axis(xp: SimpleNamespace, design: RRRDesign, i: int, theta: Any) -> tuple:
    """w_i(theta_i) = cos(alpha1) u_i + sin(alpha1) (cos(theta_i) t_i + sin(theta_i) e_i), 3 components.

    dw_i/dtheta_i = u_i x w_i: theta_i is a right-handed rotation about u_i (floats or arrays, ``xp``).
    """
    u, t, e = design.u_rows[i], design.t_rows[i], design.e_rows[i]
    ca1, sa1, _ = design.trig[i]
    ct, st = xp.cos(theta), xp.sin(theta)
    return (ca1 * u[0] + sa1 * (ct * t[0] + st * e[0]), ca1 * u[1] + sa1 * (ct * t[1] + st * e[1]),
            ca1 * u[2] + sa1 * (ct * t[2] + st * e[2]))


def leg_ik(xp: SimpleNamespace, design: RRRDesign, i: int, m: float, v: Sequence) -> LegIK:
    """Closed-form IK of leg i in mode m (+-1) for the platform axis v = (v_x, v_y, v_z) = R v0_i.

    w_i . v_i = cos(alpha2) reads a cos(theta) + b sin(theta) = c with a = sin(alpha1) t_i . v_i,
    b = sin(alpha1) e_i . v_i, c = cos(alpha2) - cos(alpha1) u_i . v_i, so
    theta_i = atan2(b, a) + m acos(c / hypot(a, b)). ``xp`` is :data:`~..so3.array_ns.SCALAR` (v of floats) or
    :data:`~..so3.array_ns.NUMPY` (v of arrays): the one implementation of both paths.
    """
    u, t, e = design.u_rows[i], design.t_rows[i], design.e_rows[i]
    ca1, sa1, ca2 = design.trig[i]
    v0, v1, v2 = v
    a = sa1 * (t[0] * v0 + t[1] * v1 + t[2] * v2)
    bb = sa1 * (e[0] * v0 + e[1] * v1 + e[2] * v2)
    c = ca2 - ca1 * (u[0] * v0 + u[1] * v1 + u[2] * v2)
    rho = xp.hypot(a, bb)
    ok = rho > 1e-12
    ratio = xp.div_where(ok, c, rho, math.inf)
    margin = xp.where(ok, 1.0 - abs(ratio), -math.inf)
    closable = margin >= -REACH_TOL
    th = xp.atan2(bb, a) + m * xp.acos(xp.clip(ratio, -1.0, 1.0))
    th = xp.atan2(xp.sin(th), xp.cos(th))
    theta = xp.where(closable, th, math.nan)
    w = intermediate_axis(xp, design, i, theta)
    row, b_ii = leg_velocity_terms(design, i, w, v)
    return LegIK(theta, w, row, b_ii, margin, closable)


def leg_velocity_terms(design: RRRDesign, i: int, w: Sequence, v: Sequence) -> tuple[tuple, Any]:
    """(w_i x v_i, (w_i x u_i) . v_i): row i of A (Eq. 6) and B_ii (Eq. 7) from w_i and v_i (3 components each,
    floats or arrays): :func:`leg_ik`'s, and the per-pose FK's KCI (:func:`.fk.fk_pose`) from its own joints."""
    u = design.u_rows[i]
    w0, w1, w2 = w
    v0, v1, v2 = v
    # w x v and (w x u) . v written out (no linalg3 calls): the per-pose IK path
    wu = (w1 * u[2] - w2 * u[1], w2 * u[0] - w0 * u[2], w0 * u[1] - w1 * u[0])
    return (w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0), wu[0] * v0 + wu[1] * v1 + wu[2] * v2


def closure_violation(xp: SimpleNamespace, design: RRRDesign, i: int, v: Sequence) -> Any:
    """How far angle(u_i, v_i) lies outside [|a1 - a2|, min(a1 + a2, 2 pi - a1 - a2)], rad (signed, 0 inside).

    The circles of w_i about u_i (radius alpha1) and about v_i (radius alpha2) meet iff their centre
    distance is in that interval: a second formulation of :func:`leg_ik`'s |c| <= hypot(a, b) (they
    differ only at v_i = +-u_i, a leg singularity).
    """
    lo, hi = design.closure[i]
    d = xp.acos(xp.clip(dot(design.u_rows[i], v), -1.0, 1.0))
    return xp.where(d < lo, d - lo, xp.where(d > hi, d - hi, 0.0))


def inverse_kinematics_unchecked(design: RRRDesign, R: np.ndarray, m: np.ndarray) -> RRRIKSolution:
    """:func:`inverse_kinematics` for rotation matrices R (..., 3, 3) already validated and a mode (3,) of +-1."""
    cols = columns_of(R)
    vs = [platform_axis(design, i, *cols) for i in range(3)]
    v = stack_rows(vs)
    with np.errstate(invalid="ignore"):
        legs = [leg_ik(NUMPY, design, i, float(m[i]), vs[i]) for i in range(3)]
    theta = np.stack([leg.theta for leg in legs], axis=-1)
    w = stack_rows([leg.w for leg in legs])
    A = stack_rows([leg.row for leg in legs])
    bdiag = np.stack([leg.b for leg in legs], axis=-1)
    margin = np.stack([leg.margin for leg in legs], axis=-1)
    closable = np.stack([leg.closable for leg in legs], axis=-1)
    return RRRIKSolution(theta=theta, w=w, v=v, A=A, b=bdiag, margin=margin, reachable=np.all(closable, axis=-1))


