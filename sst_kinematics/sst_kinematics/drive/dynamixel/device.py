"""One emulated X-series servo: its control table, its motion toward the goal, its instructions (stdlib only).

:class:`EmulatedMotor` answers the instructions of one packet (ping, read, write, sync read, sync write,
reboot; the bus assembles Fast Sync Read) with the status a real X-series servo would send, and moves its present position toward the
goal the way the firmware's velocity-based profile does: at most Profile Velocity(112) (Velocity
Limit(44) when 0), accelerating and braking at Profile Acceleration(108) (instantly when 0), only with
Torque Enable(64) on. Position Control Mode clamps goals to Min/Max Position Limit; the EEPROM area is
locked while the torque is on (Access Error); a hardware error latches in Hardware Error Status(70), sets
the Alert bit of every status packet and, for the bits in Shutdown(63), turns the torque off until a
reboot. Time is the caller's (``now`` in s, monotonic).
"""

from __future__ import annotations

import math
import struct

from . import control_table as ct
from . import protocol as p

_TABLE_SIZE = 256
_ITEM_AT = {a: item for item in ct.ITEMS.values() for a in range(item.address, item.address + item.size)}
"""Control-table byte address -> the item it belongs to."""
_INDIRECT = range(ct.INDIRECT_ADDRESS_1.address, ct.INDIRECT_DATA_1.address + ct.INDIRECT_COUNT)
_INDIRECT_DATA = ct.INDIRECT_DATA_1.address
_ID, _TORQUE, _ERROR = ct.ID.address, ct.TORQUE_ENABLE.address, ct.HARDWARE_ERROR_STATUS.address
"""one-byte items read straight from the table in the per-packet path"""
_MASK = {size: (1 << 8 * size) - 1 for size in (1, 2, 4)}
_PULSES_PER_S_PER_UNIT = ct.VELOCITY_UNIT / 60.0 * ct.COUNTS_PER_REV
"""pulses/s per Profile Velocity / Present Velocity unit"""
_PULSES_PER_S2_PER_UNIT = ct.ACCELERATION_UNIT / 3600.0 * ct.COUNTS_PER_REV
"""pulses/s^2 per Profile Acceleration unit"""


