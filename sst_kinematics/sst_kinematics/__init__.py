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
