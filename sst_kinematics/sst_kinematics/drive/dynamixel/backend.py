"""The ``dynamixel`` drive backend: three X-series servos on one Protocol 2.0 bus, through ``dynamixel_sdk``.

configure: open the port (``port_missing`` / ``port_permission``); ping each ID (silent IDs: the other
standard rates are tried, ``baud_mismatch`` if a servo answers at one, else ``no_response``); an ID whose
every reply is corrupt is two servos answering at once (``duplicate_id``); the Model Number must be a
supported one (``wrong_model``); a servo reporting Hardware Error Status is refused (``hardware_error``);
Operating Mode and a velocity-based profile are written if they differ (EEPROM: refused with
``mode_refused`` while a torque is on); in Position Control Mode the firmware's Min/Max Position Limit
must lie within the strokes (``position_limits``), or are written to them with
``dynamixel.write_position_limits``; the cycle items are mapped to the indirect addresses.

activate: Profile Velocity/Acceleration from the node's per-actuator ``limits.max_velocity`` /
``limits.max_acceleration`` (:func:`profile_units`: the servo's profile never exceeds them), Goal Position =
Present Position, Torque Enable: nothing jumps.
A servo outside its stroke is refused (``goal_outside_strokes``: move it by hand, torque is off).

read/write: one Sync Read (hardware error, moving, current, velocity, position of the three servos) and
one Sync Write (goal positions) per cycle. A failed read (timeout, CRC) is counted and the last reading
repeated with every axis ``ok=False``; ``dynamixel.max_failed_cycles`` in a row is a fault
(``no_response`` naming the silent servos, else ``crc_error`` / ``timeout``). A hardware error during
the run is decoded by name into the axis' ``AxisStatus.errors`` (``ok=False``); one the servo's Shutdown(63)
acts on (it has shut its torque off: overheating, electrical shock, overload by default) is a fault
``hardware_error`` with the names.
Effort: Present Current (A) x ``torque_per_amp`` (N m/A at the horn) x gear ratio x direction.

deactivate: hold (goal = present) or, with ``torque_on_deactivate`` release, torque off.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ...mechanism import STROKE_TOL
from ..axes import DriveAxes
from ..interface import AXIS_OK_AT_REST, AXIS_OK_MOVING, AxisStatus, DriveFault, DriveReading, check_goals
from ..units import AxisUnits
from . import control_table as ct
from .bus import COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, Bus
from .config import SDK_BAUD_RATES, DynamixelConfig, config_from

CONFIGURE_TRIES = 3
"""Reads of Present Position per servo at configure: all corrupt means a collision (duplicate ID)."""


def stroke_pulses(units: AxisUnits, lower: float, upper: float) -> tuple[int, int]:
    """(lo, hi) the first and last whole pulse whose joint angle lies within [``lower``, ``upper``] rad."""
    lo, hi = sorted((units.to_counts(lower), units.to_counts(upper)))
    inside = lambda c: lower - STROKE_TOL <= units.to_rad(c) <= upper + STROKE_TOL  # noqa: E731
    while lo <= hi and not inside(lo):
        lo += 1
    while hi >= lo and not inside(hi):
        hi -= 1
    return lo, hi


def profile_units(per_minute: float, unit: float) -> int:
    """A Profile Velocity (rev/min) or Profile Acceleration (rev/min^2) limit ``per_minute`` (> 0) in the servo's
    ``unit``: rounded down, so the servo's profile never exceeds the limit, but at least 1 (0 is "unlimited" to
    the servo) and at most 32767."""
    return max(1, min(32767, math.floor(per_minute / unit + 1e-9)))


class DynamixelBackend:
    """The Dynamixel drive (``name = "dynamixel"``); ``values``: the ``dynamixel.*`` parameters and
    ``torque_on_deactivate``; ``joint_names``: the axes in fault details."""

    name = "dynamixel"

    def __init__(self, values: Mapping[str, Any], joint_names: Sequence[str] = ("gamma_1", "gamma_2", "gamma_3")
                 ) -> None:
        self.config: DynamixelConfig = config_from(values)
        self.names = tuple(joint_names)
        self.bus: Bus | None = None
        self.models: tuple[ct.Model, ...] = ()
        self.counters = {"cycles": 0, "timeouts": 0, "crc_errors": 0, "failed_cycles": 0}
        self._axes: DriveAxes | None = None
        self._tick_bounds: list[tuple[int, int]] = []
        self._shutdown: list[int] = []
        self._last: DriveReading | None = None
        self._present: list[int] = [0, 0, 0]
        self._failed_in_row = 0

    # ------------------------------------------------------------------ naming
    def _axis(self, i: int) -> str:
        return f"{self.names[i]} (id {self.config.ids[i]})"

    # ------------------------------------------------------------------ configure
    def configure(self, axes: DriveAxes) -> None:
        """Open and verify the bus against ``axes`` (see the module docstring). Raises DriveFault."""
        self.cleanup()
        cfg = self.config
        self._axes = axes
        self._failed_in_row = 0
        for k in self.counters:
            self.counters[k] = 0
        self.bus = Bus(cfg.port, cfg.baud_rate, cfg.latency_timer_ms, cfg.fast_sync_read)
        try:
            self.bus.open()
            self._find_servos()
            for i in range(3):
                self._check_servo(i)
            for i, dxl_id in enumerate(cfg.ids):
                self._require(i, *self.bus.map_cycle_items(dxl_id), what="map the cycle items")
            self.bus.start_cycle(cfg.ids)
        except DriveFault:
            self.cleanup()
            raise

    def _find_servos(self) -> None:
        cfg, bus = self.config, self.bus
        models, silent = {}, []
        for i, dxl_id in enumerate(cfg.ids):
            model, result, _ = bus.ping(dxl_id)
            if result == COMM_SUCCESS:
                models[i] = model
            elif result == COMM_RX_CORRUPT:
                raise DriveFault("duplicate_id", f"{self._axis(i)}: its ping reply is corrupt: two servos with id"
                                 f" {dxl_id} answer at once (or the line is noisy)", axis=i)
            else:
                silent.append(i)
        if silent:
            self._diagnose_silent(silent)
        self.models = tuple(ct.MODELS.get(models[i]) for i in range(3))
        for i in range(3):
            if self.models[i] is None:
                raise DriveFault("wrong_model", f"{self._axis(i)} is a {ct.model_name(models[i])}, not a supported"
                                 f" servo ({', '.join(m.name for m in ct.MODELS.values())})", axis=i)

    def _diagnose_silent(self, silent: list[int]) -> None:
        """Try the other rates for the silent servos: ``baud_mismatch`` if one answers, else ``no_response``."""
        cfg, bus = self.config, self.bus
        found = {}
        for rate in SDK_BAUD_RATES:
            if rate == cfg.baud_rate:
                continue
            bus.set_baud_rate(rate)
            for i in silent:
                if i not in found and bus.ping(cfg.ids[i], tries=1)[1] == COMM_SUCCESS:  # (a hint: one try a rate)
                    found[i] = rate
            if len(found) == len(silent):
                break
        bus.set_baud_rate(cfg.baud_rate)
        if found:
            i, rate = next(iter(found.items()))
            which = ", ".join(f"{self._axis(k)} at {r}" for k, r in found.items())
            raise DriveFault("baud_mismatch", f"{which} bit/s, not dynamixel.baud_rate {cfg.baud_rate}: set the"
                             " parameter or the servo's Baud Rate(8) (DYNAMIXEL Wizard)",
                             axis=i if len(found) == 1 else None)
        which = ", ".join(self._axis(i) for i in silent)
        raise DriveFault("no_response", f"no reply from {which} on {cfg.port} at {cfg.baud_rate} bit/s (nor at any"
                         " other rate): check power (the servos need 12 V), wiring and ids",
                         axis=silent[0] if len(silent) == 1 else None)

    def _require(self, i: int, result: int, error: int, *, what: str) -> None:
        if result == COMM_RX_TIMEOUT:
            raise DriveFault("no_response", f"{self._axis(i)} did not answer ({what})", axis=i)
        if result != COMM_SUCCESS:
            raise DriveFault("crc_error", f"{self._axis(i)}: {self.bus.describe(result)} ({what})", axis=i)
        if error & 0x7F:
            raise DriveFault("mode_refused", f"{self._axis(i)} refused to {what}: {self.bus.describe(0, error)}",
                             axis=i)

    def _read(self, i: int, item: ct.Item, what: str) -> int:
        value, result, error = self.bus.read(self.config.ids[i], item)
        self._require(i, result, error, what=f"read {what}")
        return value

    def _write(self, i: int, item: ct.Item, value: int, what: str) -> None:
        result, error = self.bus.write(self.config.ids[i], item, value)
        self._require(i, result, error, what=f"write {what}")

    def _check_servo(self, i: int) -> None:
        cfg, axes, units = self.config, self._axes, self.config.units[i]
        dxl_id = cfg.ids[i]
        corrupt = 0
        for _ in range(CONFIGURE_TRIES):
            _, result, _ = self.bus.read(dxl_id, ct.PRESENT_POSITION)
            if result == COMM_RX_CORRUPT:
                corrupt += 1
                self.counters["crc_errors"] += 1
            elif result != COMM_SUCCESS:
                self._require(i, result, 0, what="read Present Position")
        if corrupt == CONFIGURE_TRIES:
            raise DriveFault("duplicate_id", f"{self._axis(i)}: every reply corrupt ({corrupt} of {CONFIGURE_TRIES}"
                             f" reads): two servos with id {dxl_id} collide on the bus (or the line is noisy)",
                             axis=i)
        bits = self._read(i, ct.HARDWARE_ERROR_STATUS, "Hardware Error Status")
        if bits:
            raise DriveFault("hardware_error", f"{self._axis(i)} reports {', '.join(ct.hardware_error_names(bits))}"
                             f" (Hardware Error Status 0x{bits:02x}): remove the cause, then reboot the servo"
                             " (power cycle or REBOOT)", axis=i)
        self._shutdown.append(self._read(i, ct.SHUTDOWN, "Shutdown"))
        if axes.continuous[i] and cfg.operating_mode != ct.EXTENDED_POSITION_MODE:
            raise DriveFault("mode_refused", f"{self._axis(i)} is a continuous joint: set dynamixel.operating_mode"
                             " extended_position", axis=i)
        torque_on = self._read(i, ct.TORQUE_ENABLE, "Torque Enable") == 1
        mode = self._read(i, ct.OPERATING_MODE, "Operating Mode")
        drive_mode = self._read(i, ct.DRIVE_MODE, "Drive Mode")
        want_drive = drive_mode & ~ct.DRIVE_MODE_TIME_BASED
        if (mode != cfg.operating_mode or drive_mode != want_drive) and torque_on:
            raise DriveFault("mode_refused", f"{self._axis(i)}: Operating Mode {mode} / Drive Mode {drive_mode}"
                             f" must become {cfg.operating_mode} / {want_drive}, but its torque is on (EEPROM"
                             " locked): deactivate with torque_on_deactivate release, or power-cycle", axis=i)
        if mode != cfg.operating_mode:
            self._write(i, ct.OPERATING_MODE, cfg.operating_mode, "Operating Mode")
        if drive_mode != want_drive:
            self._write(i, ct.DRIVE_MODE, want_drive, "Drive Mode (velocity-based profile)")
        lo, hi = stroke_pulses(units, float(axes.lower[i]), float(axes.upper[i]))
        rng = ct.ONE_TURN if cfg.operating_mode == ct.POSITION_MODE else ct.EXTENDED_RANGE
        if not axes.continuous[i] and (lo < rng[0] or hi > rng[1]):
            raise DriveFault("position_limits", f"{self._axis(i)}: the stroke [{float(axes.lower[i]):.6g},"
                             f" {float(axes.upper[i]):.6g}] rad is pulses [{lo}, {hi}], outside the servo's range"
                             f" [{rng[0]}, {rng[1]}]: adjust dynamixel.zero (or use extended_position)", axis=i)
        self._tick_bounds.append((max(lo, rng[0]), min(hi, rng[1])))
        if cfg.operating_mode == ct.POSITION_MODE:
            fw_lo = self._read(i, ct.MIN_POSITION_LIMIT, "Min Position Limit")
            fw_hi = self._read(i, ct.MAX_POSITION_LIMIT, "Max Position Limit")
            if fw_lo < lo or fw_hi > hi:
                if not cfg.write_position_limits:
                    raise DriveFault("position_limits", f"{self._axis(i)}: firmware position limits [{fw_lo},"
                                     f" {fw_hi}] pulses allow more than the stroke [{lo}, {hi}]: set"
                                     " dynamixel.write_position_limits true to write them", axis=i)
                if torque_on:
                    raise DriveFault("mode_refused", f"{self._axis(i)}: cannot write position limits [{lo}, {hi}]"
                                     " with its torque on (EEPROM locked)", axis=i)
                self._write(i, ct.MIN_POSITION_LIMIT, max(fw_lo, lo), "Min Position Limit")
                self._write(i, ct.MAX_POSITION_LIMIT, min(fw_hi, hi) if fw_hi >= lo else hi, "Max Position Limit")

    # ------------------------------------------------------------------ activate
    def activate(self, now: float) -> DriveReading:
        """Profiles, goal = present position, torque on; the first reading. Raises DriveFault."""
        cfg = self._configured()
        reading = self._cycle(strict=True)
        check_goals(self._axes, reading.position)
        for i in range(3):
            units = cfg.units[i]
            motor_rev_per_rad = units.counts_per_rad / units.counts_per_rev
            self._write(i, ct.PROFILE_ACCELERATION, profile_units(cfg.profile_acceleration[i] * motor_rev_per_rad
                                                                  * 3600.0, ct.ACCELERATION_UNIT), "Profile Acceleration")
            self._write(i, ct.PROFILE_VELOCITY, profile_units(cfg.profile_velocity[i] * motor_rev_per_rad * 60.0,
                                                              ct.VELOCITY_UNIT), "Profile Velocity")
            self._write(i, ct.GOAL_POSITION, self._present[i], "Goal Position")
            self._write(i, ct.TORQUE_ENABLE, 1, "Torque Enable")
        return reading

    # ------------------------------------------------------------------ the cycle
    def read(self, now: float) -> DriveReading:
        """One Sync Read. Raises DriveFault (see the module docstring)."""
        self._configured()
        return self._cycle(strict=False)

    def _cycle(self, strict: bool) -> DriveReading:
        cfg, bus = self.config, self.bus
        result, values = bus.sync_read()
        self.counters["cycles"] += 1
        if result != COMM_SUCCESS:
            self.counters["failed_cycles"] += 1
            self.counters["timeouts" if result != COMM_RX_CORRUPT else "crc_errors"] += 1
            self._failed_in_row += 1
            if strict or self._last is None or self._failed_in_row >= cfg.max_failed_cycles:
                self._bus_fault(result)
            failed = AxisStatus(ok=False, moving=False, errors=(f"missed cycle: {bus.describe(result)}",))
            return DriveReading(self._last.position, self._last.velocity, self._last.effort, (failed,) * 3,
                                dict(self.counters))
        self._failed_in_row = 0
        position, velocity, effort, status = [], [], [], []
        for i, v in enumerate(values):
            units = cfg.units[i]
            bits = v[ct.HARDWARE_ERROR_STATUS.address]
            if bits & self._shutdown[i]:
                raise DriveFault("hardware_error", f"{self._axis(i)} reports"
                                 f" {', '.join(ct.hardware_error_names(bits))} (Hardware Error Status 0x{bits:02x});"
                                 " it has shut its torque off: remove the cause and reboot it", axis=i)
            raw = v[ct.PRESENT_POSITION.address]
            self._present[i] = raw
            position.append(units.to_rad(raw))
            counts_per_s = v[ct.PRESENT_VELOCITY.address] * ct.VELOCITY_UNIT / 60.0 * units.counts_per_rev
            velocity.append(units.to_rad_per_s(counts_per_s))
            kt = cfg.torque_per_amp or self.models[i].torque_per_amp
            effort.append(units.direction * v[ct.PRESENT_CURRENT.address] * ct.CURRENT_UNIT * kt * units.gear_ratio)
            moving = bool(v[ct.MOVING.address])
            status.append((AXIS_OK_MOVING if moving else AXIS_OK_AT_REST) if not bits else
                          AxisStatus(ok=False, moving=moving, errors=ct.hardware_error_names(bits)))
        self._last = DriveReading(tuple(position), tuple(velocity), tuple(effort), tuple(status), dict(self.counters))
        return self._last

    def _bus_fault(self, result: int) -> None:
        cfg, bus = self.config, self.bus
        silent = [i for i, dxl_id in enumerate(cfg.ids) if bus.ping(dxl_id)[1] == COMM_RX_TIMEOUT]
        n = self._failed_in_row
        if silent:
            raise DriveFault("no_response", f"{', '.join(self._axis(i) for i in silent)} stopped answering ({n}"
                             f" failed cycle{'s' if n > 1 else ''} in a row, last: {bus.describe(result)})",
                             axis=silent[0] if len(silent) == 1 else None)
        reason = "crc_error" if result == COMM_RX_CORRUPT else "timeout"
        raise DriveFault(reason, f"{n} failed bus cycle{'s' if n > 1 else ''} in a row (last: {bus.describe(result)};"
                         f" {self.counters['timeouts']} timeouts, {self.counters['crc_errors']} CRC errors)")

    def write(self, goals: Sequence[float]) -> None:
        """One Sync Write of the goals (rad); refuses a goal beyond the strokes (nothing is sent)."""
        cfg = self._configured()
        check_goals(self._axes, goals)
        ticks = [min(max(cfg.units[i].to_counts(float(q)), lo), hi)
                 for i, (q, (lo, hi)) in enumerate(zip(goals, self._tick_bounds))]
        result = self.bus.sync_write(ticks)
        if result != COMM_SUCCESS:
            raise DriveFault("port_lost", f"sync write failed on {cfg.port}: {self.bus.describe(result)}")

    # ------------------------------------------------------------------ stop
    def deactivate(self) -> None:
        """Hold where the servos are (goal = present position) or, with ``torque_on_deactivate`` release, turn the
        torque off (the joints go limp)."""
        if self.bus is None:
            return
        if self.config.release_on_deactivate:
            for i in range(3):
                self._write(i, ct.TORQUE_ENABLE, 0, "Torque Enable")
        else:
            self._hold()

    def _hold(self) -> None:
        result, values = self.bus.sync_read()
        if values is not None:
            self._present = [v[ct.PRESENT_POSITION.address] for v in values]
        self.bus.sync_write(self._present)

    def emergency_stop(self, reason: str) -> None:
        """Best effort: hold every servo where it is (goal = present position). Never raises."""
        if self.bus is None:
            return
        try:
            self.bus.port.is_using = False
            self._hold()
        except Exception:
            pass

    def cleanup(self) -> None:
        """Close the port. Idempotent; never raises."""
        if self.bus is not None:
            self.bus.close()
        self.bus = None
        self._last = None
        self._tick_bounds = []
        self._shutdown = []

    def _configured(self) -> DynamixelConfig:
        if self.bus is None or self._axes is None:
            raise DriveFault("not_configured", "the dynamixel drive is not configured")
        return self.config


__all__ = ["CONFIGURE_TRIES", "DynamixelBackend"]
