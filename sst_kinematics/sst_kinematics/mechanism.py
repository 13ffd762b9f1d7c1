"""The mechanism models: one interface the SST (3-RRP) and the 3-RRR SPM both implement.

Nodes drive either device without knowing which: ``make_mechanism("sst")`` /
``make_mechanism("rrr", mode="+++")``. Two layers:

* per pose, what a node calls once per message: :meth:`Mechanism.solve` (one target quaternion ->
  joint command, KCI, feasibility and the reason when not feasible), :meth:`Mechanism.fk_pose`
  (FK warm-started from the last pose, with continuation when a jump leaves its basin),
  :meth:`Mechanism.check_path` (a sampled path, e.g. ik_node's slerp), :meth:`Mechanism.drawing`
  (viz_node's strokes), ``joint_symbol`` / ``joint_names``, :meth:`Mechanism.limits`,
  :meth:`Mechanism.home`;
* batched, for analysis and the drive: ``ik``, ``fk``, ``jacobian``, ``kci`` over (..., 3, 3).

Orientations R are (..., 3, 3) base <- platform, quaternions (x, y, z, w); joints in rad; the
Jacobian maps joint rates to the platform angular velocity in the base frame, omega = J q_dot
(rad/s); KCI = sigma_min / sigma_max of J (0 at a singularity or outside the workspace). A joint
whose limits span a full turn is continuous (no hard stop, angles modulo 2 pi): see
:func:`continuous_joints`. The SST model wraps the SST library (:mod:`.scalar` per pose,
:mod:`.conditioning` / :mod:`.forward_kinematics` batched); the 3-RRR's formulas live once in
:mod:`.rrr_kinematics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike
from sst_msgs_py.topics import JOINT_NAMES

from . import device_geometry
from . import rrr_kinematics as rk
from .array_ns import NUMPY, SCALAR
from .conditioning import ik_kci
from .design import SSTDesign
from .device_geometry import Stroke
from .forward_kinematics import FK_MAX_ITER, FK_TOL, forward_kinematics, home_pose
from .linalg3 import rows_of
from .load_singularity import LOAD_DET_MIN, radial_determinant
from .rotations import (
    as_rotation_matrix,
    matrix_to_quaternion,
    quaternion_from_columns,
    quaternion_to_matrix,
)
from .rrr_design import RRRDesign
from .scalar import quaternion_columns_checked, scalar_kinematics

Quat = tuple[float, float, float, float]


MECHANISMS = ("sst", "rrr")
"""The mechanism names :func:`make_mechanism` builds (the ``mechanism`` parameter's choices)."""

RRR_CONTINUATION_STEPS = 8
"""Sub-steps of the joint path when the 3-RRR's warm-started FK does not converge in one go."""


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


class PoseSolution(NamedTuple):
    """One target solved: what a node needs to command it or to say why not.

    Attributes:
        joints: the three joint angles in rad (NaN for a 3-RRR leg that cannot close).
        kci: sigma_min / sigma_max of J in [0, 1].
        violation: per joint, rad, signed excess over what the joint can do (0 inside).
        reason: "" when feasible, else ``unreachable``, ``not_assembled`` (SST), ``load_singular``
            (SST) or ``low_kci``.
        message: the human-readable detail of ``reason`` ("" when feasible).
        extra: mechanism-specific status values (SST: ``assembled``; 3-RRR: ``mode``).
    """

    joints: tuple[float, float, float]
    kci: float
    violation: tuple[float, float, float]
    reason: str
    message: str
    extra: dict[str, object]

    @property
    def feasible(self) -> bool:
        return not self.reason


class PoseFK(NamedTuple):
    """One FK solve: quaternion (x, y, z, w), w >= 0; converged; continued (the warm start alone failed)."""

    quaternion: Quat
    converged: bool
    continued: bool


@runtime_checkable
class Mechanism(Protocol):
    """What the nodes need from a spherical parallel manipulator."""

    name: str
    joint_symbol: str
    joint_names: tuple[str, str, str]

    # ---- per pose
    def solve(self, q: Sequence[float], min_kci: float = 0.0) -> PoseSolution:
        """Joint command, KCI and feasibility of one target quaternion (x, y, z, w) (normalised here).

        Raises:
            ValueError: for a non-finite or zero quaternion.
        """
        ...

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        """None if every orientation of ``path`` (n, 3, 3) is feasible with KCI >= min_kci, else (reason, message)."""
        ...

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = ..., max_iter: int = ...) -> PoseFK:
        """FK of one joint vector from the warm-start quaternion ``warm`` (the last pose, whose joints
        were ``previous``); continues along the joint path when the warm start alone fails.

        Raises:
            ValueError: for non-finite joints or a bad warm start.
        """
        ...

    def drawing(self, R: np.ndarray, joints: np.ndarray, star_scale: float, joint_marks: bool = False
                ) -> list[Stroke]:
        """The device drawn at orientation R (3, 3) and joints (3,) rad, in units of the sphere radius; with
        ``joint_marks``, also the joints themselves (axes, dots: the 3D scene's extra parts)."""
        ...

    # ---- batched
    def ik(self, R: ArrayLike) -> MechanismIK: ...

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = ...,
           max_iter: int = ...) -> MechanismFK:
        """Batched FK of joints q (..., 3) from R0 (default the home pose); the defaults of tol and max_iter are
        each model's (:data:`.forward_kinematics.FK_TOL`, :data:`.rrr_kinematics.FK_TOL`, ...)."""
        ...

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


