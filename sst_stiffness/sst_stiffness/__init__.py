"""Castigliano compliance model of the SST manipulator (plain numpy/scipy, no rclpy).

Enferadi & Akbarzadeh, "Accuracy and stiffness analysis of a 3-RRP spherical parallel
manipulator", section 6: force analysis (Eqs. 24-34), compliance C = C_s + C_l + C_m
(Eqs. 35-86), KSI and GSI (Eqs. 87-88); plus deflection compensation. See docs/stiffness.md.
"""

from .compensation import CompensationResult, compensate
from .compliance import ComplianceParts, compliance, compliance_parts, deflection, stiffness
from .errors import SingularConfigurationError
from .forces import ForceMatrices, force_matrices, motor_torques, reaction_forces, wrench_to_torque
from .indices import GSIResult, gsi, ksi, ksi_slice
from .integrals import sin2_integral, sin4_half_integral
from .kernel import ComplianceModel
from .material import Material, Section

__all__ = [
    "CompensationResult",
    "ComplianceModel",
    "ComplianceParts",
    "GSIResult",
    "ForceMatrices",
    "Material",
    "Section",
    "SingularConfigurationError",
    "compensate",
    "compliance",
    "compliance_parts",
    "deflection",
    "force_matrices",
    "gsi",
    "ksi",
    "ksi_slice",
    "motor_torques",
    "reaction_forces",
    "sin2_integral",
    "sin4_half_integral",
    "stiffness",
    "wrench_to_torque",
]
