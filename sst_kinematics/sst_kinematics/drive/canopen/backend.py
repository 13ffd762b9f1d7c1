"""The ``canopen`` drive backend: three CiA 402 drives on a CAN bus, through ``canopen`` on ``python-can``.

One ``canopen.RemoteNode`` per axis from the EDS/DCF (:mod:`.eds`). The cycle is SYNC-driven: each
:meth:`CanopenBackend.write` sends every axis' RPDO (controlword 0x6040, target position 0x607A) and then
one SYNC (``sync_period`` 0), or leaves the SYNC to the library's producer (``sync_period`` > 0); after the
SYNC each drive answers with TPDO1 (statusword 0x6041, position actual 0x6064, error code 0x603F) and
TPDO2 (velocity actual 0x606C, torque actual 0x6077, modes of operation display 0x6061; every
``velocity_every``-th SYNC), which
:meth:`~CanopenBackend.read` returns, converted per axis with :class:`~sst_kinematics.drive.units.AxisUnits`.
Effort: torque actual (per mille of the motor rated torque 0x6076, mN m) times the gear ratio and the
direction, in N m at the joint.

* **configure**: connect, load each node's object dictionary (``eds_invalid``), read the device type
  0x1000 (``no_response`` if the node does not answer; ``not_a_402_drive`` unless its profile is 402),
  NMT pre-operational, then by SDO: producer heartbeat 0x1017, cycle period 0x1006, the mode of
  operation 0x6060 (``mode_refused`` if 0x6502 lacks it or the drive aborts), velocity limits
  0x607F/0x6081 and profile acceleration 0x6083 (0x6084 if present) from ``limits.max_velocity`` /
  ``limits.max_acceleration`` (rounded down to counts), software position limits 0x607D = the strokes, the PDO mappings; any other abort is
  ``sdo_abort``. Every heartbeat must arrive (``heartbeat_lost``); NMT start.
* **activate**: target = position actual (nothing jumps), then the CiA 402 state machine by SDO
  controlword: fault reset (a fault is only reset here, by a lifecycle transition), shutdown, switch
  on, enable operation, each transition within ``transition_timeout`` (``timeout``).
* **read**/**write**: a fault is raised as :class:`~sst_kinematics.drive.interface.DriveFault`: a drive
  in Fault (statusword bit 3; ``drive_fault`` with 0x603F by name), leaving Operation enabled
  (``drive_disabled``), an EMCY with error register bits set (``emcy``, code and register by name,
  :mod:`.emcy_codes`; one with the register 0 is a warning: named in the axis' ``AxisStatus.errors``), a heartbeat
  older than ``heartbeat_timeout`` (``heartbeat_lost``), ``max_missed_cycles`` cycles without a TPDO
  (``pdo_timeout``), a bus-off error frame (``bus_off``), a bus that fails to send or receive
  (``bus_lost``); a goal beyond the strokes is refused (``goal_outside_strokes``) before anything is sent.
* **emergency_stop**: quick stop (controlword 0x0002) to every drive, by PDO and SDO; **deactivate**:
  ``torque_on_deactivate`` hold = halt (bit 8) in Operation enabled, release = shutdown (Ready to switch
  on, no torque); **cleanup**: NMT pre-operational, disconnect.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import canopen

from ..axes import DriveAxes
from ..interface import AxisStatus, DriveFault, DriveReading, check_goals
from . import cia402
from .axis import Axis, BusWatch
from .cia402 import State
from .config import CanopenConfig
from .drive_setup import SEND_ERRORS, DriveSetup
from .emcy_codes import describe, emcy_name

_ENABLE = cia402.CONTROLWORD[cia402.Command.ENABLE_OPERATION]
_QUICK_STOP = cia402.CONTROLWORD[cia402.Command.QUICK_STOP]
_SHUTDOWN = cia402.CONTROLWORD[cia402.Command.SHUTDOWN]
_PP_NEW = cia402.CW_NEW_SETPOINT | cia402.CW_CHANGE_IMMEDIATELY


class CanopenBackend(DriveSetup):
    """Three CiA 402 drives (``name = "canopen"``); ``config`` a :class:`~.config.CanopenConfig`, ``names`` the
    joints' names for fault details (``gamma_1``..)."""

    name = "canopen"

    def __init__(self, config: CanopenConfig, names: Sequence[str] = ("gamma_1", "gamma_2", "gamma_3")) -> None:
        self.config = config
        self.names = tuple(names)
        self.network: canopen.Network | None = None
        self.axes: DriveAxes | None = None
        self._axes: list[Axis] = []
        self._watch = BusWatch()
        self._active = False
        self._cycles = 0
        self._syncs = 0
        self._missed = 0

    # ------------------------------------------------------------------ cycle
    def activate(self, now: float) -> DriveReading:
        """Targets = present positions, every drive to Operation enabled; the first reading. Raises DriveFault."""
        if self.network is None:
            raise DriveFault("not_configured", "activate before configure")
        for i, ax in enumerate(self._axes):
            with ax.lock:
                ax.emcy.clear()
                ax.warnings = ()
            ax.target = int(self._sdo(i, "reading position actual 0x6064", lambda ax=ax: ax.node.sdo[0x6064].raw))  # type: ignore[call-overload]
            self._sdo(i, "writing target position 0x607A", lambda ax=ax: setattr(ax.node.sdo[0x607A], "raw", ax.target))
            ax.command(0x607A, ax.target)
            self._enable(i)
            ax.controlword = _ENABLE
            ax.command(0x6040, _ENABLE)
            ax.tpdos_read, ax.missed = ax.tpdos, 0
            ax.pp_high = False
        self._active = True
        if self.config.sync_period > 0:
            self._send(lambda: self.network.sync.start(self.config.sync_period))  # type: ignore[union-attr]
        self._send_cycle()
        deadline = time.monotonic() + max(0.05, 20 * (self.config.sync_period or 0.001))
        while time.monotonic() < deadline and any(ax.tpdos == ax.tpdos_read for ax in self._axes):
            time.sleep(0.001)
        return self._reading(count=False)

    def _send(self, action: object) -> None:
        try:
            action()  # type: ignore[operator]
        except SEND_ERRORS as exc:
            raise DriveFault("bus_lost", f"CAN send failed: {type(exc).__name__}: {exc}") from None

    def _send_cycle(self) -> None:
        for ax in self._axes:
            ax.command(0x6040, ax.controlword)
            ax.command(0x607A, ax.target)
            self._send(ax.node.rpdo[1].transmit)
        if self.config.sync_period == 0:
            self._send(self.network.sync.transmit)  # type: ignore[union-attr]
            self._syncs += 1

    def write(self, goals: Sequence[float]) -> None:
        """Every axis' goal (rad) as its target position, then SYNC. Raises DriveFault (nothing sent)."""
        if not self._active:
            raise DriveFault("not_active", "write while the drives are not enabled")
        assert self.axes is not None
        check_goals(self.axes, goals)
        self._check_faults()
        profile = self.config.mode == "profile_position"
        for i, ax in enumerate(self._axes):
            counts = self.config.units[i].to_counts(float(goals[i]))
            if profile:
                status = ax.actual(0x6041)
                if ax.pp_high:
                    ax.pp_high = not status & cia402.SW_SETPOINT_ACK
                elif counts != ax.target:
                    ax.target, ax.pp_high = counts, True
                ax.controlword = _ENABLE | (_PP_NEW if ax.pp_high else 0)
            else:
                ax.target = counts
        self._send_cycle()

    def read(self, now: float) -> DriveReading:
        """The actuals of the last SYNC, after checking every fault (see the module docstring)."""
        if not self._active:
            raise DriveFault("not_active", "read while the drives are not enabled")
        self._check_faults()
        return self._reading(count=True)

    def _check_faults(self) -> None:
        assert self.network is not None
        if self._watch.bus_off:
            raise DriveFault("bus_off", f"the CAN controller on {self.config.channel} went bus-off")
        if self._watch.error is not None:
            raise DriveFault("bus_lost", f"receiving on {self.config.channel} failed: {self._watch.error}")
        try:
            self.network.check()
        except Exception as exc:
            raise DriveFault("bus_lost", f"receiving on {self.config.channel} failed: {type(exc).__name__}: {exc}"
                             ) from None
        now = time.monotonic()
        for i, ax in enumerate(self._axes):
            with ax.lock:
                emcy = list(ax.emcy)
            if emcy:
                raise self._fault(i, "emcy", "; ".join(describe(code, reg) for code, reg in emcy))
            age = now - (ax.heartbeat_at or 0.0)
            if age > self.config.heartbeat_timeout:
                raise self._fault(i, "heartbeat_lost", f"last heartbeat {age:.3f} s ago (timeout"
                                  f" {self.config.heartbeat_timeout:g} s): the node dropped out")
            if ax.tpdos_read:
                status = ax.actual(0x6041)
                state = cia402.state_of(status)
                if state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
                    code = ax.actual(0x603F)
                    raise self._fault(i, "drive_fault", f"drive in {state.value}, error code 0x603F = 0x{code:04X}"
                                      f" {emcy_name(code)}")
                if state is not State.OPERATION_ENABLED:
                    raise self._fault(i, "drive_disabled", f"drive left operation_enabled for"
                                      f" {state.value if state else f'statusword 0x{status:04X}'}")

    def _reading(self, count: bool) -> DriveReading:
        position, velocity, effort, status = [], [], [], []
        for i, ax in enumerate(self._axes):
            units = self.config.units[i]
            fresh = ax.tpdos != ax.tpdos_read
            ax.tpdos_read = ax.tpdos
            if count:
                ax.missed = 0 if fresh else ax.missed + 1
                self._missed += 0 if fresh else 1
                if ax.missed >= self.config.max_missed_cycles:
                    raise self._fault(i, "pdo_timeout", f"no TPDO in {ax.missed} consecutive cycles")
            word = ax.actual(0x6041)
            position.append(units.to_rad(ax.actual(0x6064)))
            velocity.append(units.to_rad_per_s(ax.actual(0x606C)))
            torque = ax.actual(0x6077)
            effort.append(units.direction * units.gear_ratio * torque * ax.rated_torque * 1e-6 + 0.0)
            warnings = ax.warnings + (("warning",) if word & cia402.SW_WARNING else ())
            status.append(AxisStatus(ok=not word & cia402.SW_FAULT, moving=not word & cia402.SW_TARGET_REACHED,
                                     errors=warnings))
        if count:
            self._cycles += 1
        counters = {"cycles": self._cycles, "syncs": self._syncs, "missed_pdos": self._missed,
                    "emcy": sum(ax.emcy_count for ax in self._axes)}
        assert self.axes is not None
        wrapped = self.axes.wrap(position).tolist()
        return DriveReading(position=tuple(wrapped), velocity=tuple(velocity), effort=tuple(effort),  # type: ignore[arg-type]
                            status=tuple(status), counters=counters)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ stop
    def _stop_sync(self) -> None:
        if self.network is not None and self.network.bus is not None:
            try:
                self.network.sync.stop()
            except Exception:
                pass

    def emergency_stop(self, reason: str) -> None:
        """Quick stop every drive, by RPDO + SYNC and by SDO; never raises."""
        self._active = False
        self._stop_sync()
        for ax in self._axes:
            ax.controlword = _QUICK_STOP
        for action in [self._send_cycle] + [
                (lambda ax=ax: setattr(ax.node.sdo[0x6040], "raw", _QUICK_STOP)) for ax in self._axes]:
            try:
                action()
            except Exception:
                pass

    def deactivate(self) -> None:
        """Stop where they are: hold (halt in Operation enabled) or release (shutdown), per torque_on_deactivate."""
        self._active = False
        self._stop_sync()
        hold = self.config.torque_on_deactivate != "release"
        word = (_ENABLE | cia402.CW_HALT) if hold else _SHUTDOWN
        for i, ax in enumerate(self._axes):
            ax.controlword = word
            ax.command(0x6040, word)
            self._controlword(i, word)

    def cleanup(self) -> None:
        """NMT pre-operational, disconnect; idempotent, never raises."""
        self._active = False
        network, self.network = self.network, None
        if network is None:
            return
        try:
            network.sync.stop()
            for ax in self._axes:
                ax.node.nmt.state = "PRE-OPERATIONAL"
        except Exception:
            pass
        try:
            network.disconnect()
        except Exception:
            pass
        self._axes = []
        self._watch = BusWatch()
