"""The SST (3-RRP) behind the :class:`~sst_kinematics.mechanism.Mechanism` interface.

Per pose on floats (:mod:`.scalar`), batched on numpy (:mod:`.conditioning`, :mod:`.fk`); the joint
offset of the design is applied here, once, for every node.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from sst_msgs_py.topics import JOINT_NAMES

from ..drawing import Stroke
from ..mechanism import MechanismFK, MechanismIK, PoseFK, PoseSolution, Quat, low_kci_message, path_left, path_low_kci
from ..so3.array_ns import NUMPY
from ..so3.quaternions import matrix_from_quaternion, quaternion_from_matrix
from .conditioning import ik_kci, jacobian
from .design import SSTDesign
from .drawing import sst_strokes
from .fk import FK_MAX_ITER, FK_TOL, forward_kinematics, home_pose
from .load_singularity import LOAD_DET_MIN, radial_determinant, radial_determinant_from_ik
from .scalar import scalar_kinematics


def _quat(R: np.ndarray) -> Quat:
    return tuple(float(x) for x in quaternion_from_matrix(R))  # type: ignore[return-value]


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
    def solve(self, q: Sequence[float], min_kci: float = 0.0, *, unit: bool = False) -> PoseSolution:
        """Eq. 15 IK, stroke check, Eq. 1 assembly, load singularity (det[r1 r2 r3], :mod:`.load_singularity`, from
        the IK's own r_i), KCI."""
        sol = self._kin.solve_quaternion(q, unit=unit, rows=True)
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
            det = radial_determinant_from_ik(self.design, sol.gamma, sol.hr, sol.h)
            if abs(det) < LOAD_DET_MIN:
                reason = "load_singular"
                message = (f"target is a load singularity: det[r1 r2 r3] = {det:.3g} (|det| < {LOAD_DET_MIN:g}),"
                           " the sliders' directions are nearly coplanar (e.g. the tool axis on a base vertex) and"
                           " the star's reaction forces under a torque grow as 1/det (Eq. 33)")
            elif sol.kci < min_kci:
                reason, message = "low_kci", low_kci_message(sol.kci, min_kci)
        joints = sol.gamma if self._offset is None else tuple(g - o for g, o in zip(sol.gamma, self._offset))
        return PoseSolution(joints, sol.kci, sol.violation, reason, message, extra)

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        sol = ik_kci(self.design, path)
        feasible = sol.reachable & sol.assembled
        if not np.all(feasible):
            k = int(np.argmin(feasible))
            why = (f"stroke violation {np.round(sol.violation[k], 6).tolist()} rad" if not sol.reachable[k]
                   else "not assembled")
            return path_left(k, len(path), why)
        det = radial_determinant(NUMPY, self.design, [sol.gamma[..., i] for i in range(3)])
        if np.any(np.abs(det) < LOAD_DET_MIN):
            k = int(np.argmax(np.abs(det) < LOAD_DET_MIN))
            return "path_load_singular", (f"interpolated path crosses a load singularity {k}/{len(path) - 1} of the"
                                          f" way: det[r1 r2 r3] = {det[k]:.3g} (|det| < {LOAD_DET_MIN:g})")
        return path_low_kci(sol.kci, min_kci)

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = FK_TOL, max_iter: int = FK_MAX_ITER, kci: bool = False) -> PoseFK:
        """Scalar Newton from ``warm``; if it fails, the batched solver's continuation along the actuator path.
        ``kci``: the scalar FK's own (:meth:`.scalar.ScalarKinematics.fk`), after a continuation :meth:`solve`'s."""
        if self._offset is not None:
            joints = tuple(float(g) + o for g, o in zip(joints, self._offset))
        sol = self._kin.fk(joints, warm, tol=tol, max_iter=max_iter, kci=kci)
        if sol.converged:
            return PoseFK(sol.quaternion, True, False, sol.kci)
        R, ok = forward_kinematics(self.design, np.array(joints, dtype=float), matrix_from_quaternion(np.array(warm)),
                                   return_status=True, tol=tol, max_iter=max_iter)
        if not ok:
            return PoseFK(sol.quaternion, False, True)
        q = _quat(R)
        return PoseFK(q, True, True, self._kin.solve_quaternion(q, unit=True).kci if kci else None)

    def drawing(self, R: np.ndarray, joints: np.ndarray, star_scale: float, joint_marks: bool = False
                ) -> list[Stroke]:
        return sst_strokes(self.design, R, self.design.model_from_joint(joints), star_scale,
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
