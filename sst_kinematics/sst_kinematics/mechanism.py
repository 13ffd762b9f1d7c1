"""The mechanism interface: one Protocol the SST (3-RRP) and the 3-RRR SPM both implement, and its result types.

Nodes drive either device without knowing which (:class:`.sst.mechanism.SSTMechanism`,
:class:`.rrr.mechanism.RRRMechanism`; ``ros_params.ModelParameters`` builds the one the ``mechanism``
parameter names). Two layers:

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
:func:`continuous_joints`. The rejection messages both models share are here too
(:func:`low_kci_message`, :func:`path_low_kci`, :func:`path_left`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .drawing import Stroke

Quat = tuple[float, float, float, float]


STROKE_TOL = 1e-9
"""Tolerance in rad of every joint-limit check: a joint within [lo - STROKE_TOL, hi + STROKE_TOL] is inside
its limits (the SST's strokes in every IK path, the drive's stops), so a pose exactly on a stroke end
survives rounding."""

MECHANISMS = ("sst", "rrr")
"""The mechanism names (the ``mechanism`` parameter's choices): the ``name`` of each model."""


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
    """One FK solve: quaternion (x, y, z, w), w >= 0; converged; continued (the warm start alone failed); kci: the
    KCI of the pose (as :meth:`Mechanism.solve` gives it) when asked for with ``kci=True`` and converged, else None."""

    quaternion: Quat
    converged: bool
    continued: bool
    kci: float | None = None


@runtime_checkable
class Mechanism(Protocol):
    """What the nodes need from a spherical parallel manipulator."""

    name: str
    joint_symbol: str
    joint_names: tuple[str, str, str]

    # ---- per pose
    def solve(self, q: Sequence[float], min_kci: float = 0.0, *, unit: bool = False) -> PoseSolution:
        """Joint command, KCI and feasibility of one target quaternion (x, y, z, w) (normalised here; with
        ``unit``, a quaternion the caller has already validated, e.g. ik_node's: not checked again).

        Raises:
            ValueError: (not ``unit``) for a non-finite or zero quaternion.
        """
        ...

    def check_path(self, path: np.ndarray, min_kci: float) -> tuple[str, str] | None:
        """None if every orientation of ``path`` (n, 3, 3) is feasible with KCI >= min_kci, else (reason, message)."""
        ...

    def fk_pose(self, joints: Sequence[float], warm: Sequence[float], previous: Sequence[float] | None = None, *,
                tol: float = ..., max_iter: int = ..., kci: bool = False) -> PoseFK:
        """FK of one joint vector from the warm-start quaternion ``warm`` (the last pose, whose joints
        were ``previous``); continues along the joint path when the warm start alone fails. With ``kci``,
        also the pose's KCI from the FK's own last evaluation (one call instead of an FK and a :meth:`solve`:
        the velocity servo's set-point).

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
        each model's (:data:`.sst.fk.FK_TOL`, :data:`.rrr.fk.FK_TOL`, ...)."""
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


def low_kci_message(kci: float, min_kci: float) -> str:
    """The ``low_kci`` rejection message of a target whose KCI is below ``min_kci``."""
    return f"target too close to a singularity: KCI {kci:.4g} < min_kci {min_kci:g}"


def path_low_kci(kci: np.ndarray, min_kci: float) -> tuple[str, str] | None:
    """(``path_low_kci``, message) if the smallest KCI along a path (n,) is below ``min_kci``, else None."""
    k = int(np.argmin(kci))
    if kci[k] < min_kci:
        return "path_low_kci", (f"interpolated path passes near a singularity: KCI {kci[k]:.4g}"
                                f" < min_kci {min_kci:g}")
    return None


def path_left(k: int, n: int, why: str) -> tuple[str, str]:
    """(``path_unreachable``, message) for a path of n samples whose sample k is infeasible (``why``)."""
    return "path_unreachable", f"interpolated path leaves the workspace {k}/{n - 1} of the way ({why})"
