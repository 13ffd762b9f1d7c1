"""The bus through ROBOTIS' ``dynamixel_sdk``: the port, single-servo reads and writes, the per-cycle groups.

:class:`Bus` opens the serial port (a missing port or one without permission is a
:class:`~..interface.DriveFault` with that reason), talks Protocol 2.0 through the SDK's
``PortHandler`` / ``PacketHandler`` and turns the port vanishing mid-call (pyserial's
``SerialException``, ``OSError``, ``termios.error``: the adapter unplugged) into DriveFault ``port_lost``.
One bus cycle is :meth:`Bus.sync_read` (one Sync Read of :data:`CYCLE_ITEMS` through the servos' indirect
addresses, one status packet per servo; or one Fast Sync Read, one status packet for all) and :meth:`Bus.sync_write` (one Sync Write of Goal Position(116),
no reply).
"""

from __future__ import annotations

import errno
import os
import select
import struct
import termios
from collections.abc import Callable, Sequence
from typing import TypeVar

from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)
from serial import SerialException

from ..interface import DriveFault
from . import control_table as ct

CYCLE_ITEMS = (ct.HARDWARE_ERROR_STATUS, ct.MOVING, ct.PRESENT_CURRENT, ct.PRESENT_VELOCITY, ct.PRESENT_POSITION)
"""What one cycle reads from each servo, mapped into Indirect Data 1.. (12 bytes)."""
CYCLE_LENGTH = sum(item.size for item in CYCLE_ITEMS)
CYCLE_OFFSETS = {item.address: sum(i.size for i in CYCLE_ITEMS[:k]) for k, item in enumerate(CYCLE_ITEMS)}
_STRUCT_CODES = {(1, False): "B", (2, False): "H", (4, False): "I", (1, True): "b", (2, True): "h", (4, True): "i"}
_CYCLE_STRUCT = struct.Struct("<" + "".join(_STRUCT_CODES[item.size, item.signed] for item in CYCLE_ITEMS))
"""The cycle's bytes of one servo as the items' values (little-endian, signed items signed)."""
_CYCLE_ADDRESSES = tuple(item.address for item in CYCLE_ITEMS)

_PORT_ERRORS = (SerialException, OSError, termios.error)
TRIES = 3
"""How many times a single servo's instruction is sent while its reply is lost or corrupted (configure,
activate, deactivate; the cycle's Sync Read is not repeated: a failed cycle is counted instead)."""
T = TypeVar("T")


class Port(PortHandler):
    """The SDK's PortHandler with two settings of ours.

    * The adapter's USB latency timer in its reply timeout (the SDK's constant is 16 ms: a 1 ms FTDI latency
      timer lets a missed reply cost 4 ms instead of 34 ms).
    * A read that waits for its bytes instead of spinning. The SDK's ``rxPacket`` calls ``readPort`` in a loop
      on a port opened with a zero timeout, so it spins on the CPU until the status packet is in. Received
      bytes reach a tty's reader through the kernel's flip-buffer worker (a pty, and a USB adapter too), and a
      reader spinning on the core that worker was woken on keeps it off the CPU until the scheduler's slice or
      tick ends: measured on a pty, about 40 % of the sync reads then took 3-4 ms (HZ=250) instead of 0.3 ms.
      Here ``readPort(n)`` waits in ``select`` until ``n`` bytes are in or the packet's timeout (the SDK's own
      ``packet_start_time + packet_timeout``) has passed, and returns what arrived, as the SDK expects: its
      loop, its timeouts and its results are unchanged.
    """

    def __init__(self, port_name: str, latency_ms: float) -> None:
        super().__init__(port_name)
        self.latency_ms = latency_ms

    def setPacketTimeout(self, packet_length: int) -> None:
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = self.tx_time_per_byte * packet_length + 2.0 * self.latency_ms + 2.0

    def readPort(self, length: int) -> bytes:
        ser = self.ser
        data = ser.read(length)  # what has arrived (the SDK's zero timeout)
        while len(data) < length:
            # the SDK's clock is time.time(): capped, a wall-clock step back cannot stretch the wait
            left_ms = min(self.packet_start_time + self.packet_timeout - self.getCurrentTime(), self.packet_timeout)
            if left_ms <= 0.0 or not select.select([ser.fd], [], [], left_ms / 1000.0)[0]:
                break
            data += ser.read(length - len(data))
        return data


