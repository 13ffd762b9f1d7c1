"""The ``design.*`` node parameters, validated whole into an :class:`SSTDesign`.

``design.base`` (9 doubles: v1, v2, v3 column-major, i.e. the three unit vertices
one after the other), ``design.alpha`` (3 star angles in rad, sum 2 pi),
``design.strokes`` (6 doubles: lo_1, hi_1, lo_2, hi_2, lo_3, hi_3 in rad) and
``design.radius`` (m) and ``design.joint_offset`` (3 actuator zero offsets in rad: model angle =
joint angle + offset, see :class:`SSTDesign`; written by ``sst-analyze calibrate``). A set that would not make a valid design is refused with
the design's own ValueError message and the old values are kept.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from rclpy.node import Node
from sst_msgs_py.node_support import ParameterSet, ParamSpec

from ..design import SSTDesign

_ISO = SSTDesign.isotropic()

DESIGN_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("design.base", [float(x) for x in _ISO.base.T.reshape(-1)],
              "base triangle vertices v1, v2, v3 (unit vectors, base frame), 9 doubles column-major", length=9,
              lo=-1.0, hi=1.0),
    ParamSpec("design.alpha", [float(x) for x in _ISO.alpha],
              "star angles alpha_1..alpha_3 in rad, each in (0, pi), summing to 2 pi", length=3,
              lo=0.0, hi=float(np.pi), lo_open=True, hi_open=True),
    ParamSpec("design.strokes", [float(x) for x in _ISO.strokes.reshape(-1)],
              "actuator strokes lo_1, hi_1, lo_2, hi_2, lo_3, hi_3 in rad (lo <= hi)", length=6,
              lo=-float(np.pi), hi=float(np.pi)),
    ParamSpec("design.radius", float(_ISO.radius), "sphere radius in m", lo=0.0, hi=100.0, lo_open=True),
    ParamSpec("design.joint_offset", [0.0, 0.0, 0.0],
              "actuator zero offsets in rad: model gamma = joint (encoder) gamma + offset", length=3,
              lo=-float(np.pi), hi=float(np.pi)),
)
"""Parameter specs of the design; defaults are the paper's isotropic design (radius 1 m)."""


def design_from_values(values: Mapping[str, Any]) -> SSTDesign:
    """SSTDesign from ``design.*`` values (name -> value). Raises ValueError with the reason."""
    base = np.asarray(values["design.base"], dtype=float)
    if base.size != 9:
        raise ValueError(f"design.base needs 9 values, got {base.size}")
    return SSTDesign(base=base.reshape(3, 3).T, alpha=np.asarray(values["design.alpha"], dtype=float),
                     strokes=np.asarray(values["design.strokes"], dtype=float).reshape(3, 2),
                     radius=float(values["design.radius"]),
                     joint_offset=np.asarray(values.get("design.joint_offset", (0.0, 0.0, 0.0)), dtype=float))


def design_to_values(design: SSTDesign) -> dict[str, Any]:
    """The ``design.*`` parameter values of a design (inverse of :func:`design_from_values`)."""
    return {"design.base": [float(x) for x in design.base.T.reshape(-1)],
            "design.alpha": [float(x) for x in design.alpha],
            "design.strokes": [float(x) for x in design.strokes.reshape(-1)],
            "design.radius": float(design.radius),
            "design.joint_offset": [float(x) for x in design.joint_offset]}


def _check(values: Mapping[str, Any]) -> str | None:
    try:
        design_from_values(values)
    except ValueError as exc:
        return f"invalid design: {exc}"
    return None


class DesignParameters:
    """Declares the ``design.*`` parameters on ``node``; ``.design`` is the current SSTDesign.

    ``on_change(design)`` runs after an accepted change.
    """

    def __init__(self, node: Node, on_change: Callable[[SSTDesign], None] | None = None) -> None:
        self._callback = on_change
        self.params = ParameterSet(node, DESIGN_SPECS, checks=[_check], on_change=self._changed)
        self.design = design_from_values(self.params.values)

    def _changed(self, names: set[str]) -> None:
        self.design = design_from_values(self.params.values)
        if self._callback is not None:
            self._callback(self.design)
