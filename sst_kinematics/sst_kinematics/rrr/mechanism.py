"""The 3-RRR SPM behind the :class:`~sst_kinematics.mechanism.Mechanism` interface, in one working mode.

Per pose on floats (:func:`.ik.leg_ik`, :func:`.conditioning.kci_of_rows`, :func:`.fk.fk_pose`), batched on
numpy (:func:`.ik.inverse_kinematics`, :func:`.fk.forward_kinematics`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from sst_msgs_py.topics import JOINT_NAMES

from ..drawing import Stroke
from ..mechanism import MechanismFK, MechanismIK, PoseFK, PoseSolution, low_kci_message, path_left, path_low_kci
from ..so3.array_ns import NUMPY, SCALAR
from ..so3.linalg3 import rows_of
from ..so3.quaternions import columns_from_quaternion_tuple
from ..so3.rotations import as_rotation_matrix
from . import conditioning as rc
from . import fk as rf
from . import ik as rk
from .design import RRRDesign
from .drawing import rrr_strokes

CLEAR_MARGIN = 1e-6
"""A leg whose IK margin (1 - |c| / hypot(a, b), :class:`.ik.LegIK`) exceeds this closes with room to spare: angle(u_i, v_i)
lies inside its closure interval by far more than rounding, so its :func:`.ik.closure_violation` is 0 exactly."""


class RRRMechanism:
    """The 3-RRR SPM in one working mode; joints are theta_i (formulas: :mod:`.ik`, :mod:`.conditioning`, :mod:`.fk`).

    Joint angles here (arguments and results) are the encoders': theta_model - ``design.joint_offset``
    (:meth:`RRRDesign.joint_from_model`); this class is where the offset is applied for every node.
    """

    name = "rrr"
    joint_symbol = "theta"
    joint_names = JOINT_NAMES

    def __init__(self, design: RRRDesign | None = None, mode: ArrayLike | str | None = None) -> None:
        self.design = RRRDesign.agile_eye() if design is None else design
        self.mode = rk.as_mode(mode)
        self.mode_string = "".join("+" if m > 0 else "-" for m in self.mode)
        self._m = tuple(float(m) for m in self.mode)
        self._off = tuple(self.design.joint_offset)

    # ------------------------------------------------------------------ per pose
    def solve(self, q: Sequence[float], min_kci: float = 0.0, *, unit: bool = False) -> PoseSolution:
        """Closed-form IK per leg on floats (:func:`.ik.leg_ik`), closure violation, KCI."""
        d = self.design
        vs = self._platform_axes(q, unit)
        m0, m1, m2 = self._m
        legs = (rk.leg_ik(SCALAR, d, 0, m0, vs[0]), rk.leg_ik(SCALAR, d, 1, m1, vs[1]), rk.leg_ik(SCALAR, d, 2, m2, vs[2]))
        theta = (legs[0].theta, legs[1].theta, legs[2].theta)
        if self._off != (0.0, 0.0, 0.0):
            theta = tuple(math.remainder(t - o, 2.0 * math.pi) for t, o in zip(theta, self._off))
        if legs[0].margin > CLEAR_MARGIN and legs[1].margin > CLEAR_MARGIN and legs[2].margin > CLEAR_MARGIN:
            violation = (0.0, 0.0, 0.0)  # every leg clearly closes: what closure_violation gives, without its acos
        else:
            violation = (rk.closure_violation(SCALAR, d, 0, vs[0]), rk.closure_violation(SCALAR, d, 1, vs[1]),
                         rk.closure_violation(SCALAR, d, 2, vs[2]))
        extra: dict[str, object] = {"mode": self.mode_string}
        if not (legs[0].closable and legs[1].closable and legs[2].closable):
            return PoseSolution(theta, 0.0, violation, "unreachable",
                                "target out of the workspace: " + _rrr_legs(theta, violation), extra)
        kci = _legs_kci(legs)
        if kci < min_kci:
            return PoseSolution(theta, kci, violation, "low_kci", low_kci_message(kci, min_kci), extra)
        return PoseSolution(theta, kci, violation, "", "", extra)

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        ik = self.ik(path)
        if not np.all(ik.reachable):
            k = int(np.argmin(ik.reachable))
            return path_left(k, len(path), _rrr_legs(ik.q[k], ik.violation[k]))
        return path_low_kci(self.kci(path), min_kci)

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = rf.FK_TOL, max_iter: int = rf.FK_MAX_ITER, kci: bool = False) -> PoseFK:
        """:func:`.fk.fk_pose` from ``warm``, continuing from ``previous`` (default: the warm start's IK joints in
        this working mode). ``kci``: the KCI of the result with these joints (:func:`.fk.pose_kci`, :meth:`solve`'s
        in this working mode).

        Raises:
            ValueError: for non-finite joints or a bad warm quaternion.
        """
        (o0, o1, o2) = off = self._off
        model = (float(joints[0]) + o0, float(joints[1]) + o1, float(joints[2]) + o2) if len(joints) == 3 else joints
        prev = None if previous is None else [float(q) + o for q, o in zip(previous, off)]
        return rf.fk_pose(self.design, model, warm, prev, self._m, tol=tol, max_iter=max_iter, kci=kci)

    def _platform_axes(self, q: Sequence[float], unit: bool) -> list[tuple]:
        """v_i = R v0_i (floats) for the quaternion q (:func:`.ik.platform_axis`); ``unit``: q is validated."""
        ex, ey, ez = columns_from_quaternion_tuple(q, check=not unit)
        d = self.design
        return [rk.platform_axis(d, 0, ex, ey, ez), rk.platform_axis(d, 1, ex, ey, ez), rk.platform_axis(d, 2, ex, ey, ez)]

    def drawing(self, R: np.ndarray, joints: np.ndarray, star_scale: float, joint_marks: bool = False
                ) -> list[Stroke]:
        return rrr_strokes(self.design, R, self.design.model_from_joint(joints), star_scale, joint_marks)

    # ------------------------------------------------------------------ batched
    def ik(self, R: ArrayLike) -> MechanismIK:
        sol = rk.inverse_kinematics(self.design, R, self.mode)
        viol = np.stack([rk.closure_violation(NUMPY, self.design, i, [sol.v[..., i, k] for k in range(3)])
                         for i in range(3)], axis=-1)
        return MechanismIK(q=self.design.joint_from_model(sol.theta), reachable=sol.reachable, violation=viol)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = rf.FK_TOL,
           max_iter: int = rf.FK_MAX_ITER) -> MechanismFK:
        sol = rf.forward_kinematics(self.design, self.design.model_from_joint(q), R0, tol=tol, max_iter=max_iter)
        return MechanismFK(R=sol.R, converged=sol.converged)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        """omega = J theta_dot; inf/NaN entries at singular or unreachable poses (not an error)."""
        sol = rk.inverse_kinematics_unchecked(self.design, as_rotation_matrix(R), self.mode)
        return rc.jacobian_from_velocity_matrices(sol.A, sol.b)

    def limits(self) -> np.ndarray:
        """(-pi, pi] per joint: the actuated joints turn without limit (continuous, angles modulo 2 pi)."""
        return np.tile([-np.pi, np.pi], (3, 1))

    def kci(self, R: ArrayLike) -> np.ndarray:
        """2-norm 1 / kappa of J (= that of the paper's J^-1 = -B^-1 A, Eq. 5); 0 if singular/unreachable."""
        sol = rk.inverse_kinematics_unchecked(self.design, as_rotation_matrix(R), self.mode)
        Ms = rc.scaled_inverse_jacobian(sol)
        with np.errstate(invalid="ignore"):
            k = rc.kci_of_rows(NUMPY, rows_of(Ms))
        return np.where(sol.reachable, k, 0.0)

    def home(self) -> np.ndarray:
        """R = I: the platform axis on the base axis, every leg mid-way in its closure interval."""
        return np.eye(3)


def _legs_kci(legs: Sequence[rk.LegIK]) -> float:
    """The KCI of one pose from its three legs' IK (:func:`.ik.leg_ik`): 1 / kappa of (b1 b2 b3) J^-1."""
    return rc.kci_of_rows(SCALAR, rc.scaled_inverse_jacobian_rows([leg.row for leg in legs], [leg.b for leg in legs]))


def _rrr_legs(theta: Any, violation: Any) -> str:
    """Which 3-RRR legs cannot close, and by how much (rad), for a rejection message."""
    legs = []
    for i, (t, v) in enumerate(zip(theta, violation)):
        if v != 0.0:
            legs.append(f"leg {i + 1} cannot close: angle(u_{i + 1}, v_{i + 1}) is {abs(v):.6g} rad"
                        f" {'below' if v < 0 else 'above'} what its links span")
        elif not math.isfinite(t):
            legs.append(f"leg {i + 1} cannot close: v_{i + 1} on its base axis u_{i + 1} (leg singularity)")
    return "; ".join(legs) or "a leg cannot close"