def _low_kci(kci: float, min_kci: float) -> str:
    return f"target too close to a singularity: KCI {kci:.4g} < min_kci {min_kci:g}"


def _path_low_kci(kci: np.ndarray, min_kci: float) -> tuple[str, str] | None:
    k = int(np.argmin(kci))
    if kci[k] < min_kci:
        return "path_low_kci", (f"interpolated path passes near a singularity: KCI {kci[k]:.4g}"
                                f" < min_kci {min_kci:g}")
    return None


def _path_left(k: int, n: int, why: str) -> tuple[str, str]:
    return "path_unreachable", f"interpolated path leaves the workspace {k}/{n - 1} of the way ({why})"


def _quat(R: np.ndarray) -> Quat:
    return tuple(float(x) for x in matrix_to_quaternion(R))  # type: ignore[return-value]


class SSTMechanism:
    """The SST (3-RRP); joints are the actuator angles gamma_i as the drive sees them.

    Joint angles (commands, ``joint_states``, :meth:`limits`, ``ik``/``fk``/``fk_pose``/``drawing``
    arguments and results) are the design's joint angles: gamma_model - ``design.joint_offset``
    (:meth:`SSTDesign.joint_from_model`); this class is where the offset is applied for every node.
    Stroke violations and the messages' gamma values are model angles (Eq. 15).
    """

    name = "sst"
    joint_symbol = "gamma"
    joint_names = JOINT_NAMES
    """Joint names on the wire (JointState ``name``), the contract's :data:`sst_msgs_py.topics.JOINT_NAMES` for
    both devices: drives, bags and the ros2_control mirror key on them; statuses and messages use
    ``joint_symbol``."""

    def __init__(self, design: SSTDesign | None = None) -> None:
        self.design = SSTDesign.isotropic() if design is None else design
        self._kin = scalar_kinematics(self.design)
        off = self.design.joint_offset
        self._offset = tuple(float(x) for x in off) if np.any(off != 0.0) else None  # None: joint = model angles

    # ------------------------------------------------------------------ per pose
    def solve(self, q: Sequence[float], min_kci: float = 0.0) -> PoseSolution:
        """Eq. 15 IK, stroke check, Eq. 1 assembly, load singularity (det[r1 r2 r3], :mod:`.load_singularity`), KCI."""
        sol = self._kin.solve_quaternion(q)
        extra = {"assembled": sol.assembled}
        reason = message = ""
        if not sol.reachable:
            reason = "unreachable"
            message = "target out of the workspace: " + "; ".join(
                f"gamma_{i + 1} = {g:.6g} rad is {abs(v):.6g} rad {'below' if v < 0 else 'above'} its stroke"
                for i, (g, v) in enumerate(zip(sol.gamma, sol.violation)) if v != 0.0)
        elif not sol.assembled:
            reason = "not_assembled"
            message = ("target is within the strokes but not physically assembled: a slider would sit on a star"
                       " branch's backward extension (tool axis outside the base triangle)")
        else:
            det = radial_determinant(self.design, SCALAR, sol.gamma)
            if abs(det) < LOAD_DET_MIN:
                reason = "load_singular"
                message = (f"target is a load singularity: det[r1 r2 r3] = {det:.3g} (|det| < {LOAD_DET_MIN:g}),"
                           " the sliders' directions are nearly coplanar (e.g. the tool axis on a base vertex) and"
                           " the star's reaction forces under a torque grow as 1/det (Eq. 33)")
            elif sol.kci < min_kci:
                reason, message = "low_kci", _low_kci(sol.kci, min_kci)
        joints = sol.gamma if self._offset is None else tuple(g - o for g, o in zip(sol.gamma, self._offset))
        return PoseSolution(joints, sol.kci, sol.violation, reason, message, extra)

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        sol = ik_kci(self.design, path)
        feasible = sol.reachable & sol.assembled
        if not np.all(feasible):
            k = int(np.argmin(feasible))
            why = (f"stroke violation {np.round(sol.violation[k], 6).tolist()} rad" if not sol.reachable[k]
                   else "not assembled")
            return _path_left(k, len(path), why)
        det = radial_determinant(self.design, NUMPY, [sol.gamma[..., i] for i in range(3)])
        if np.any(np.abs(det) < LOAD_DET_MIN):
            k = int(np.argmax(np.abs(det) < LOAD_DET_MIN))
            return "path_load_singular", (f"interpolated path crosses a load singularity {k}/{len(path) - 1} of the"
                                          f" way: det[r1 r2 r3] = {det[k]:.3g} (|det| < {LOAD_DET_MIN:g})")
        return _path_low_kci(sol.kci, min_kci)

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = FK_TOL, max_iter: int = FK_MAX_ITER) -> PoseFK:
        """Scalar Newton from ``warm``; if it fails, the batched solver's continuation along the actuator path."""
        if self._offset is not None:
            joints = tuple(float(g) + o for g, o in zip(joints, self._offset))
        sol = self._kin.fk(joints, warm, tol=tol, max_iter=max_iter)
        if sol.converged:
            return PoseFK(sol.quaternion, True, False)
        R, ok = forward_kinematics(self.design, np.array(joints, dtype=float), quaternion_to_matrix(np.array(warm)),
                                   return_status=True, tol=tol, max_iter=max_iter)
        return PoseFK(_quat(R) if ok else sol.quaternion, bool(ok), True)

    def drawing(self, R: np.ndarray, joints: np.ndarray, star_scale: float, joint_marks: bool = False
                ) -> list[Stroke]:
        return device_geometry.sst_strokes(self.design, R, self.design.model_from_joint(joints), star_scale,
                                           joint_marks)

    # ------------------------------------------------------------------ batched
    def ik(self, R: ArrayLike) -> MechanismIK:
        """Actuator angles; reachable = strokes respected and the Eq. 1 branch assembled."""
        sol = ik_kci(self.design, R)
        return MechanismIK(q=self.design.joint_from_model(sol.gamma), reachable=sol.reachable & sol.assembled,
                           violation=sol.violation)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = FK_TOL,
           max_iter: int = FK_MAX_ITER) -> MechanismFK:
        R, ok = forward_kinematics(self.design, self.design.model_from_joint(q), R0, return_status=True, tol=tol,
                                   max_iter=max_iter)
        return MechanismFK(R=R, converged=ok)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        from .conditioning import jacobian

        return jacobian(self.design, R)

    def limits(self) -> np.ndarray:
        """(3, 2) joint limits in rad: the strokes (model angles) in joint angles, strokes - joint_offset."""
        return np.array(self.design.strokes) - self.design.joint_offset[:, None]

    def kci(self, R: ArrayLike) -> np.ndarray:
        """Eq. 22 of the SST paper; 0 where not reachable or not assembled."""
        sol = ik_kci(self.design, R)
        return np.where(sol.reachable & sol.assembled, sol.kci, 0.0)

    def home(self) -> np.ndarray:
        """The design's home pose: tool axis on the base triangle's centroid direction, psi = 0."""
        return home_pose(self.design)


