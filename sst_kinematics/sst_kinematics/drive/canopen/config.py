"""The ``canopen.*`` node parameters of the CANopen backend and the :class:`CanopenConfig` built from them.

The drives' velocity limits (max profile velocity 0x607F, profile velocity 0x6081) and profile acceleration
(0x6083, and deceleration 0x6084 where the drive has it) are not parameters of their own: they are the node's
per-actuator ``limits.max_velocity`` / ``limits.max_acceleration`` (the planner's limits, one definition).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sst_msgs_py.param_spec import ParamSpec

from ..limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_VELOCITY
from ..units import AxisUnits
from .eds import DEFAULT_EDS

MODES = {"csp": 8, "profile_position": 1}
"""``canopen.mode`` -> modes of operation 0x6060 (cyclic synchronous position, profile position)."""

CANOPEN_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("canopen.interface", "socketcan", "canopen: python-can interface (socketcan, pcan, kvaser, slcan, ...;"
              " virtual for the emulated drives in one process, socketcand for sst_canopen_emulator)"),
    ParamSpec("canopen.channel", "can0", "canopen: python-can channel (can0; the virtual or socketcand channel)"),
    ParamSpec("canopen.bitrate", 1000000, "canopen: bit rate in bit/s (interfaces that set it; SocketCAN takes"
              " it from 'ip link')", lo=10000, hi=1000000),
    ParamSpec("canopen.host", "127.0.0.1", "canopen: socketcand server host (interface socketcand)"),
    ParamSpec("canopen.port", 29536, "canopen: socketcand server TCP port (interface socketcand)", lo=1, hi=65535),
    ParamSpec("canopen.node_ids", [1, 2, 3], "canopen: CANopen node id of each axis' drive", length=3, lo=1, hi=127),
    ParamSpec("canopen.eds", "", "canopen: EDS/DCF file of the drives ('' = the project's CiA 402 EDS)"),
    ParamSpec("canopen.mode", "csp", "canopen: mode of operation, cyclic synchronous position or profile position",
              choices=tuple(MODES)),
    ParamSpec("canopen.sync_period", 0.0, "canopen: SYNC period in s; 0: one SYNC per drive cycle, right after"
              " the targets; > 0: the library's SYNC producer at this period, targets latched at the next SYNC",
              lo=0.0, hi=1.0),
    ParamSpec("canopen.heartbeat_period", 0.1, "canopen: producer heartbeat time written to each drive (0x1017), s",
              lo=0.001, hi=10.0),
    ParamSpec("canopen.heartbeat_timeout", 0.5, "canopen: a drive whose heartbeat is older than this, s, has"
              " dropped out (fault heartbeat_lost)", lo=0.002, hi=60.0),
    ParamSpec("canopen.transition_timeout", 0.5, "canopen: s each CiA 402 state transition may take", lo=0.01,
              hi=30.0),
    ParamSpec("canopen.sdo_timeout", 0.3, "canopen: SDO response timeout, s", lo=0.01, hi=10.0),
    ParamSpec("canopen.max_missed_cycles", 50, "canopen: consecutive cycles without a drive's TPDO before the fault"
              " pdo_timeout", lo=1, hi=100000),
    ParamSpec("canopen.velocity_every", 1, "canopen: TPDO2 (velocity, torque, mode display) every n-th SYNC"
              " (its transmission type); 2 halves its bus load (docs/hardware.md, the bus bound)", lo=1, hi=240),
    ParamSpec("canopen.counts_per_rev", [4096.0, 4096.0, 4096.0], "canopen: encoder increments per motor"
              " revolution, per axis", length=3, lo=1.0, hi=2.0**31),
    ParamSpec("canopen.gear_ratio", [1.0, 1.0, 1.0], "canopen: motor revolutions per joint revolution, per axis",
              length=3, lo=1e-6, hi=1e6),
    ParamSpec("canopen.direction", [1, 1, 1], "canopen: +1 or -1 per axis (counts increase with the joint angle or"
              " against it)", length=3, lo=-1, hi=1),
    ParamSpec("canopen.zero", [0.0, 0.0, 0.0], "canopen: raw increments at joint angle 0, per axis", length=3,
              lo=-2.0**31, hi=2.0**31),
)


@dataclass(frozen=True)
class CanopenConfig:
    """The backend's settings (see :data:`CANOPEN_PARAMS` for each one's meaning and unit)."""

    interface: str = "virtual"
    channel: str = "sst-canopen"
    bitrate: int = 1000000
    host: str = "127.0.0.1"
    port: int = 29536
    node_ids: tuple[int, int, int] = (1, 2, 3)
    eds: str = DEFAULT_EDS
    mode: str = "csp"
    sync_period: float = 0.0
    heartbeat_period: float = 0.1
    heartbeat_timeout: float = 0.5
    transition_timeout: float = 0.5
    sdo_timeout: float = 0.3
    max_missed_cycles: int = 50
    velocity_every: int = 1
    max_velocity: tuple[float, float, float] = (DEFAULT_MAX_VELOCITY,) * 3
    max_acceleration: tuple[float, float, float] = (DEFAULT_MAX_ACCELERATION,) * 3
    units: tuple[AxisUnits, AxisUnits, AxisUnits] = (AxisUnits(4096.0),) * 3
    torque_on_deactivate: str = "hold"

    def __post_init__(self) -> None:
        if len(set(self.node_ids)) != 3:
            raise ValueError(f"canopen.node_ids must be three different node ids, got {list(self.node_ids)}")
        if self.mode not in MODES:
            raise ValueError(f"canopen.mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.heartbeat_timeout <= self.heartbeat_period:
            raise ValueError(f"canopen.heartbeat_timeout ({self.heartbeat_timeout:g} s) must exceed"
                             f" canopen.heartbeat_period ({self.heartbeat_period:g} s)")
        for name, value in (("limits.max_velocity", self.max_velocity), ("limits.max_acceleration",
                                                                            self.max_acceleration)):
            if len(value) != 3 or not all(math.isfinite(v) and v > 0 for v in value):
                raise ValueError(f"{name} must be 3 values > 0, got {list(value)}")

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> CanopenConfig:
        """The config from the node's ``canopen.*`` values (and ``torque_on_deactivate``, ``limits.max_velocity``,
        ``limits.max_acceleration``: their defaults if absent). Raises ValueError."""
        units = tuple(AxisUnits(float(values["canopen.counts_per_rev"][i]), float(values["canopen.gear_ratio"][i]),
                                int(values["canopen.direction"][i]), float(values["canopen.zero"][i]))
                      for i in range(3))
        return cls(interface=str(values["canopen.interface"]), channel=str(values["canopen.channel"]),
                   bitrate=int(values["canopen.bitrate"]), host=str(values["canopen.host"]),
                   port=int(values["canopen.port"]), node_ids=tuple(int(n) for n in values["canopen.node_ids"]),
                   eds=str(values["canopen.eds"]) or DEFAULT_EDS, mode=str(values["canopen.mode"]),
                   sync_period=float(values["canopen.sync_period"]),
                   heartbeat_period=float(values["canopen.heartbeat_period"]),
                   heartbeat_timeout=float(values["canopen.heartbeat_timeout"]),
                   transition_timeout=float(values["canopen.transition_timeout"]),
                   sdo_timeout=float(values["canopen.sdo_timeout"]),
                   max_missed_cycles=int(values["canopen.max_missed_cycles"]),
                   velocity_every=int(values["canopen.velocity_every"]),
                   max_velocity=tuple(float(v) for v in values.get("limits.max_velocity",
                                                                   [DEFAULT_MAX_VELOCITY] * 3)),
                   max_acceleration=tuple(float(a) for a in values.get("limits.max_acceleration",
                                                                       [DEFAULT_MAX_ACCELERATION] * 3)),
                   units=units, torque_on_deactivate=str(values.get("torque_on_deactivate", "hold")))  # type: ignore[arg-type]


def check_canopen(values: Mapping[str, Any]) -> str | None:
    """The cross-parameter check of the ``canopen.*`` values: the reason, or None."""
    try:
        CanopenConfig.from_values(values)
    except (ValueError, KeyError, TypeError) as exc:
        return str(exc)
    return None

