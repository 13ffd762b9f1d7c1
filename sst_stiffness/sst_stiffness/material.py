"""Member sections and material data of the SST compliance model, SI units.

Section 7.1 of Enferadi & Akbarzadeh, "Accuracy and stiffness analysis of a
3-RRP spherical parallel manipulator": steel members (E = 207 GPa, nu = 0.27)
of circular section d = 0.02 m, motor torsional stiffness 2e6 N m/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike


def _positive(name: str, value: float, unit: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite value in {unit}, got {value!r}")
    return value


@dataclass(frozen=True)
class Section:
    """Solid circular cross-section of a member.

    Attributes:
        diameter: d in m (> 0).
        area: A = pi d^2 / 4 in m^2.
        inertia: centroidal second moment I = pi d^4 / 64 in m^4 (same about every
            bending axis).
        polar: polar moment J = pi d^4 / 32 = 2 I in m^4 (torsion constant of a
            solid circle).

    Raises:
        ValueError: for a non-positive or non-finite diameter.
    """

    diameter: float
    area: float = field(init=False)
    inertia: float = field(init=False)
    polar: float = field(init=False)

    def __post_init__(self) -> None:
        d = _positive("section diameter", self.diameter, "m")
        object.__setattr__(self, "diameter", d)
        object.__setattr__(self, "area", math.pi * d * d / 4.0)
        object.__setattr__(self, "inertia", math.pi * d**4 / 64.0)
        object.__setattr__(self, "polar", math.pi * d**4 / 32.0)


@dataclass(frozen=True)
class Material:
    """Elastic data of the moving star (MSS), the motor links and the motors.

    Attributes:
        youngs_modulus: E in Pa (> 0), for the star branches and the links.
        poisson_ratio: nu, in (-1, 0.5); the shear modulus is G = E / (2 (1 + nu)).
        branch_section: :class:`Section` of the three MSS branches (arcs E R_i).
        link_section: :class:`Section` of the three motor links.
        motor_stiffness: k_m in N m/rad, a scalar or 3 values (one per actuator), each
            > 0; ``math.inf`` makes the motors rigid (C_m = 0).
        link_length: length of each motor link in m; ``None`` means the design's
            sphere radius r (the paper's 0 <= q <= r, Eq. 63).

    Raises:
        ValueError: for a non-physical value, with the reason.
    """

    youngs_modulus: float
    poisson_ratio: float
    branch_section: Section
    link_section: Section
    motor_stiffness: ArrayLike = 2.0e6
    link_length: float | None = None
    motor_stiffness_array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        E = _positive("Young's modulus E", self.youngs_modulus, "Pa")
        try:
            nu = float(self.poisson_ratio)
        except (TypeError, ValueError):
            raise ValueError(f"Poisson ratio must be a number, got {self.poisson_ratio!r}") from None
        if not math.isfinite(nu) or not -1.0 < nu < 0.5:
            raise ValueError(f"Poisson ratio must lie in (-1, 0.5), got {self.poisson_ratio!r}")
        for name in ("branch_section", "link_section"):
            if not isinstance(getattr(self, name), Section):
                raise ValueError(f"{name} must be a Section, got {type(getattr(self, name)).__name__}")
        try:
            km = np.array(self.motor_stiffness, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"motor stiffness must be 1 or 3 values in N m/rad, got {self.motor_stiffness!r}") from None
        if km.size == 1:
            km = np.repeat(km, 3)
        if km.shape != (3,) or np.any(np.isnan(km)) or np.any(km <= 0.0):
            raise ValueError(f"motor stiffness must be 1 or 3 positive values in N m/rad (inf = rigid), "
                             f"got {self.motor_stiffness!r}")
        km.setflags(write=False)
        if self.link_length is not None:
            object.__setattr__(self, "link_length", _positive("link length", self.link_length, "m"))
        object.__setattr__(self, "youngs_modulus", E)
        object.__setattr__(self, "poisson_ratio", nu)
        object.__setattr__(self, "motor_stiffness_array", km)
        if np.ndim(self.motor_stiffness) != 0:
            object.__setattr__(self, "motor_stiffness", tuple(float(k) for k in km))
        else:
            object.__setattr__(self, "motor_stiffness", float(km[0]))

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) in Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @classmethod
    def steel_paper(cls) -> Material:
        """Section 7.1's data: E = 207 GPa, nu = 0.27, d = 0.02 m for both members, k_m = 2e6 N m/rad."""
        sec = Section(0.02)
        return cls(youngs_modulus=207e9, poisson_ratio=0.27, branch_section=sec, link_section=sec,
                   motor_stiffness=2.0e6)

    def replace(self, **changes) -> Material:
        """A copy with some fields changed (validated again)."""
        values = {"youngs_modulus": self.youngs_modulus, "poisson_ratio": self.poisson_ratio,
                  "branch_section": self.branch_section, "link_section": self.link_section,
                  "motor_stiffness": self.motor_stiffness, "link_length": self.link_length}
        values.update(changes)
        return Material(**values)
