"""Compliance C = C_s + C_l + C_m of the SST manipulator by Castigliano's theorem (Eqs. 35-86).

With the force analysis F_t = A M_e, F_r = B M_e (rows a_i, b_i; see :mod:`.forces`) every
section force is linear in M_e, so U = 1/2 M_e^T C M_e and delta phi = dU/dM_e = C M_e (Eq. 37):

* MSS branch i (arc of radius r from R_i, lambda = 0, to E, lambda = beta_i; Eqs. 40-46):
  in-plane bending M_i = r F_ri sin(l), out-of-plane bending N_i = r F_ti sin(l), torsion
  T_i = r F_ti (1 - cos l) = 2 r F_ti sin^2(l/2). Integrating (corrected closed forms, see
  :mod:`.integrals`):

      C_s = sum_i r^3/(E I_s) S2(beta_i) (b_i b_i^T + a_i a_i^T) + 4 r^3/(G J_s) S4(beta_i) a_i a_i^T

* motor link i (straight, length L, tip load at R_i; Eqs. 63-77): axial P = F_ri, bending
  M = q F_ti, so  C_l = sum_i L/(E A_l) b_i b_i^T + L^3/(3 E I_l) a_i a_i^T.
* motor i (Eqs. 78-86): tau_i = r c_i F_ti, U_m = tau_i^2/(2 k_i), c_i^2 = 1 - (w_i . t_i)^2, so
  C_m = sum_i r^2 c_i^2 / k_i a_i a_i^T.

Hence C = A^T diag(k_a) A + B^T diag(k_b) B with per-leg coefficients k_a, k_b (m^2/(N m)... see
:func:`leg_coefficients`). Shear and axial strain of the arcs are neglected (assumption 6 and Eq. 46).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sst_kinematics import SSTDesign, inverse_kinematics

from .forces import ForceMatrices, _force_matrices, _torque_array
from .integrals import sin2_integral, sin4_half_integral
from .material import Material


@dataclass(frozen=True)
class ComplianceParts:
    """The three compliance terms, each (..., 3, 3) in rad/(N m), and their sum ``total``."""

    star: np.ndarray
    links: np.ndarray
    motors: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.star + self.links + self.motors


def _check_material(material: Material) -> None:
    if not isinstance(material, Material):
        raise ValueError(f"material must be a sst_stiffness.Material, got {type(material).__name__}")


def _gram(M: np.ndarray, k: np.ndarray) -> np.ndarray:
    """sum_i k_i m_i m_i^T for rows m_i of M (..., 3, 3), k (..., 3)."""
    return np.einsum("...ki,...k,...kj->...ij", M, k, M)


def _parts(design: SSTDesign, fm: ForceMatrices, material: Material) -> ComplianceParts:
    r = design.radius
    E, G = material.youngs_modulus, material.shear_modulus
    bs, ls = material.branch_section, material.link_section
    L = r if material.link_length is None else material.link_length
    beta = fm.ik.beta
    s2 = sin2_integral(beta)
    s4 = sin4_half_integral(beta)
    bend = r**3 / (E * bs.inertia) * s2
    star = _gram(fm.A, bend + 4.0 * r**3 / (G * bs.polar) * s4) + _gram(fm.B, bend)
    ones = np.ones_like(beta)
    links = _gram(fm.A, ones * (L**3 / (3.0 * E * ls.inertia))) + _gram(fm.B, ones * (L / (E * ls.area)))
    km = material.motor_stiffness_array
    motors = _gram(fm.A, r * r * fm.c * fm.c / km)
    return ComplianceParts(star=star, links=links, motors=motors)


def compliance_parts(design: SSTDesign, R: ArrayLike, material: Material) -> ComplianceParts:
    """C_s, C_l, C_m (Eqs. 62, 77, 86) at orientations R (..., 3, 3); each (..., 3, 3) rad/(N m).

    Raises:
        ValueError: bad R or material; SingularConfigurationError at singular poses.
    """
    _check_material(material)
    ik = inverse_kinematics(design, R)
    return _parts(design, _force_matrices(design, ik), material)


def compliance(design: SSTDesign, R: ArrayLike, material: Material) -> np.ndarray:
    """Compliance matrix C = C_s + C_l + C_m (Eq. 37), shape (..., 3, 3), rad/(N m).

    delta phi = C M_e maps an external torque on the MSS (base frame, N m) to the small rotation
    vector of the MSS (base frame, rad).

    Args:
        design: the SST design (radius r in m).
        R: (..., 3, 3) platform orientations (base <- moving frame).
        material: member sections and elastic data.

    Raises:
        ValueError: bad R or material; SingularConfigurationError (a ValueError) at singular poses.

    Example:
        >>> from sst_kinematics import SSTDesign, rotation_zyz
        >>> C = compliance(SSTDesign.isotropic(), rotation_zyz(0.785, 0.955, 0.0), Material.steel_paper())
        >>> C.shape
        (3, 3)
    """
    return compliance_parts(design, R, material).total


def stiffness(design: SSTDesign, R: ArrayLike, material: Material) -> np.ndarray:
    """Stiffness matrix K = C^-1 (Eq. 39), shape (..., 3, 3), N m/rad."""
    return np.linalg.inv(compliance(design, R, material))


def deflection(design: SSTDesign, R: ArrayLike, torque: ArrayLike, material: Material) -> np.ndarray:
    """Rotational deflection delta phi = C M_e (Eq. 37), shape (..., 3), rad, base frame.

    The loaded orientation is Exp(delta phi) R (small-deflection, linear model).

    Args:
        torque: (..., 3) external torque M_e on the MSS in N m, base frame; broadcast with R.

    Raises:
        ValueError: NaN/Inf torque, bad R or material; SingularConfigurationError at singular poses.
    """
    M = _torque_array(torque)
    C = compliance(design, R, material)
    return np.einsum("...ij,...j->...i", C, M)
