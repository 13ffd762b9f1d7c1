"""The device as a list of drawable parts (pure numpy): what the Foxglove bridge's 3D scene shows.

Built from the geometry the models use (:mod:`sst_kinematics.nodes.device_geometry`:
the same functions viz_node draws its markers with), in the configured design:

* SST (3-RRP): the sphere, the base triangle's arcs P_iP_{i+1}, the actuator axes w_i
  (Eq. 2; each slider turns about w_i), the actuator links (arc P_i -> R_i, the travelled
  stroke gamma_i), the sliders R_i (Eq. 12), the moving star (arcs E -> R_i) and the
  tool axis O -> E (s = R e_z, Eq. 5);
* 3-RRR: the sphere, the base joint axes u_i, the proximal links (arcs u_i w_i), the
  intermediate joints w_i, the distal links (arcs w_i v_i), the platform (arcs
  v_1 v_2 v_3) and the platform axis R e_z.

Both add, when given, the commanded tool axis R_cmd e_z and the deflected tool axis
R_defl e_z (the loaded orientation Exp(delta_phi) R of stiffness_node). Points are in
the base frame in m (unit vectors scaled by the design's sphere radius).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from sst_kinematics.design import SSTDesign
from sst_kinematics.mechanism import RRRMechanism
from sst_kinematics.nodes.device_geometry import great_arc, leg_points, rrr_axes, star_tips
from sst_kinematics.rotations import matrix_to_rotvec, rotvec_to_matrix

PartKind = Literal["line", "arrow", "points", "sphere"]

COLOURS: dict[str, tuple[float, float, float, float]] = {
    "sphere": (0.6, 0.6, 0.7, 0.15), "base": (0.2, 0.2, 0.9, 1.0), "axis": (0.45, 0.45, 0.5, 1.0),
    "link": (0.1, 0.7, 0.2, 1.0), "joint": (0.95, 0.8, 0.1, 1.0), "star": (0.9, 0.4, 0.1, 1.0),
    "distal": (0.6, 0.2, 0.8, 1.0), "tool": (0.9, 0.1, 0.1, 1.0), "commanded": (0.1, 0.8, 0.9, 0.6),
    "deflected": (0.9, 0.1, 0.9, 1.0),
}
"""RGBA (0..1) of each kind of part."""


@dataclass(frozen=True)
class ScenePart:
    """One drawable part of the device.

    Attributes:
        name: part id (``base_arcs``, ``tool_axis``, ...); the entity id in the scene.
        kind: ``line`` (one polyline per row group, see ``strips``), ``arrow`` (tail, head),
            ``points`` (one small sphere per point) or ``sphere`` (centre, diameter ``size``).
        points: (n, 3) m, base frame.
        colour: RGBA in [0, 1].
        size: m; line thickness, arrow shaft diameter, point or sphere diameter.
        strips: for ``line``, the start index of each polyline in ``points`` (None: one).
    """

    name: str
    kind: PartKind
    points: np.ndarray
    colour: tuple[float, float, float, float]
    size: float
    strips: tuple[int, ...] | None = None


def _polylines(name: str, lines: list[np.ndarray], colour: str, size: float) -> ScenePart:
    starts, n = [], 0
    for line in lines:
        starts.append(n)
        n += len(line)
    return ScenePart(name, "line", np.concatenate(lines), COLOURS[colour], size, tuple(starts))


def _arrow(name: str, tip: np.ndarray, colour: str, size: float) -> ScenePart:
    return ScenePart(name, "arrow", np.array([np.zeros(3), np.asarray(tip, dtype=float)]), COLOURS[colour], size)


def device_parts(design: SSTDesign, R: np.ndarray, q: np.ndarray, *, rrr: RRRMechanism | None = None,
                 R_commanded: np.ndarray | None = None, R_deflected: np.ndarray | None = None,
                 deflection_scale: float = 1.0, line_width: float = 0.01,
                 star_scale: float = 1.05) -> list[ScenePart]:
    """The parts of the device at orientation R (3, 3) and joint angles q (3,) rad.

    Args:
        design: the SST design (its ``radius`` in m also sizes the 3-RRR drawing).
        R: measured platform orientation (base <- tool).
        q: joint angles (SST: gamma_i; 3-RRR: theta_i), rad.
        rrr: draw this 3-RRR instead of the SST.
        R_commanded, R_deflected: optional commanded and loaded orientations (tool axes drawn).
        deflection_scale: draw the deflected axis at Exp(k delta_phi) R, delta_phi = Log(R_defl R^T):
            a real deflection (mrad) is invisible at k = 1.
        line_width: line thickness as a fraction of the radius.
        star_scale: radius of the star's sphere relative to the base sphere.
    """
    R = np.asarray(R, dtype=float)
    q = np.asarray(q, dtype=float)
    radius = float(design.radius)
    width = line_width * radius
    star_r = star_scale * radius
    parts = [ScenePart("sphere", "sphere", np.zeros((1, 3)), COLOURS["sphere"], 2.0 * radius)]
    if rrr is None:
        v = design.v
        parts.append(_polylines("base_arcs", [radius * great_arc(v[i], v[(i + 1) % 3]) for i in range(3)],
                                "base", width))
        parts.append(_polylines("actuator_axes", [np.array([np.zeros(3), 1.2 * radius * design.w[i]])
                                                  for i in range(3)], "axis", 0.5 * width))
        s, sliders = star_tips(design, R, q)
        parts.append(_polylines("actuator_links", [radius * great_arc(v[i], sliders[i]) for i in range(3)],
                                "link", 2.0 * width))
        parts.append(ScenePart("sliders", "points", radius * leg_points(design, q), COLOURS["joint"], 5.0 * width))
        parts.append(_polylines("star_arcs", [star_r * great_arc(s, sliders[i]) for i in range(3)], "star", width))
        tool = star_r * s
    else:
        u, w, v = rrr_axes(rrr, R, q)
        parts.append(_polylines("base_axes", [np.array([np.zeros(3), radius * u[i]]) for i in range(3)],
                                "base", width))
        parts.append(_polylines("proximal_links", [radius * great_arc(u[i], w[i]) for i in range(3)],
                                "link", 2.0 * width))
        parts.append(ScenePart("joints", "points", radius * w, COLOURS["joint"], 5.0 * width))
        parts.append(_polylines("distal_links", [radius * great_arc(w[i], v[i]) for i in range(3)],
                                "distal", 2.0 * width))
        parts.append(_polylines("platform", [radius * np.concatenate(
            [great_arc(v[i], v[(i + 1) % 3]) for i in range(3)])], "star", width))
        tool = star_r * R[:, 2]
    parts.append(_arrow("tool_axis", tool, "tool", 2.0 * width))
    if R_commanded is not None:
        parts.append(_arrow("commanded_tool_axis", star_r * np.asarray(R_commanded, dtype=float)[:, 2],
                            "commanded", 1.5 * width))
    if R_deflected is not None:
        phi = matrix_to_rotvec(np.asarray(R_deflected, dtype=float) @ R.T)
        shown = rotvec_to_matrix(deflection_scale * phi) @ R
        parts.append(_arrow("deflected_tool_axis", star_r * shown[:, 2], "deflected", 1.5 * width))
    return parts
