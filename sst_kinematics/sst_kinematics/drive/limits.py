"""The actuator limits: per-axis velocity, acceleration and jerk, the one definition the drive and the motion code read.

:data:`LIMIT_SPECS` are the ``limits.*`` parameters that ik_node (which plans under them) and motor_driver_node
(whose backend enforces them: the simulated servos move under them, the Dynamixel profile and the CANopen
profile objects are written from them) both declare; the params files set them once, under ``/**``, so the
two nodes read the same values. Their defaults, :data:`DEFAULT_MAX_VELOCITY` and
:data:`DEFAULT_MAX_ACCELERATION`, are the simulated servo's (:class:`~.servo_model.ServoParams`).
:data:`REMOVED_DRIVE_PARAMS` are the backend parameters they replace. Joint space, SI units: rad/s,
rad/s^2, rad/s^3 (no rclpy).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sst_msgs_py.param_spec import ParamSpec

DEFAULT_MAX_VELOCITY = 3.0
"""rad/s per actuator: the simulated servo's velocity limit and the planner's default."""
DEFAULT_MAX_ACCELERATION = 60.0
"""rad/s^2 per actuator."""
DEFAULT_MAX_JERK = 1200.0
"""rad/s^3 per actuator (velocity servoing's jerk limit): the acceleration limit reached in 50 ms."""


@dataclass(frozen=True)
class ActuatorLimits:
    """Per-actuator limits, each a tuple of three floats > 0: ``velocity`` rad/s, ``acceleration`` rad/s^2,
    ``jerk`` rad/s^3.

    Raises:
        ValueError: for a length other than 3, or a non-finite or non-positive entry.
    """

    velocity: tuple[float, float, float] = (DEFAULT_MAX_VELOCITY,) * 3
    acceleration: tuple[float, float, float] = (DEFAULT_MAX_ACCELERATION,) * 3
    jerk: tuple[float, float, float] = (DEFAULT_MAX_JERK,) * 3

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration", "jerk"):
            value = tuple(float(x) for x in getattr(self, name))
            if len(value) != 3 or not all(math.isfinite(x) and x > 0.0 for x in value):
                raise ValueError(f"actuator {name} limits must be 3 finite values > 0, got {value!r}")
            object.__setattr__(self, name, value)

    @classmethod
    def uniform(cls, velocity: float = DEFAULT_MAX_VELOCITY, acceleration: float = DEFAULT_MAX_ACCELERATION,
                jerk: float = DEFAULT_MAX_JERK) -> ActuatorLimits:
        """The same limits on the three actuators."""
        return cls((velocity,) * 3, (acceleration,) * 3, (jerk,) * 3)

    def scaled(self, factor: float) -> ActuatorLimits:
        """Velocity, acceleration and jerk limits times ``factor`` (> 0): a planning margin."""
        return ActuatorLimits(tuple(factor * x for x in self.velocity), tuple(factor * x for x in self.acceleration),
                              tuple(factor * x for x in self.jerk))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(velocity, acceleration, jerk) as (3,) arrays."""
        return np.array(self.velocity), np.array(self.acceleration), np.array(self.jerk)


LIMIT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("limits.max_velocity", [DEFAULT_MAX_VELOCITY] * 3, "per-actuator velocity limit, rad/s: the"
              " planner's and the drive's (set once, under /**)", lo=0.0, hi=1000.0, lo_open=True, length=3),
    ParamSpec("limits.max_acceleration", [DEFAULT_MAX_ACCELERATION] * 3, "per-actuator acceleration limit,"
              " rad/s^2: the planner's and the drive's", lo=0.0, hi=1e6, lo_open=True, length=3),
    ParamSpec("limits.max_jerk", [DEFAULT_MAX_JERK] * 3, "per-actuator jerk limit (stops, velocity servoing),"
              " rad/s^3", lo=0.0, hi=1e8, lo_open=True, length=3),
)
"""The ``limits.*`` parameters: declared by ik_node (it plans under them) and motor_driver_node (it drives under
them), the same list from this one home."""

REMOVED_DRIVE_PARAMS: dict[str, str] = {
    "servo.max_velocity": "limits.max_velocity",
    "servo.max_acceleration": "limits.max_acceleration",
    "dynamixel.profile_velocity": "limits.max_velocity",
    "dynamixel.profile_acceleration": "limits.max_acceleration",
    "canopen.max_velocity": "limits.max_velocity",
}
"""Backend parameters that duplicated a limit, and the ``limits.*`` parameter that replaces each; motor_driver_node
refuses to start with any of them set (a parameter that no longer does anything is not silently accepted)."""


def limits_from(values: Mapping[str, Any]) -> ActuatorLimits:
    """ActuatorLimits from the :data:`LIMIT_SPECS` parameter values."""
    def three(key: str) -> tuple[float, float, float]:
        v: Sequence[float] = values[f"limits.{key}"]
        return tuple(float(x) for x in v)  # type: ignore[return-value]
    return ActuatorLimits(three("max_velocity"), three("max_acceleration"), three("max_jerk"))