class Bus:
    """One Protocol 2.0 bus on ``port`` at ``baud_rate`` (bit/s)."""

    def __init__(self, port: str, baud_rate: int, latency_ms: float = 16.0, fast_sync_read: bool = False) -> None:
        self.port_name = port
        self.fast_sync_read = fast_sync_read
        self.baud_rate = baud_rate
        self.port = Port(port, latency_ms)
        self.packets = PacketHandler(2.0)
        self._read_group: GroupSyncRead | None = None
        self._write_group: GroupSyncWrite | None = None

    # ------------------------------------------------------------------ the port
    def open(self) -> None:
        """Open the port at :attr:`baud_rate`. Raises DriveFault ``port_missing`` / ``port_permission``."""
        if not os.path.exists(self.port_name):
            raise DriveFault("port_missing", f"serial port {self.port_name} does not exist: is the adapter plugged"
                             " in (and the udev rule installed, for a /dev/sst_* link)?")
        try:
            ok = self.port.openPort() and self.port.setBaudRate(self.baud_rate)
        except _PORT_ERRORS as exc:
            code = getattr(exc, "errno", None)
            if code in (errno.EACCES, errno.EPERM):
                raise DriveFault("port_permission", f"no permission to open {self.port_name}: add the user to"
                                 " the dialout group (or install the udev rule) and log in again") from None
            if code == errno.ENOENT:
                raise DriveFault("port_missing", f"serial port {self.port_name} does not exist") from None
            raise DriveFault("port_missing", f"cannot open {self.port_name}: {exc}") from None
        if not ok:
            raise DriveFault("port_missing", f"cannot open {self.port_name} at {self.baud_rate} bit/s")

    def set_baud_rate(self, baud_rate: int) -> None:
        """Reopen the port at ``baud_rate`` (the configured rate is unchanged)."""
        self.guard(lambda: self.port.setBaudRate(baud_rate))

    def close(self) -> None:
        """Close the port; never raises."""
        try:
            if self.port.is_open:
                self.port.closePort()
        except _PORT_ERRORS:
            pass
        self.port.is_open = False

    def guard(self, call: Callable[[], T]) -> T:
        """``call()``, with the port vanishing mapped to DriveFault ``port_lost``."""
        try:
            return call()
        except _PORT_ERRORS as exc:
            self.port.is_using = False
            raise DriveFault("port_lost", f"serial port {self.port_name} went away ({exc}): adapter unplugged or"
                             " powered off") from None

    # ------------------------------------------------------------------ one servo
    def _tried(self, call: Callable[[], tuple], result_at: int, tries: int = 0) -> tuple:
        """``call()`` (one servo's instruction and its status packet), repeated up to :data:`TRIES` times while
        the reply is lost or corrupted (a noisy line, a late reply): a servo that is really silent, or two
        servos that answer at once, give the same result every time. Each instruction here sets a value (or
        only reads one), so a repeat of one whose reply was lost changes nothing."""
        for _ in range((tries or TRIES) - 1):
            out = self.guard(call)
            if out[result_at] not in (COMM_RX_TIMEOUT, COMM_RX_CORRUPT):
                return out
        return self.guard(call)

    def ping(self, dxl_id: int, tries: int = TRIES) -> tuple[int, int, int]:
        """(model number, comm result, error byte) of pinging ``dxl_id`` (tried ``tries`` times)."""
        return self._tried(lambda: self.packets.ping(self.port, dxl_id), 1, tries)

    def read(self, dxl_id: int, item: ct.Item) -> tuple[int, int, int]:
        """(value, comm result, error byte) of reading ``item`` of ``dxl_id`` (signed items as signed; tried
        :data:`TRIES` times)."""
        read = {1: self.packets.read1ByteTxRx, 2: self.packets.read2ByteTxRx, 4: self.packets.read4ByteTxRx}
        value, result, error = self._tried(lambda: read[item.size](self.port, dxl_id, item.address), 1)
        return (ct.to_signed(value, item.size) if item.signed else value), result, error

    def write(self, dxl_id: int, item: ct.Item, value: int) -> tuple[int, int]:
        """(comm result, error byte) of writing ``value`` to ``item`` of ``dxl_id`` (tried :data:`TRIES`
        times)."""
        write = {1: self.packets.write1ByteTxRx, 2: self.packets.write2ByteTxRx, 4: self.packets.write4ByteTxRx}
        return self._tried(lambda: write[item.size](self.port, dxl_id, item.address,
                                                    ct.to_unsigned(int(value), item.size)), 0)

    def describe(self, result: int, error: int = 0) -> str:
        """The SDK's text for a comm ``result`` and a status ``error`` byte."""
        text = self.packets.getTxRxResult(result) if result != COMM_SUCCESS else ""
        if error:
            text += (" " if text else "") + self.packets.getRxPacketError(error)
        return text or "ok"

    # ------------------------------------------------------------------ the cycle
    def map_cycle_items(self, dxl_id: int) -> tuple[int, int]:
        """Point Indirect Address 1.. of ``dxl_id`` at :data:`CYCLE_ITEMS` in one write (RAM: needed after every
        power-up); (comm result, error byte)."""
        data = []
        for item in CYCLE_ITEMS:
            for k in range(item.size):
                data += list((item.address + k).to_bytes(2, "little"))
        return self._tried(lambda: self.packets.writeTxRx(self.port, dxl_id, ct.INDIRECT_ADDRESS_1.address,
                                                          len(data), data), 0)

    def start_cycle(self, ids: Sequence[int]) -> None:
        """Build the Sync Read and Sync Write groups for ``ids``."""
        self._read_group = GroupSyncRead(self.port, self.packets, ct.INDIRECT_DATA_1.address, CYCLE_LENGTH)
        self._write_group = GroupSyncWrite(self.port, self.packets, ct.GOAL_POSITION.address, ct.GOAL_POSITION.size)
        for dxl_id in ids:
            self._read_group.addParam(dxl_id)
            self._write_group.addParam(dxl_id, [0, 0, 0, 0])
        self._ids = tuple(ids)

    def sync_read(self) -> tuple[int, list[dict[int, int]] | None]:
        """(comm result, per servo {item address: value} or None): one Sync Read (or Fast Sync Read) of the cycle
        items."""
        group = self._read_group
        try:
            result = self.guard(group.fastSyncRead if self.fast_sync_read else group.txRxPacket)
        except IndexError:  # the SDK indexes a short Fast Sync Read reply without checking its length
            result = COMM_RX_CORRUPT
        if result != COMM_SUCCESS:
            return result, None
        data, unpack = group.data_dict, _CYCLE_STRUCT.unpack
        # a short status (an error reply without data) reads as zeros, as its missing bytes would
        return result, [dict(zip(_CYCLE_ADDRESSES, unpack(bytes(data[dxl_id]).ljust(CYCLE_LENGTH, b"\0"))))
                        for dxl_id in self._ids]

    def sync_write(self, goals: Sequence[int]) -> int:
        """One Sync Write of Goal Position (pulses) to the cycle's servos; the comm result."""
        group = self._write_group
        for dxl_id, goal in zip(self._ids, goals):
            group.changeParam(dxl_id, list(ct.to_unsigned(int(goal), 4).to_bytes(4, "little")))
        return self.guard(group.txPacket)


__all__ = ["Bus", "COMM_RX_CORRUPT", "COMM_RX_TIMEOUT", "COMM_SUCCESS", "CYCLE_ITEMS", "CYCLE_LENGTH"]
