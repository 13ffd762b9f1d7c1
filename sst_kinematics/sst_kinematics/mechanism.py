"""One small interface both orientation devices implement: ik, fk, jacobian, limits.

So a node (or a comparison) can drive the SST (3-RRP) or the 3-RRR SPM without
knowing which: ``make_mechanism("sst")`` / ``make_mechanism("rrr", mode="+++")``.
Orientations R are (..., 3, 3) base <- platform; joints q (..., 3) in rad; the
Jacobian maps joint rates to the platform angular velocity in the base frame,
omega = J q_dot (rad/s). Besides ik, fk, jacobian and limits the nodes use
``kci`` (sigma_min / sigma_max of J, 0 at a singularity or outside the workspace)
and ``home`` (the pose the simulated drive starts in). A joint whose limits span a
full turn is continuous (no hard stop, angles taken modulo 2 pi): see
:func:`continuous_joints`.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .design import SSTDesign
from .rotations import as_rotation_matrix, rotvec_to_matrix
from .rrr_design import RRRDesign


class MechanismIK(NamedTuple):
    """q (..., 3) joint angles in rad (3-RRR: NaN where a leg cannot close); reachable (...) bool, limits included.

    violation (..., 3) rad, signed, 0 where leg i can take the pose: the SST's stroke excess
    (negative below the lower stroke); the 3-RRR's distance of angle(u_i, v_i) from the
    closure interval of its dyad (negative below it, positive above). None if not computed.
    """

    q: np.ndarray
    reachable: np.ndarray
    violation: np.ndarray | None = None


class MechanismFK(NamedTuple):
    """R (..., 3, 3) platform orientations; converged (...) bool."""

    R: np.ndarray
    converged: np.ndarray


@runtime_checkable
class Mechanism(Protocol):
    """What the nodes need from a spherical parallel manipulator."""

    name: str

    def ik(self, R: ArrayLike) -> MechanismIK: ...

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = 1e-12,
           max_iter: int = 50) -> MechanismFK: ...

    def jacobian(self, R: ArrayLike) -> np.ndarray: ...

    def limits(self) -> np.ndarray:
        """(3, 2) array of (lo, hi) joint limits in rad."""
        ...

    def kci(self, R: ArrayLike) -> np.ndarray:
        """(...) sigma_min / sigma_max of J in [0, 1]; 0 at a singularity or where unreachable."""
        ...

    def home(self) -> np.ndarray:
        """(3, 3) the home orientation (where a drive starts)."""
        ...


def continuous_joints(limits: ArrayLike) -> np.ndarray:
    """(3,) bool: joints whose (lo, hi) limits (3, 2) rad span a full turn, i.e. continuous revolute joints."""
    lim = np.asarray(limits, dtype=float)
    return lim[:, 1] - lim[:, 0] >= 2.0 * math.pi - 1e-12


def newton_fk(mech: Mechanism, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = 1e-12,
              max_iter: int = 50, max_step: float = 0.5) -> MechanismFK:
    """Generic FK: Newton on SO(3), R <- Exp(J (q - ik(R).q)) R, from R0 (default identity).

    Works for any mechanism with an IK and a Jacobian; converged means max |q - ik(R).q| < tol (rad).
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (3,) or not np.all(np.isfinite(q)):
        raise ValueError(f"joint angles must be finite, shape (..., 3) in rad, got shape {q.shape}")
    R = np.broadcast_to(np.eye(3) if R0 is None else as_rotation_matrix(R0), q.shape[:-1] + (3, 3)).copy()
    err = np.full(q.shape[:-1], np.inf)
    for _ in range(max_iter):
        dq = np.angle(np.exp(1j * (q - mech.ik(R).q)))
        err = np.max(np.abs(dq), axis=-1)
        if not np.any(err >= tol):
            break
        with np.errstate(invalid="ignore"):
            J = mech.jacobian(R)
        step = np.einsum("...ij,...j->...i", J, dq)
        ok = np.all(np.isfinite(step), axis=-1) & (err >= tol)
        n = np.linalg.norm(np.where(ok[..., None], step, 0.0), axis=-1, keepdims=True)
        step = np.where(ok[..., None], step * np.minimum(1.0, max_step / np.maximum(n, 1e-300)), 0.0)
        R = rotvec_to_matrix(step) @ R
        U, _, Vt = np.linalg.svd(R)
        R = U @ Vt
    return MechanismFK(R=R, converged=np.nan_to_num(err, nan=np.inf) < max(tol, 1e-10))


