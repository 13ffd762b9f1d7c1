"""Exceptions of the stiffness library."""

from __future__ import annotations


class SingularConfigurationError(ValueError):
    """The force analysis (Eqs. 28-33) is singular at this orientation.

    Raised where [r1 r2 r3] or [r1 x t1, r2 x t2, r3 x t3] is (numerically) singular, e.g. with
    the tool point E at a vertex of the base triangle: the reaction forces and the compliance
    are unbounded there. Move the orientation inside the workspace.
    """
