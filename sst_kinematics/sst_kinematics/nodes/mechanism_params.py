"""Moved to :mod:`sst_kinematics.ros_params` (issue 13: no package imports another's ``nodes``); kept for
motor_driver_node until its import line follows. Delete once nothing imports it."""

from ..ros_params import (  # noqa: F401
    MECHANISM_SPEC,
    MECHANISMS,
    RRR_SPECS,
    MechanismParameters,
    UnsupportedMechanismError,
    require_sst,
    rrr_from_values,
)