class EmulatedMotor:
    """One servo with ID ``dxl_id`` of ``model`` (a :class:`~.control_table.Model`), at ``position`` pulses.

    Attributes:
        memory: the 256-byte control table (little-endian words at the items' addresses).
        position, velocity: the motion state in pulses and pulses/s (floats; Present Position is rounded).
        load_current: A the motor reports while its torque is on (a test's stand-in for a load).
    """

    def __init__(self, dxl_id: int, model: ct.Model, position: float = 2048.0, *, baud_code: int = 3,
                 return_delay: int = 0, firmware: int = 46, limits: tuple[int, int] = ct.ONE_TURN) -> None:
        self.model = model
        self.memory = bytearray(_TABLE_SIZE)
        self._defaults()
        self._put(ct.MODEL_NUMBER, model.number)
        self._put(ct.FIRMWARE_VERSION, firmware)
        self._put(ct.ID, dxl_id)
        self._put(ct.BAUD_RATE, baud_code)
        self._put(ct.RETURN_DELAY_TIME, return_delay)
        self._put(ct.MIN_POSITION_LIMIT, limits[0])
        self._put(ct.MAX_POSITION_LIMIT, limits[1])
        self.position = float(position)
        self.velocity = 0.0
        self.load_current = 0.0
        self.injected_error = 0
        self._goal_set = False
        self._last: float | None = None
        self._sync_present()

    # ------------------------------------------------------------------ control table
    @property
    def dxl_id(self) -> int:
        return self.memory[_ID]

    def get(self, item: ct.Item) -> int:
        """The value of ``item`` (signed items as signed)."""
        address = item.address
        return int.from_bytes(self.memory[address:address + item.size], "little", signed=item.signed)

    def _put(self, item: ct.Item, value: int) -> None:
        address, size = item.address, item.size
        self.memory[address:address + size] = (int(value) & _MASK[size]).to_bytes(size, "little")

    def _defaults(self) -> None:
        for item in ct.ITEMS.values():
            if item.default:
                self._put(item, item.default)
        for n in range(ct.INDIRECT_COUNT):
            self.memory[ct.INDIRECT_ADDRESS_1.address + 2 * n:ct.INDIRECT_ADDRESS_1.address + 2 * n + 2] = (
                ct.INDIRECT_DATA_1.address + n).to_bytes(2, "little")

    def _resolve(self, address: int) -> int:
        """Indirect Data n reads and writes the address its Indirect Address n names."""
        n = address - ct.INDIRECT_DATA_1.address
        if 0 <= n < ct.INDIRECT_COUNT:
            a = ct.INDIRECT_ADDRESS_1.address + 2 * n
            return int.from_bytes(self.memory[a:a + 2], "little")
        return address

    def read_bytes(self, address: int, length: int) -> bytes | None:
        """``length`` bytes from ``address`` (through indirect addresses), or None if out of the table."""
        end = address + length
        if address < 0 or end > _TABLE_SIZE:
            return None
        mem = self.memory
        lo, hi = max(address, _INDIRECT_DATA), min(end, _INDIRECT_DATA + ct.INDIRECT_COUNT)
        if lo >= hi:
            return bytes(mem[address:end])
        # Indirect Data lo..hi-1 read the addresses that Indirect Address n names (little-endian words)
        names = struct.unpack_from(f"<{hi - lo}H", mem, ct.INDIRECT_ADDRESS_1.address + 2 * (lo - _INDIRECT_DATA))
        return bytes(mem[address:lo]) + bytes(mem[t] if t < _TABLE_SIZE else 0 for t in names) + bytes(mem[hi:end])

    def write_bytes(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; the error number (0 if accepted). Applies the items' side effects."""
        if address < 0 or address + len(data) > _TABLE_SIZE:
            return p.ERR_ACCESS
        targets = [self._resolve(address + i) for i in range(len(data))]
        torque_on = self.memory[ct.TORQUE_ENABLE.address] == 1
        for t in targets:
            item = _ITEM_AT.get(t)
            if t >= _TABLE_SIZE or (item is not None and not item.writable):
                return p.ERR_ACCESS
            if item is not None and item.eeprom and torque_on:
                return p.ERR_ACCESS
            if item is None and t < ct.TORQUE_ENABLE.address and t not in _INDIRECT:
                return p.ERR_ACCESS
        if ct.GOAL_POSITION.address in targets or ct.TORQUE_ENABLE.address in targets:
            self.update(self._last if self._last is not None else 0.0)
        old_torque = torque_on
        for t, byte in zip(targets, data):
            self.memory[t] = byte
        if self.memory[_TORQUE] == 1 and self.memory[_ERROR] & self.get(ct.SHUTDOWN):
            self._put(ct.TORQUE_ENABLE, 0)
            return p.ERR_RESULT_FAIL
        if ct.GOAL_POSITION.address in targets:
            self._goal_set = True
            self._clamp_goal()
        if self.memory[_TORQUE] == 1 and not old_torque and not self._goal_set:
            self._put(ct.GOAL_POSITION, round(self.position))
            self._goal_set = True
        return 0

    def _clamp_goal(self) -> None:
        if self.get(ct.OPERATING_MODE) == ct.POSITION_MODE:
            lo, hi = self.get(ct.MIN_POSITION_LIMIT), self.get(ct.MAX_POSITION_LIMIT)
            self._put(ct.GOAL_POSITION, min(max(self.get(ct.GOAL_POSITION), lo), hi))

    # ------------------------------------------------------------------ faults and reboot
    def set_hardware_error(self, bits: int) -> None:
        """Latch hardware error ``bits`` (Hardware Error Status(70)); the Shutdown(63) bits drop the torque."""
        self.injected_error |= bits
        self._put(ct.HARDWARE_ERROR_STATUS, self.get(ct.HARDWARE_ERROR_STATUS) | bits)
        if bits & self.get(ct.SHUTDOWN):
            self._put(ct.TORQUE_ENABLE, 0)
            self.velocity = 0.0

    def reboot(self) -> None:
        """What REBOOT does: the RAM area back to its defaults (torque off, errors cleared), the EEPROM kept."""
        eeprom = bytes(self.memory[:ct.TORQUE_ENABLE.address])
        self.memory[:] = bytearray(_TABLE_SIZE)
        self._defaults()
        self.memory[:len(eeprom)] = eeprom
        self.injected_error = 0
        self.velocity = 0.0
        self._goal_set = False
        self._sync_present()

    # ------------------------------------------------------------------ motion
    def update(self, now: float) -> None:
        """Move from the last update to ``now`` (s) along the profile, in steps of at most 1 ms."""
        if now == self._last:
            return
        last = self._last if self._last is not None else now
        self._last = now
        dt_total = max(0.0, min(now - last, 1.0))
        if dt_total > 0.0:
            if self.memory[_TORQUE] != 1:
                self.velocity = 0.0
            else:  # the goal and the profile cannot change during one update: read them once
                steps = max(1, math.ceil(dt_total / 1e-3))
                v_max = (self.get(ct.PROFILE_VELOCITY) or self.get(ct.VELOCITY_LIMIT)) * _PULSES_PER_S_PER_UNIT
                a_max = self.get(ct.PROFILE_ACCELERATION) * _PULSES_PER_S2_PER_UNIT or math.inf
                goal = self.get(ct.GOAL_POSITION)
                for _ in range(steps):
                    self._step(dt_total / steps, goal, v_max, a_max)
        self._sync_present()

    def _step(self, dt: float, goal: int, v_max: float, a_max: float) -> None:
        """One step of ``dt`` s toward ``goal`` (pulses) at most ``v_max`` (pulses/s), ``a_max`` (pulses/s^2)."""
        error = goal - self.position
        brake = math.sqrt(2.0 * a_max * abs(error)) if math.isfinite(a_max) else math.inf
        v_want = math.copysign(min(v_max, brake, abs(error) / dt), error)
        dv = v_want - self.velocity
        self.velocity += max(-a_max * dt, min(a_max * dt, dv)) if math.isfinite(a_max) else dv
        step = self.velocity * dt
        if abs(step) >= abs(error) and (error == 0.0 or step * error > 0):
            self.position, self.velocity = float(goal), 0.0
        else:
            self.position += step

    def _sync_present(self) -> None:
        on = self.memory[_TORQUE] == 1
        v_units = round(self.velocity / _PULSES_PER_S_PER_UNIT)
        self._put(ct.PRESENT_POSITION, round(self.position))
        self._put(ct.PRESENT_VELOCITY, v_units)
        self._put(ct.PRESENT_CURRENT, round(self.load_current / ct.CURRENT_UNIT) if on else 0)
        moving = abs(v_units) > self.get(ct.MOVING_THRESHOLD) or (
            on and abs(self.get(ct.GOAL_POSITION) - self.position) > 0.5 and self.velocity != 0.0)
        self._put(ct.MOVING, int(moving))

    # ------------------------------------------------------------------ instructions
    def execute(self, pkt: p.Packet, now: float, order: int = 0) -> bytes | None:
        """The status packet parameters' frame for ``pkt`` (a complete packet, ``None`` if no reply is due).

        ``order`` is this motor's place in a sync read's id list (unused here: the bus serialises replies).
        """
        self.update(now)
        alert = p.ALERT if self.memory[_ERROR] else 0
        me = self.dxl_id
        inst, prm = pkt.instruction, pkt.params
        if not pkt.crc_ok:
            return p.status(me, alert | p.ERR_CRC) if pkt.dxl_id == me else None
        if inst == p.PING:
            return p.status(me, alert, ct.to_unsigned(self.get(ct.MODEL_NUMBER), 2).to_bytes(2, "little")
                            + bytes([self.get(ct.FIRMWARE_VERSION)]))
        if inst == p.READ and pkt.dxl_id == me:
            if len(prm) != 4:
                return p.status(me, alert | p.ERR_DATA_LENGTH)
            data = self.read_bytes(prm[0] | prm[1] << 8, prm[2] | prm[3] << 8)
            return p.status(me, alert | p.ERR_ACCESS) if data is None else p.status(me, alert, data)
        if inst == p.WRITE:
            if len(prm) < 3:
                return p.status(me, alert | p.ERR_DATA_LENGTH) if pkt.dxl_id == me else None
            err = self.write_bytes(prm[0] | prm[1] << 8, prm[2:])
            alert = p.ALERT if self.memory[_ERROR] else 0
            return p.status(me, alert | err) if pkt.dxl_id == me else None
        if inst == p.SYNC_READ:
            data = self.read_bytes(prm[0] | prm[1] << 8, prm[2] | prm[3] << 8)
            return p.status(me, alert | (p.ERR_ACCESS if data is None else 0), data or b"")
        if inst == p.SYNC_WRITE:
            address, length = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            for k in range(4, len(prm) - length, length + 1):
                if prm[k] == me:
                    self.write_bytes(address, prm[k + 1:k + 1 + length])
            return None
        if inst == p.REBOOT:
            reply = p.status(me, 0) if pkt.dxl_id == me else None
            self.reboot()
            return reply
        return p.status(me, alert | p.ERR_INSTRUCTION) if pkt.dxl_id == me else None


__all__ = ["EmulatedMotor"]
