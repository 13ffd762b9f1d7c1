"""The ``material.*`` node parameters, validated whole into a :class:`~sst_stiffness.Material`.

``material.youngs_modulus`` (E, Pa), ``material.poisson_ratio`` (nu),
``material.branch_diameter`` and ``material.link_diameter`` (solid circular
sections, m), ``material.motor_stiffness`` (3 doubles k_m, N m/rad, one per
actuator) and ``material.link_length`` (m; 0 = the sphere radius, the paper's
choice). Defaults are section 7.1 of Enferadi & Akbarzadeh, "Accuracy and stiffness
analysis of a 3-RRP spherical parallel manipulator". A set that would not make a
valid Material is refused with the library's own ValueError message and the old
values are kept.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rclpy.node import Node
from sst_msgs_py.node import BuiltParameters, ParamSpec

from ..material import Material, Section

_PAPER = Material.steel_paper()

SST_ONLY = ("the compliance model (Enferadi & Akbarzadeh) is the SST's (3-RRP); there is none for the"
            " 3-RRR here")
"""Why the stiffness and compensator nodes refuse ``mechanism: rrr`` (they declare ``mechanism`` only to say so)."""

MATERIAL_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("material.youngs_modulus", float(_PAPER.youngs_modulus),
              "Young's modulus E of the star branches and motor links in Pa", lo=0.0, hi=1e13, lo_open=True),
    ParamSpec("material.poisson_ratio", float(_PAPER.poisson_ratio), "Poisson ratio nu (G = E / (2 (1 + nu)))",
              lo=-1.0, hi=0.5, lo_open=True, hi_open=True),
    ParamSpec("material.branch_diameter", float(_PAPER.branch_section.diameter),
              "diameter of the solid circular section of the moving-star branches in m", lo=0.0, hi=10.0,
              lo_open=True),
    ParamSpec("material.link_diameter", float(_PAPER.link_section.diameter),
              "diameter of the solid circular section of the motor links in m", lo=0.0, hi=10.0, lo_open=True),
    ParamSpec("material.motor_stiffness", [float(k) for k in _PAPER.motor_stiffness_array],
              "torsional stiffness k_m of motors 1..3 in N m/rad (3 doubles)", length=3, lo=0.0, hi=1e15,
              lo_open=True),
    ParamSpec("material.link_length", 0.0, "length of each motor link in m; 0 = the sphere radius",
              lo=0.0, hi=100.0),
)
"""Parameter specs of the material; defaults are the paper's steel data (section 7.1)."""


def material_from_values(values: Mapping[str, Any]) -> Material:
    """Material from ``material.*`` values (name -> value). Raises ValueError with the reason."""
    link_length = float(values["material.link_length"])
    return Material(youngs_modulus=float(values["material.youngs_modulus"]),
                    poisson_ratio=float(values["material.poisson_ratio"]),
                    branch_section=Section(float(values["material.branch_diameter"])),
                    link_section=Section(float(values["material.link_diameter"])),
                    motor_stiffness=tuple(float(k) for k in values["material.motor_stiffness"]),
                    link_length=link_length if link_length > 0.0 else None)


class MaterialParameters(BuiltParameters[Material]):
    """Declares the ``material.*`` parameters on ``node``; ``.material`` is the current Material.

    ``on_change(material)`` runs after an accepted change; values that make no material are rejected
    (``invalid material: ...``).
    """

    def __init__(self, node: Node, on_change: Callable[[Material], None] | None = None) -> None:
        super().__init__(node, MATERIAL_SPECS, material_from_values, "material", on_change)

    @property
    def material(self) -> Material:
        return self.value
