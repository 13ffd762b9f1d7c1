"""A DYNAMIXEL Protocol 2.0 bus emulator on a real pseudo-terminal (stdlib only).

:class:`DynamixelEmulator` opens a pty pair (``os.openpty``, raw mode) and serves a bus of
:class:`~.device.EmulatedMotor` s on its master side from a thread; :attr:`~DynamixelEmulator.port` (the slave,
``/dev/pts/N``) is the serial port a client opens, so ROBOTIS' SDK talks to it through pyserial exactly as to
a U2D2. Replies follow the wire order: one status packet per addressed motor, a sync read's in the order of
its id list, each after the motor's Return Delay Time. Two motors with the same ID answer at once: their
packets collide (the wired-AND of the two byte streams, as on a half-duplex TTL line).

Baud rate: the emulator listens at :attr:`~DynamixelEmulator.baud_rate`; it reads the rate the client set
on the pty (termios) and, if they differ, hears only noise and answers nothing (a real servo at another
rate does the same).

Fast Sync Read (0x8A) answers in one status packet for all the addressed servos.

Faults (thread-safe, for tests and for users trying the driver's fault handling): :meth:`drop_replies`,
:meth:`corrupt_replies` (a flipped CRC byte), :meth:`set_hardware_error`, :meth:`silence` (a motor stops
answering), :meth:`close_port` (the adapter is unplugged: the pty disappears).
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
import tty
from collections import defaultdict
from collections.abc import Iterable

from . import control_table as ct
from . import protocol as p
from .device import EmulatedMotor

_BAUD_CONSTANTS = {getattr(termios, f"B{rate}"): rate for rate in ct.BAUD_RATES.values()
                   if hasattr(termios, f"B{rate}")}


class DynamixelEmulator:
    """A bus of emulated servos on a pty.

    Args:
        motors: the servos on the bus (IDs may repeat: a duplicate-ID bus).
        baud_rate: bit/s the servos listen at (one of :data:`~.control_table.BAUD_RATES`).

    Use as a context manager, or :meth:`start` / :meth:`stop`.
    """

    def __init__(self, motors: Iterable[EmulatedMotor], baud_rate: int = 1_000_000) -> None:
        self.motors = list(motors)
        self.baud_rate = baud_rate
        self._lock = threading.RLock()
        self._drop: dict[int, int] = defaultdict(int)
        self._corrupt: dict[int, int] = defaultdict(int)
        self._silent: set[int] = set()
        self._reader = p.PacketReader()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self._set_rate(self._slave, baud_rate)
        self.port = os.ttyname(self._slave)
        self.packets = 0
        self.closed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="dxl-emulator", daemon=True)

    @classmethod
    def of(cls, ids: Iterable[int], model: str = "XM430-W350", baud_rate: int = 1_000_000,
           positions: Iterable[float] | None = None, **motor_kwargs) -> DynamixelEmulator:
        """A bus of ``model`` servos with ``ids`` (at ``positions`` pulses, default 2048)."""
        ids = list(ids)
        positions = list(positions) if positions is not None else [2048.0] * len(ids)
        code = {rate: c for c, rate in ct.BAUD_RATES.items()}[baud_rate]
        return cls([EmulatedMotor(i, ct.MODELS_BY_NAME[model], q, baud_code=code, **motor_kwargs)
                    for i, q in zip(ids, positions)], baud_rate)

    # ------------------------------------------------------------------ lifetime
    def start(self) -> DynamixelEmulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and close the pty (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.close_port()

    def __enter__(self) -> DynamixelEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ faults
    def motor(self, dxl_id: int) -> EmulatedMotor:
        """The (first) motor with ``dxl_id``, its motion brought up to now."""
        with self._lock:
            found = next(m for m in self.motors if m.dxl_id == dxl_id)
            found.update(time.monotonic())
            return found

    def set_register(self, dxl_id: int, item: ct.Item, value: int) -> int:
        """Write ``item`` of ``dxl_id`` as a Write instruction would (EEPROM lock included); the error number."""
        with self._lock:
            motor = self.motor(dxl_id)
            return motor.write_bytes(item.address, ct.to_unsigned(value, item.size).to_bytes(item.size, "little"))

    def drop_replies(self, dxl_id: int, count: int = 1) -> None:
        """The next ``count`` status packets of ``dxl_id`` are not sent."""
        with self._lock:
            self._drop[dxl_id] += count

    def corrupt_replies(self, dxl_id: int, count: int = 1) -> None:
        """The next ``count`` status packets of ``dxl_id`` go out with a wrong CRC."""
        with self._lock:
            self._corrupt[dxl_id] += count

    def silence(self, dxl_id: int, silent: bool = True) -> None:
        """``dxl_id`` stops (or resumes) answering: power lost, cable cut."""
        with self._lock:
            (self._silent.add if silent else self._silent.discard)(dxl_id)

    def set_hardware_error(self, dxl_id: int, bits: int) -> None:
        """Latch Hardware Error Status ``bits`` on ``dxl_id`` (see :data:`~.control_table.HARDWARE_ERRORS`)."""
        with self._lock:
            self.motor(dxl_id).set_hardware_error(bits)

    def set_load_current(self, dxl_id: int, amps: float) -> None:
        """``dxl_id`` reports ``amps`` of Present Current while its torque is on."""
        with self._lock:
            self.motor(dxl_id).load_current = amps

    def close_port(self) -> None:
        """Unplug the adapter: close both ends of the pty (the client's reads and writes fail, the path goes)."""
        with self._lock:
            if not self.closed:
                self.closed = True
                for fd in (self._master, self._slave):
                    try:
                        os.close(fd)
                    except OSError:
                        pass

    # ------------------------------------------------------------------ serving
    @staticmethod
    def _set_rate(fd: int, rate: int) -> None:
        attrs = termios.tcgetattr(fd)
        attrs[4] = attrs[5] = getattr(termios, f"B{rate}")
        termios.tcsetattr(fd, termios.TCSANOW, attrs)

    def client_baud_rate(self) -> int | None:
        """The rate the client set on the port (termios), or None if unknown."""
        try:
            return _BAUD_CONSTANTS.get(termios.tcgetattr(self._slave)[5])
        except (termios.error, OSError):
            return None

    def _serve(self) -> None:
        while not self._stop.is_set() and not self.closed:
            try:
                ready, _, _ = select.select([self._master], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(self._master, 4096)
            except OSError:
                if self.closed:
                    return
                time.sleep(0.01)  # no client has the slave open: the master reads EIO until one does
                continue
            with self._lock:
                if self.client_baud_rate() != self.baud_rate:
                    self._reader.clear()  # at another rate the bytes are noise
                    continue
                for pkt in self._reader.feed(data):
                    self.packets += 1
                    self._answer(pkt)

    def _addressed(self, pkt: p.Packet) -> list[EmulatedMotor]:
        """The motors that act on ``pkt``, in reply order."""
        if pkt.instruction in (p.SYNC_READ, p.FAST_SYNC_READ) and pkt.dxl_id == p.BROADCAST_ID and pkt.crc_ok:
            ids = [(m.dxl_id, m) for m in self.motors]
            return [m for i in pkt.params[4:] for dxl_id, m in ids if dxl_id == i]
        if pkt.dxl_id == p.BROADCAST_ID:
            return sorted(self.motors, key=lambda m: m.dxl_id)
        return [m for m in self.motors if m.dxl_id == pkt.dxl_id]

    def _answer(self, pkt: p.Packet) -> None:
        now = time.monotonic()
        if pkt.instruction == p.FAST_SYNC_READ and pkt.crc_ok:
            self._write(self._fast_sync_read(pkt, now))
            return
        by_id: dict[int, list[bytes]] = defaultdict(list)
        first: dict[int, EmulatedMotor] = {}  # the first motor of each answering id, in reply order
        for motor in self._addressed(pkt):
            reply = motor.execute(pkt, now)
            dxl_id = motor.dxl_id
            if reply is None or dxl_id in self._silent:
                continue
            first.setdefault(dxl_id, motor)
            by_id[dxl_id].append(reply)
        if pkt.dxl_id == p.BROADCAST_ID and pkt.instruction not in (p.PING, p.SYNC_READ, p.FAST_SYNC_READ):
            return
        out = bytearray()
        for dxl_id, motor in first.items():
            replies = by_id[dxl_id]
            reply = replies[0] if len(replies) == 1 else _collide(replies)
            if self._drop[dxl_id]:
                self._drop[dxl_id] -= 1
                continue
            if self._corrupt[dxl_id]:
                self._corrupt[dxl_id] -= 1
                reply = reply[:-1] + bytes([reply[-1] ^ 0xFF])
            delay = motor.get(ct.RETURN_DELAY_TIME) * ct.RETURN_DELAY_UNIT
            if delay:
                if out:
                    self._write(bytes(out))
                    out.clear()
                time.sleep(delay)
            out += reply
        if out:
            self._write(bytes(out))

    def _fast_sync_read(self, pkt: p.Packet, now: float) -> bytes:
        """One status packet (ID 0xFE) carrying every addressed servo's ``error, id, data, CRC`` in the order of
        the id list, each CRC over the packet so far (the last is the packet's). A servo that does not answer
        breaks the chain there: the packet stays short of its length (the client times out)."""
        address, length = pkt.params[0] | pkt.params[1] << 8, pkt.params[2] | pkt.params[3] << 8
        ids = list(pkt.params[4:])
        size = 1 + len(ids) * (length + 4)
        out = bytearray(p.HEADER + bytes([p.BROADCAST_ID, size & 0xFF, size >> 8, p.STATUS]))
        flips = []  # a corrupted segment: its CRC byte flipped on the wire, after every CRC was computed
        crc, done = 0, 0  # the CRC of out[:done]
        for dxl_id in ids:
            motors = [m for m in self.motors if m.dxl_id == dxl_id]
            if not motors or dxl_id in self._silent or self._drop[dxl_id]:
                if motors and self._drop[dxl_id]:
                    self._drop[dxl_id] -= 1
                break
            motor = motors[0]
            motor.update(now)
            data = motor.read_bytes(address, length)
            error = (p.ALERT if motor.get(ct.HARDWARE_ERROR_STATUS) else 0) | (p.ERR_ACCESS if data is None else 0)
            out += bytes([error, dxl_id]) + (data or bytes(length))
            crc = p.crc16(out[done:], crc)
            out += bytes([crc & 0xFF, crc >> 8])
            crc, done = p.crc16(out[-2:], crc), len(out)
            if self._corrupt[dxl_id]:
                self._corrupt[dxl_id] -= 1
                flips.append(len(out) - 1)
        for k in flips:
            out[k] ^= 0xFF
        return bytes(out)

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except OSError:
            pass


def _collide(replies: list[bytes]) -> bytes:
    """What a half-duplex line carries when several devices send at once: the bytes ANDed (dominant low)."""
    n = max(len(r) for r in replies)
    out = bytearray(b"\xff" * n)
    for r in replies:
        for k, byte in enumerate(r):
            out[k] &= byte
    return bytes(out)


__all__ = ["DynamixelEmulator"]
