"""Geometry of the devices for drawing them (pure numpy): great-circle arcs of the SST's base and
star, or the 3-RRR's joint axes and links, as :class:`Stroke` lists (re-exported by
:mod:`.mechanism`, whose ``drawing`` returns them).

Points are unit vectors (base frame); scale by the sphere radius to get metres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .array_ns import NUMPY
from .design import SSTDesign
from .inverse_kinematics import branch_normals
from .legs import leg_constants, slider_directions
from .rrr_design import RRRDesign


class Stroke(NamedTuple):
    """One drawn element of the device: namespace, index, ``line``, ``arrow`` or ``points`` (one dot per
    point), colour name, points (n, 3) in units of the sphere radius (base frame), line width (or dot
    diameter) in units of the drawing's width."""

    ns: str
    index: int
    kind: str
    colour: str
    points: np.ndarray
    width: float = 1.0


def great_arc(a: np.ndarray, b: np.ndarray, n: int = 24) -> np.ndarray:
    """(n, 3) points on the shorter great-circle arc from unit vector a to unit vector b (slerp)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ang = float(np.arccos(np.clip(a @ b, -1.0, 1.0)))
    s = np.linspace(0.0, 1.0, n)
    if ang < 1e-9:
        return np.repeat(a[None, :], n, axis=0)
    return (np.sin((1 - s) * ang)[:, None] * a + np.sin(s * ang)[:, None] * b) / np.sin(ang)


def leg_points(design: SSTDesign, gamma: np.ndarray) -> np.ndarray:
    """(3, 3) unit vectors O R_i of the actuator sliders, r_i (Eq. 12, :func:`.legs.slider_directions`)."""
    return np.array(slider_directions(leg_constants(design), NUMPY, tuple(float(g) for g in gamma)))


def star_tips(design: SSTDesign, R: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E (3,), R_i (3, 3)): the star centre s = R e_z (Eq. 5) and the branch ends on the sliders.

    The star's branch i lies in the plane O E R_i with normal t_i; its end is the slider
    point r_i when the pose and gamma agree (r_i . t_i = 0, Eq. 13).
    """
    s, _ = branch_normals(design, np.asarray(R, dtype=float))
    return s, leg_points(design, gamma)


def rrr_axes(design: RRRDesign, R: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, w, v), each (3, 3) unit rows: the 3-RRR's base, intermediate and platform joint axes.

    u_i on the base cone, w_i(theta_i) at alpha1 from u_i (the proximal link spans the arc
    u_i w_i), v_i = R v0_i at alpha2 from w_i when the pose and theta agree (distal link w_i v_i).
    """
    from .rrr_kinematics import intermediate_axes, platform_axes

    return (np.array(design.u), intermediate_axes(design, np.asarray(theta, dtype=float)),
            platform_axes(design, np.asarray(R, dtype=float)))


def sst_strokes(design: SSTDesign, R: np.ndarray, gamma: np.ndarray, star_scale: float,
                joint_marks: bool = False) -> list[Stroke]:
    """The SST: base arcs P_i P_i+1, star arcs E R_i (on a sphere ``star_scale`` larger), actuator links
    P_i R_i (the travelled stroke gamma_i) and the tool axis O E; with ``joint_marks``, also the actuator
    axes O -> 1.2 w_i (Eq. 2; each slider turns about w_i) and the sliders R_i (Eq. 12) as dots."""
    v = design.v
    s, r = star_tips(design, R, gamma)
    out = [Stroke("base_arcs", i, "line", "base", great_arc(v[i], v[(i + 1) % 3])) for i in range(3)]
    out += [Stroke("star_arcs", i, "line", "star", star_scale * great_arc(s, r[i])) for i in range(3)]
    out += [Stroke("actuator_links", i, "line", "link", great_arc(v[i], r[i]), 2.0) for i in range(3)]
    out.append(Stroke("tool_axis", 0, "arrow", "tool", np.array([np.zeros(3), star_scale * s])))
    if joint_marks:
        out += [Stroke("actuator_axes", i, "line", "axis", np.array([np.zeros(3), 1.2 * design.w[i]]), 0.5)
                for i in range(3)]
        out.append(Stroke("sliders", 0, "points", "joint", r, 5.0))
    return out


def rrr_strokes(design: RRRDesign, R: np.ndarray, theta: np.ndarray, star_scale: float,
                joint_marks: bool = False) -> list[Stroke]:
    """The 3-RRR: base axes (O -> u_i), proximal (u_i w_i) and distal (w_i v_i) links, the platform
    (arcs v_1 v_2 v_3) and its axis O -> R e_z (scaled by ``star_scale``); with ``joint_marks``, also the
    intermediate joints w_i as dots."""
    u, w, v = rrr_axes(design, R, theta)
    origin = np.zeros(3)
    out = [Stroke("base_axes", i, "line", "base", np.array([origin, u[i]])) for i in range(3)]
    out += [Stroke("proximal_links", i, "line", "link", great_arc(u[i], w[i]), 2.0) for i in range(3)]
    out += [Stroke("distal_links", i, "line", "distal", great_arc(w[i], v[i]), 2.0) for i in range(3)]
    out.append(Stroke("platform", 0, "line", "star",
                      np.concatenate([great_arc(v[i], v[(i + 1) % 3]) for i in range(3)])))
    out.append(Stroke("tool_axis", 0, "arrow", "tool", np.array([origin, star_scale * np.asarray(R, float)[:, 2]])))
    if joint_marks:
        out.append(Stroke("joints", 0, "points", "joint", w, 5.0))
    return out
