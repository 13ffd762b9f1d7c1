"""One small interface both orientation devices implement: ik, fk, jacobian, limits.

So a node (or a comparison) can drive the SST (3-RRP) or the 3-RRR SPM without
knowing which: ``make_mechanism("sst")`` / ``make_mechanism("rrr", mode="+++")``.
Orientations R are (..., 3, 3) base <- platform; joints q (..., 3) in rad; the
Jacobian maps joint rates to the platform angular velocity in the base frame,
omega = J q_dot (rad/s).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .design import SSTDesign
from .rotations import as_rotation_matrix, rotvec_to_matrix
from .rrr_design import RRRDesign


class MechanismIK(NamedTuple):
    """q (..., 3) joint angles in rad (3-RRR: NaN where a leg cannot close); reachable (...) bool, limits included."""

    q: np.ndarray
    reachable: np.ndarray


class MechanismFK(NamedTuple):
    """R (..., 3, 3) platform orientations; converged (...) bool."""

    R: np.ndarray
    converged: np.ndarray


@runtime_checkable
class Mechanism(Protocol):
    """What the nodes need from a spherical parallel manipulator."""

    name: str

    def ik(self, R: ArrayLike) -> MechanismIK: ...

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None) -> MechanismFK: ...

    def jacobian(self, R: ArrayLike) -> np.ndarray: ...

    def limits(self) -> np.ndarray:
        """(3, 2) array of (lo, hi) joint limits in rad."""
        ...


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
        return MechanismIK(q=sol.gamma, reachable=sol.reachable & sol.assembled)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None) -> MechanismFK:
        from .forward_kinematics import forward_kinematics

        R, ok = forward_kinematics(self.design, q, R0, return_status=True)
        return MechanismFK(R=R, converged=ok)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        from .conditioning import jacobian

        return jacobian(self.design, R)

    def limits(self) -> np.ndarray:
        return np.array(self.design.strokes)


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
        return MechanismIK(q=sol.theta, reachable=sol.reachable)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None) -> MechanismFK:
        from .rrr_kinematics import forward_kinematics

        sol = forward_kinematics(self.design, q, R0)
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
        return np.tile([-np.pi, np.pi], (3, 1))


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