class SSTMechanism:
    """The SST (3-RRP) behind :class:`Mechanism`; joints are the actuator angles gamma_i."""

    name = "sst"

    def __init__(self, design: SSTDesign | None = None) -> None:
        self.design = SSTDesign.isotropic() if design is None else design

    def ik(self, R: ArrayLike) -> MechanismIK:
        """Actuator angles; reachable = strokes respected and the Eq. 1 branch assembled."""
        from .conditioning import ik_kci

        sol = ik_kci(self.design, R)
        return MechanismIK(q=sol.gamma, reachable=sol.reachable & sol.assembled, violation=sol.violation)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = 1e-12,
           max_iter: int = 50) -> MechanismFK:
        from .forward_kinematics import forward_kinematics

        R, ok = forward_kinematics(self.design, q, R0, return_status=True, tol=tol, max_iter=max_iter)
        return MechanismFK(R=R, converged=ok)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        from .conditioning import jacobian

        return jacobian(self.design, R)

    def limits(self) -> np.ndarray:
        return np.array(self.design.strokes)

    def kci(self, R: ArrayLike) -> np.ndarray:
        """Eq. 22 of the SST paper; 0 where not reachable or not assembled."""
        from .conditioning import ik_kci

        sol = ik_kci(self.design, R)
        return np.where(sol.reachable & sol.assembled, sol.kci, 0.0)

    def home(self) -> np.ndarray:
        """The design's home pose: tool axis on the base triangle's centroid direction, psi = 0."""
        from .forward_kinematics import home_pose

        return home_pose(self.design)


class RRRMechanism:
    """The 3-RRR SPM behind :class:`Mechanism`, in one working mode; joints are theta_i."""

    name = "rrr"

    def __init__(self, design: RRRDesign | None = None, mode: ArrayLike | str | None = None) -> None:
        from .rrr_kinematics import as_mode

        self.design = RRRDesign.agile_eye() if design is None else design
        self.mode = as_mode(mode)

    def ik(self, R: ArrayLike) -> MechanismIK:
        from .rrr_kinematics import inverse_kinematics

        sol = inverse_kinematics(self.design, R, self.mode)
        return MechanismIK(q=sol.theta, reachable=sol.reachable, violation=self._closure_violation(sol.v))

    def _closure_violation(self, v: np.ndarray) -> np.ndarray:
        """(..., 3) rad: how far angle(u_i, v_i) lies outside [|a1 - a2|, min(a1 + a2, 2 pi - a1 - a2)].

        The circles of w_i about u_i (radius alpha1) and about v_i (radius alpha2) meet iff
        their centre distance is in that interval: the leg closes (a second formulation of
        the IK's |c| <= hypot(a, b); they differ only at v_i = +-u_i, a leg singularity).
        """
        from .rrr_design import closure_interval

        lo, hi = closure_interval(self.design.alpha1, self.design.alpha2)
        d = np.arccos(np.clip(np.einsum("ij,...ij->...i", self.design.u, v), -1.0, 1.0))
        return np.where(d < lo, d - lo, np.where(d > hi, d - hi, 0.0))

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = 1e-12,
           max_iter: int = 50) -> MechanismFK:
        from .rrr_kinematics import forward_kinematics

        sol = forward_kinematics(self.design, q, R0, tol=tol, max_iter=max_iter)
        return MechanismFK(R=sol.R, converged=sol.converged)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        """omega = J theta_dot; inf/NaN entries at singular or unreachable poses (not an error)."""
        from .rrr_kinematics import _inverse_kinematics, velocity_matrices

        sol = _inverse_kinematics(self.design, as_rotation_matrix(R), self.mode)
        A, b = velocity_matrices(self.design.u, sol.w, sol.v)
        with np.errstate(divide="ignore", invalid="ignore"):
            # J = -A^-1 B = -adj(A) B / det A
            r0, r1, r2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
            adj = np.stack([np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)], axis=-1)
            det = np.einsum("...i,...i->...", r0, np.cross(r1, r2))
            return -adj * b[..., None, :] / det[..., None, None]

    def limits(self) -> np.ndarray:
        """(-pi, pi] per joint: the actuated joints turn without limit (continuous, angles modulo 2 pi)."""
        return np.tile([-np.pi, np.pi], (3, 1))

    def kci(self, R: ArrayLike) -> np.ndarray:
        """2-norm 1 / kappa of J (= that of the paper's J^-1 = -B^-1 A, Eq. 5); 0 if singular/unreachable."""
        from .rrr_indices import inverse_condition_number
        from .rrr_kinematics import _inverse_kinematics, velocity_matrices

        sol = _inverse_kinematics(self.design, as_rotation_matrix(R), self.mode)
        A, b = velocity_matrices(self.design.u, sol.w, sol.v)
        with np.errstate(divide="ignore", invalid="ignore"):
            M = -A / b[..., None]
        return np.where(sol.reachable, inverse_condition_number(M, "2"), 0.0)

    def home(self) -> np.ndarray:
        """R = I: the platform axis on the base axis, every leg mid-way in its closure interval."""
        return np.eye(3)


def make_mechanism(name: str, *, sst_design: SSTDesign | None = None, rrr_design: RRRDesign | None = None,
                   mode: ArrayLike | str | None = None) -> Mechanism:
    """'sst' -> :class:`SSTMechanism`, 'rrr' -> :class:`RRRMechanism` (mode only for 'rrr').

    Raises:
        ValueError: for another name.
    """
    if name == "sst":
        return SSTMechanism(sst_design)
    if name == "rrr":
        return RRRMechanism(rrr_design, mode)
    raise ValueError(f"mechanism must be 'sst' or 'rrr', got {name!r}")
