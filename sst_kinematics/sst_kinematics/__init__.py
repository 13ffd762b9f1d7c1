"""Kinematics of the spherical star triangle (3-RRP) spherical parallel manipulator.

Plain numpy/scipy modules (no rclpy): the design, rotation conventions,
closed-form inverse kinematics, and (in sibling modules) forward kinematics,
Jacobians, workspace and conditioning indices. See docs/kinematics.md.
"""

from .design import SSTDesign
from .inverse_kinematics import IKSolution, inverse_kinematics, stroke_violation
from .rotations import (
    as_rotation_matrix,
    matrix_to_quaternion,
    matrix_to_rotvec,
    quaternion_to_matrix,
    rotation_zyz,
    rotvec_to_matrix,
    zyz_from_matrix,
)

__all__ = [
    "IKSolution",
    "SSTDesign",
    "as_rotation_matrix",
    "inverse_kinematics",
    "matrix_to_quaternion",
    "matrix_to_rotvec",
    "quaternion_to_matrix",
    "rotation_zyz",
    "rotvec_to_matrix",
    "stroke_violation",
    "zyz_from_matrix",
]

# --- 3-RRR spherical parallel manipulator and the common mechanism interface (docs/rrr.md) ---
from .mechanism import Mechanism, RRRMechanism, SSTMechanism, make_mechanism
from .rrr_design import RRRDesign
from .rrr_indices import EulerGrid, GlobalIndices, global_indices, local_indices
from .rrr_kinematics import forward_kinematics as rrr_forward_kinematics
from .rrr_kinematics import inverse_jacobian as rrr_inverse_jacobian
from .rrr_kinematics import inverse_kinematics as rrr_inverse_kinematics
from .rrr_kinematics import jacobian as rrr_jacobian
from .rrr_kinematics import stiffness_matrix as rrr_stiffness_matrix

__all__ += [
    "EulerGrid", "GlobalIndices", "Mechanism", "RRRDesign", "RRRMechanism", "SSTMechanism", "global_indices",
    "local_indices", "make_mechanism", "rrr_forward_kinematics", "rrr_inverse_jacobian", "rrr_inverse_kinematics",
    "rrr_jacobian", "rrr_stiffness_matrix",
]
