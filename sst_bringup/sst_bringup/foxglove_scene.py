"""Foxglove well-known messages of the device: frame transforms and the 3D scene update.

* :func:`device_frames`: ``foxglove.FrameTransforms`` of the device's frames (see
  :class:`FrameNames`): base -> platform (the contract's tool frame, rotated by the
  measured orientation R), platform -> tool tip (the point E on the tool axis, at the
  sphere radius along the platform's z), and base -> commanded / deflected frames.
* :func:`scene_update`: a ``foxglove.SceneUpdate`` with one entity per
  :class:`~sst_bringup.device_scene.ScenePart`, in the base frame.

Quaternions are (x, y, z, w), lengths in m, stamps in ns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from .device_scene import ScenePart


@dataclass(frozen=True)
class FrameNames:
    """Frame ids: ``base`` (parameter base_frame) and ``platform`` (parameter tool_frame); the others derive."""

    base: str
    platform: str

    @property
    def tip(self) -> str:
        """The tool tip E: platform frame moved by the radius along its z (the tool axis)."""
        return f"{self.platform}_tip"

    @property
    def commanded(self) -> str:
        """The commanded orientation (last valid target)."""
        return f"{self.platform}_commanded"

    @property
    def deflected(self) -> str:
        """The loaded orientation of stiffness_node (deflected_orientation)."""
        return f"{self.platform}_deflected"


def _stamp(ns: int) -> Timestamp:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return Timestamp(sec, nsec)


def _quat(q: Sequence[float]) -> Quaternion:
    x, y, z, w = (float(c) for c in q)
    return Quaternion(x=x, y=y, z=z, w=w)


def _transform(stamp_ns: int, parent: str, child: str, q: Sequence[float],
               t: Sequence[float] = (0.0, 0.0, 0.0)) -> FrameTransform:
    return FrameTransform(timestamp=_stamp(stamp_ns), parent_frame_id=parent, child_frame_id=child,
                          translation=Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])), rotation=_quat(q))


def device_frames(names: FrameNames, radius: float, measured: tuple[int, Sequence[float]] | None,
                  commanded: tuple[int, Sequence[float]] | None = None,
                  deflected: tuple[int, Sequence[float]] | None = None) -> FrameTransforms:
    """The device's frame transforms; each orientation is (stamp ns, quaternion (x, y, z, w)) or None."""
    out = []
    if measured is not None:
        out.append(_transform(measured[0], names.base, names.platform, measured[1]))
        out.append(_transform(measured[0], names.platform, names.tip, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, radius)))
    if commanded is not None:
        out.append(_transform(commanded[0], names.base, names.commanded, commanded[1]))
    if deflected is not None:
        out.append(_transform(deflected[0], names.base, names.deflected, deflected[1]))
    return FrameTransforms(transforms=out)


def _colour(rgba: tuple[float, float, float, float]) -> Color:
    r, g, b, a = rgba
    return Color(r=r, g=g, b=b, a=a)


def _points(p: np.ndarray) -> list[Point3]:
    return [Point3(x=x, y=y, z=z) for x, y, z in p.tolist()]


_IDENTITY = Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def _pose_at(p: np.ndarray) -> Pose:
    return Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def arrow_orientation(tail: np.ndarray, head: np.ndarray) -> tuple[np.ndarray, float]:
    """(quaternion (4,) x, y, z, w turning +x onto head - tail, length in m): a Foxglove arrow points along +x.

    The shortest rotation e_x -> d: q = (e_x x d, 1 + e_x . d) normalised; about z when exactly antiparallel.
    Near antiparallel, 1 + x_x cancels: it is taken as (x_y^2 + x_z^2) / (1 - x_x), the same number without
    the cancellation, so a direction 1e-7 off -e_x is kept.
    """
    d = np.asarray(head, dtype=float) - np.asarray(tail, dtype=float)
    length = float(np.linalg.norm(d))
    if length < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0]), 0.0
    x = d / length
    w = 1.0 + x[0] if x[0] >= 0.0 else (x[1] * x[1] + x[2] * x[2]) / (1.0 - x[0])
    q = np.array([0.0, -x[2], x[1], w])  # e_x cross x = (0, -x_z, x_y)
    n = float(np.linalg.norm(q))
    if n == 0.0:  # exactly antiparallel: any half turn about an axis normal to e_x
        return np.array([0.0, 0.0, 1.0, 0.0]), length
    return q / n, length


def _entity(part: ScenePart, frame: str, stamp: Timestamp) -> SceneEntity:
    colour = _colour(part.colour)
    kwargs: dict = {}
    if part.kind == "line":
        bounds = [*(part.strips or (0,)), len(part.points)]
        kwargs["lines"] = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_IDENTITY, thickness=part.size,
                                         points=_points(part.points[a:b]), color=colour)
                           for a, b in zip(bounds[:-1], bounds[1:], strict=False)]
    elif part.kind == "arrow":
        q, length = arrow_orientation(part.points[0], part.points[1])
        tail = part.points[0]
        pose = Pose(position=Vector3(x=float(tail[0]), y=float(tail[1]), z=float(tail[2])), orientation=_quat(q))
        kwargs["arrows"] = [ArrowPrimitive(pose=pose, shaft_length=0.85 * length, shaft_diameter=part.size,
                                           head_length=0.15 * length, head_diameter=2.0 * part.size, color=colour)]
    else:
        d = Vector3(x=part.size, y=part.size, z=part.size)
        kwargs["spheres"] = [SpherePrimitive(pose=_pose_at(p), size=d, color=colour) for p in part.points]
    return SceneEntity(timestamp=stamp, frame_id=frame, id=part.name, frame_locked=True, **kwargs)


def scene_update(parts: Sequence[ScenePart], frame: str, stamp_ns: int) -> SceneUpdate:
    """A SceneUpdate replacing every entity (id = part name) in ``frame`` at ``stamp_ns``."""
    stamp = _stamp(stamp_ns)
    return SceneUpdate(entities=[_entity(p, frame, stamp) for p in parts])
