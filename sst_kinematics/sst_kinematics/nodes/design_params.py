"""Moved to :mod:`sst_kinematics.ros_params` (issue 13: no package imports another's ``nodes``); kept for
motor_driver_node until its import line follows. Delete once nothing imports it."""

from ..ros_params import DESIGN_SPECS, DesignParameters, design_from_values, design_to_values  # noqa: F401
