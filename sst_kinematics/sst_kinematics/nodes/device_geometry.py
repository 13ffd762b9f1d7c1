"""Geometry of the device for drawing it (pure numpy): great-circle arcs of the base and the star
(SST), or the joint axes of the 3-RRR.

Points are unit vectors (base frame); scale by the sphere radius to get metres.
"""

from __future__ import annotations

import numpy as np

from ..design import SSTDesign
from ..inverse_kinematics import branch_normals
from ..mechanism import RRRMechanism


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
    """(3, 3) unit vectors O R_i of the actuator sliders: r_i = cos(gamma_i) v_i + sin(gamma_i) u_i (Eq. 12)."""
    gamma = np.asarray(gamma, dtype=float)
    return np.cos(gamma)[:, None] * design.v + np.sin(gamma)[:, None] * design.u


def star_tips(design: SSTDesign, R: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E (3,), R_i (3, 3)): the star centre s = R e_z (Eq. 5) and the branch ends on the sliders.

    The star's branch i lies in the plane O E R_i with normal t_i; its end is the slider
    point r_i when the pose and gamma agree (r_i . t_i = 0, Eq. 13).
    """
    s, _ = branch_normals(design, np.asarray(R, dtype=float))
    return s, leg_points(design, gamma)


def rrr_axes(mech: RRRMechanism, R: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, w, v), each (3, 3) unit rows: the 3-RRR's base, intermediate and platform joint axes.

    u_i on the base cone, w_i(theta_i) at alpha1 from u_i (the proximal link spans the arc
    u_i w_i), v_i = R v0_i at alpha2 from w_i when the pose and theta agree (distal link w_i v_i).
    """
    from ..rrr_kinematics import intermediate_axes, platform_axes

    d = mech.design
    return (np.array(d.u), intermediate_axes(d, np.asarray(theta, dtype=float)),
            platform_axes(d, np.asarray(R, dtype=float)))
