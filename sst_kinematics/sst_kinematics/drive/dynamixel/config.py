"""The ``dynamixel.*`` node parameters and the bus configuration they make (no rclpy).

:data:`DYNAMIXEL_PARAMS` are declared by ``motor_driver_node`` (through the backend registry);
:func:`config_from` turns their values into a validated :class:`DynamixelConfig` (ValueError with the
reason otherwise), :func:`check_dynamixel` is the registry's cross-parameter check. The servos' Profile
Velocity(112) and Profile Acceleration(108) are not parameters of their own: they are the node's per-actuator
``limits.max_velocity`` / ``limits.max_acceleration`` (the planner's limits, one definition).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sst_msgs_py.param_spec import ParamSpec

from ..limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_VELOCITY
from ..units import AxisUnits
from . import control_table as ct

SDK_BAUD_RATES = (9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000)
"""Rates both the servos (Baud Rate(8)) and ``dynamixel_sdk``'s PortHandler support, bit/s."""

DYNAMIXEL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("dynamixel.port", "/dev/ttyUSB0", "dynamixel: serial port of the U2D2 / USB-serial adapter"
              " (a udev link such as /dev/sst_dynamixel, or the emulator's /dev/pts/N)"),
    ParamSpec("dynamixel.baud_rate", 1_000_000, "dynamixel: bus rate, bit/s (the servos' Baud Rate(8))",
              lo=9600, hi=4_000_000, constraints="one of " + ", ".join(map(str, SDK_BAUD_RATES))),
    ParamSpec("dynamixel.ids", [1, 2, 3], "dynamixel: servo ID of each axis (distinct, 0..252)", lo=0, hi=252,
              length=3),
    ParamSpec("dynamixel.direction", [1, 1, 1], "dynamixel: +1 or -1 per axis: sign of joint angle per servo"
              " count", lo=-1, hi=1, length=3, constraints="each +1 or -1"),
    ParamSpec("dynamixel.gear_ratio", [1.0, 1.0, 1.0], "dynamixel: servo revolutions per joint revolution, per"
              " axis", lo=0.0, hi=1000.0, lo_open=True, length=3),
    ParamSpec("dynamixel.zero", [2048.0, 2048.0, 2048.0], "dynamixel: Present Position (pulses) at joint angle 0,"
              " per axis (the homing; calibration offsets stay in the mechanism)", lo=-1_048_575.0,
              hi=1_048_575.0, length=3),
    ParamSpec("dynamixel.operating_mode", "position", "dynamixel: Operating Mode(11) written at configure:"
              " position (one turn, firmware position limits apply) or extended_position (multi-turn; needed"
              " for a gear ratio above 1 or a continuous joint; no firmware limits)",
              choices=tuple(ct.OPERATING_MODES)),
    ParamSpec("dynamixel.write_position_limits", False, "dynamixel: at configure, write Min/Max Position"
              " Limit to the strokes where the firmware allows more (EEPROM, torque off); false: refuse"),
    ParamSpec("dynamixel.fast_sync_read", False, "dynamixel: read the cycle with Fast Sync Read (one status packet"
              " for the three servos: 56 bytes instead of 69; needs servo firmware that has it, X-series v45+)"),
    ParamSpec("dynamixel.max_failed_cycles", 3, "dynamixel: consecutive failed bus cycles (timeout, CRC) before"
              " the drive faults", lo=1, hi=1000),
    ParamSpec("dynamixel.latency_timer_ms", 16.0, "dynamixel: the adapter's USB latency timer, ms (FTDI"
              " default 16; set 1 with the udev rule): the SDK waits 2 x this + 2 ms + bytes for a reply",
              lo=0.0, hi=100.0),
    ParamSpec("dynamixel.torque_per_amp", 0.0, "dynamixel: N m per A at the servo horn for effort (0: the"
              " model's stall torque / stall current at 12 V)", lo=0.0, hi=100.0),
)
"""The Dynamixel backend's node parameters; read at configure."""


@dataclass(frozen=True)
class DynamixelConfig:
    """A validated bus configuration (see :data:`DYNAMIXEL_PARAMS` for units)."""

    port: str
    baud_rate: int
    ids: tuple[int, int, int]
    units: tuple[AxisUnits, AxisUnits, AxisUnits]
    operating_mode: int
    profile_velocity: tuple[float, float, float]
    """joint rad/s per axis: ``limits.max_velocity``."""
    profile_acceleration: tuple[float, float, float]
    """joint rad/s^2 per axis: ``limits.max_acceleration``."""
    write_position_limits: bool
    fast_sync_read: bool
    max_failed_cycles: int
    latency_timer_ms: float
    torque_per_amp: float
    release_on_deactivate: bool


def config_from(values: Mapping[str, Any]) -> DynamixelConfig:
    """The configuration of ``values`` (every ``dynamixel.*`` name, ``torque_on_deactivate`` and the
    ``limits.max_velocity`` / ``limits.max_acceleration`` the profiles are written from; their defaults if absent).

    Raises:
        ValueError: the reason the values make no bus.
    """
    ids = tuple(int(i) for i in values["dynamixel.ids"])
    if len(set(ids)) != len(ids):
        raise ValueError(f"dynamixel.ids must be distinct, got {list(ids)}")
    baud = int(values["dynamixel.baud_rate"])
    if baud not in SDK_BAUD_RATES:
        raise ValueError(f"dynamixel.baud_rate must be one of {', '.join(map(str, SDK_BAUD_RATES))}, got {baud}")
    direction = [int(d) for d in values["dynamixel.direction"]]
    if any(d not in (1, -1) for d in direction):
        raise ValueError(f"dynamixel.direction must be +1 or -1 per axis, got {direction}")
    units = tuple(AxisUnits(ct.COUNTS_PER_REV, float(g), d, float(z)) for g, d, z in zip(
        values["dynamixel.gear_ratio"], direction, values["dynamixel.zero"]))
    if len(ids) != 3 or len(units) != 3:
        raise ValueError("dynamixel.ids, direction, gear_ratio and zero need 3 values each")
    return DynamixelConfig(
        port=str(values["dynamixel.port"]), baud_rate=baud, ids=ids, units=units,
        operating_mode=ct.OPERATING_MODES[values["dynamixel.operating_mode"]],
        profile_velocity=tuple(float(v) for v in values.get("limits.max_velocity", [DEFAULT_MAX_VELOCITY] * 3)),
        profile_acceleration=tuple(float(a) for a in values.get("limits.max_acceleration",
                                                                [DEFAULT_MAX_ACCELERATION] * 3)),
        write_position_limits=bool(values["dynamixel.write_position_limits"]),
        fast_sync_read=bool(values["dynamixel.fast_sync_read"]),
        max_failed_cycles=int(values["dynamixel.max_failed_cycles"]),
        latency_timer_ms=float(values["dynamixel.latency_timer_ms"]),
        torque_per_amp=float(values["dynamixel.torque_per_amp"]),
        release_on_deactivate=values.get("torque_on_deactivate", "hold") == "release")


def check_dynamixel(values: Mapping[str, Any]) -> str | None:
    """The registry's cross-parameter check: the reason ``values`` make no bus, or None."""
    try:
        config_from(values)
    except ValueError as exc:
        return str(exc)
    return None


def defaults() -> dict[str, Any]:
    """Every ``dynamixel.*`` parameter at its default (a library user's starting point)."""
    return {s.name: s.default for s in DYNAMIXEL_PARAMS}


__all__ = ["DYNAMIXEL_PARAMS", "DynamixelConfig", "SDK_BAUD_RATES", "check_dynamixel", "config_from", "defaults"]