class RRRMechanism:
    """The 3-RRR SPM in one working mode; joints are theta_i (formulas: :mod:`.rrr_kinematics`)."""

    name = "rrr"
    joint_symbol = "theta"
    joint_names = JOINT_NAMES

    def __init__(self, design: RRRDesign | None = None, mode: ArrayLike | str | None = None) -> None:
        self.design = RRRDesign.agile_eye() if design is None else design
        self.mode = rk.as_mode(mode)
        self.mode_string = "".join("+" if m > 0 else "-" for m in self.mode)
        self._m = tuple(float(m) for m in self.mode)

    # ------------------------------------------------------------------ per pose
    def solve(self, q: Sequence[float], min_kci: float = 0.0) -> PoseSolution:
        """Closed-form IK per leg on floats (:func:`.rrr_kinematics.leg_ik`), closure violation, KCI."""
        d = self.design
        vs = self._platform_axes(q)
        legs = [rk.leg_ik(SCALAR, d, i, self._m[i], vs[i]) for i in range(3)]
        theta = tuple(leg.theta for leg in legs)
        violation = tuple(rk.closure_violation(SCALAR, d, i, vs[i]) for i in range(3))
        extra: dict[str, object] = {"mode": self.mode_string}
        if not all(leg.closable for leg in legs):
            return PoseSolution(theta, 0.0, violation, "unreachable",
                                "target out of the workspace: " + _rrr_legs(theta, violation), extra)
        kci = rk.kci_of_rows(rk.scaled_inverse_jacobian_rows([leg.row for leg in legs], [leg.b for leg in legs]),
                             SCALAR)
        if kci < min_kci:
            return PoseSolution(theta, kci, violation, "low_kci", _low_kci(kci, min_kci), extra)
        return PoseSolution(theta, kci, violation, "", "", extra)

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        ik = self.ik(path)
        if not np.all(ik.reachable):
            k = int(np.argmin(ik.reachable))
            return _path_left(k, len(path), _rrr_legs(ik.q[k], ik.violation[k]))
        return _path_low_kci(self.kci(path), min_kci)

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = rk.FK_TOL, max_iter: int = rk.FK_MAX_ITER) -> PoseFK:
        """Newton on floats from ``warm`` (:func:`.rrr_kinematics.fk_columns`); if it fails, continuation along the
        joint path from ``previous`` (default: the warm start's IK joints), each joint the short way round, in
        RRR_CONTINUATION_STEPS steps.

        Raises:
            ValueError: for non-finite joints or a bad warm quaternion.
        """
        theta = tuple(float(x) for x in joints)
        if len(theta) != 3 or not all(math.isfinite(x) for x in theta):
            raise ValueError(f"theta must be 3 finite angles in rad, got {tuple(joints)!r}")
        cols = quaternion_columns_checked(warm)
        d = self.design
        sol = rk.fk_columns(SCALAR, d, theta, *cols, tol=tol, max_iter=max_iter, max_step=rk.FK_MAX_STEP)
        if rk.fk_converged(sol.residual, tol):
            return PoseFK(quaternion_from_columns(SCALAR, sol.ex, sol.ey, sol.ez), True, False)
        start = tuple(float(x) for x in previous) if previous is not None else self.solve(warm).joints
        if not all(math.isfinite(x) for x in start):
            return PoseFK(quaternion_from_columns(SCALAR, *cols), False, True)
        step = [math.remainder(t - s0, 2.0 * math.pi) for t, s0 in zip(theta, start)]
        for k in range(1, RRR_CONTINUATION_STEPS + 1):
            s = k / RRR_CONTINUATION_STEPS
            sol = rk.fk_columns(SCALAR, d, [s0 + s * st for s0, st in zip(start, step)], *cols, tol=tol,
                                max_iter=max_iter, max_step=rk.FK_MAX_STEP)
            cols = (sol.ex, sol.ey, sol.ez)
        return PoseFK(quaternion_from_columns(SCALAR, *cols), bool(rk.fk_converged(sol.residual, tol)), True)

    def _platform_axes(self, q: Sequence[float]) -> list[tuple]:
        """v_i = R v0_i (floats) for the quaternion q (:func:`.rrr_kinematics.platform_axis`)."""
        cols = quaternion_columns_checked(q)
        return [rk.platform_axis(self.design, i, *cols) for i in range(3)]

    def drawing(self, R: np.ndarray, joints: np.ndarray, star_scale: float, joint_marks: bool = False
                ) -> list[Stroke]:
        return device_geometry.rrr_strokes(self.design, R, joints, star_scale, joint_marks)

    # ------------------------------------------------------------------ batched
    def ik(self, R: ArrayLike) -> MechanismIK:
        sol = rk.inverse_kinematics(self.design, R, self.mode)
        viol = np.stack([rk.closure_violation(NUMPY, self.design, i, [sol.v[..., i, k] for k in range(3)])
                         for i in range(3)], axis=-1)
        return MechanismIK(q=sol.theta, reachable=sol.reachable, violation=viol)

    def fk(self, q: ArrayLike, R0: ArrayLike | None = None, *, tol: float = rk.FK_TOL,
           max_iter: int = rk.FK_MAX_ITER) -> MechanismFK:
        sol = rk.forward_kinematics(self.design, q, R0, tol=tol, max_iter=max_iter)
        return MechanismFK(R=sol.R, converged=sol.converged)

    def jacobian(self, R: ArrayLike) -> np.ndarray:
        """omega = J theta_dot; inf/NaN entries at singular or unreachable poses (not an error)."""
        sol = rk._inverse_kinematics(self.design, as_rotation_matrix(R), self.mode)
        return rk.jacobian_from_velocity_matrices(sol.A, sol.b)

    def limits(self) -> np.ndarray:
        """(-pi, pi] per joint: the actuated joints turn without limit (continuous, angles modulo 2 pi)."""
        return np.tile([-np.pi, np.pi], (3, 1))

    def kci(self, R: ArrayLike) -> np.ndarray:
        """2-norm 1 / kappa of J (= that of the paper's J^-1 = -B^-1 A, Eq. 5); 0 if singular/unreachable."""
        sol = rk._inverse_kinematics(self.design, as_rotation_matrix(R), self.mode)
        Ms = rk.scaled_inverse_jacobian(sol)
        with np.errstate(invalid="ignore"):
            k = rk.kci_of_rows(rows_of(Ms))
        return np.where(sol.reachable, k, 0.0)

    def home(self) -> np.ndarray:
        """R = I: the platform axis on the base axis, every leg mid-way in its closure interval."""
        return np.eye(3)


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
