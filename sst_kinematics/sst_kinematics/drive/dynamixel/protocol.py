"""DYNAMIXEL Protocol 2.0 framing: CRC-16, byte stuffing, instruction and status packets (stdlib only).

The emulator's half of the wire (the backend talks through ROBOTIS' own ``dynamixel_sdk``). A packet is
``FF FF FD 00 | ID | LEN_L LEN_H | INST | [ERR] | params | CRC_L CRC_H`` where ``LEN`` counts the
instruction, the (stuffed) parameters and the CRC; the CRC is CRC-16 with polynomial 0x8005, initial value
0, no reflection, no final XOR (the ROBOTIS e-manual's "CRC-16 (IBM/ANSI)" table, CRC-16/BUYPASS in the
usual catalogues), over everything from the first header byte to the last parameter, after stuffing.
Stuffing: inside the instruction+parameter field every ``FF FF FD`` becomes ``FF FF FD FD``
(ROBOTIS e-manual, Protocol 2.0, "Packet Process").
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE

PING = 0x01
READ = 0x02
WRITE = 0x03
REBOOT = 0x08
STATUS = 0x55
SYNC_READ = 0x82
SYNC_WRITE = 0x83
FAST_SYNC_READ = 0x8A

ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07
ALERT = 0x80
"""Bit 7 of a status packet's error field: the device has a hardware error (see Hardware Error Status)."""


def _crc_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC-16 (poly 0x8005, init 0, MSB first) of ``data``, continuing from ``crc``."""
    table = _TABLE
    for byte in data:
        crc = ((crc & 0xFF) << 8) ^ table[(crc >> 8) ^ byte]
    return crc


def stuff(field: bytes) -> bytes:
    """The instruction+parameter field with ``FD`` added after every ``FF FF FD``."""
    if b"\xff\xff\xfd" not in field:  # nothing to stuff (the usual packet)
        return bytes(field)
    out = bytearray()
    for byte in field:
        out.append(byte)
        if byte == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(field: bytes) -> bytes:
    """Inverse of :func:`stuff`: drop the ``FD`` that follows every ``FF FF FD``."""
    if b"\xff\xff\xfd\xfd" not in field:  # nothing stuffed
        return bytes(field)
    out = bytearray()
    i = 0
    while i < len(field):
        out.append(field[i])
        if field[i] == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF and i + 1 < len(field) \
                and field[i + 1] == 0xFD:
            i += 1
        i += 1
    return bytes(out)


def packet(dxl_id: int, instruction: int, params: bytes = b"", error: int | None = None) -> bytes:
    """One complete packet on the wire: header, ``dxl_id``, length, ``instruction`` (``STATUS`` with an
    ``error`` byte for a status packet), stuffed ``params``, CRC."""
    field = stuff(bytes([instruction]) + (bytes([error]) if error is not None else b"") + bytes(params))
    length = len(field) + 2
    body = HEADER + bytes([dxl_id, length & 0xFF, length >> 8]) + field
    crc = crc16(body)
    return body + bytes([crc & 0xFF, crc >> 8])


def status(dxl_id: int, error: int = 0, params: bytes = b"") -> bytes:
    """A status packet of ``dxl_id`` with ``error`` and ``params``."""
    return packet(dxl_id, STATUS, params, error)


@dataclass(frozen=True)
class Packet:
    """A received packet: ``dxl_id``, ``instruction``, ``params`` (unstuffed; a status packet's error byte is
    ``params[0]``), ``crc_ok``."""

    dxl_id: int
    instruction: int
    params: bytes
    crc_ok: bool


class PacketReader:
    """Splits a byte stream into :class:`Packet` s: finds the header, waits for the length, checks the CRC.
    Bytes before a header (line noise, a truncated packet) are dropped."""

    MAX_LENGTH = 1024

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Packet]:
        """Add ``data``; every packet it completes, in order."""
        self._buf += data
        out = []
        while True:
            start = self._buf.find(HEADER[:3])
            if start < 0:
                del self._buf[:max(0, len(self._buf) - 2)]
                return out
            del self._buf[:start]
            if len(self._buf) < 7:
                return out
            length = self._buf[5] | (self._buf[6] << 8)
            if self._buf[3] != 0x00 or length < 3 or length > self.MAX_LENGTH:
                del self._buf[:1]
                continue
            total = 7 + length
            if len(self._buf) < total:
                return out
            raw = bytes(self._buf[:total])
            del self._buf[:total]
            crc_ok = crc16(raw[:-2]) == (raw[-2] | (raw[-1] << 8))
            field = unstuff(raw[7:-2])
            out.append(Packet(raw[4], field[0], field[1:], crc_ok))

    def clear(self) -> None:
        """Forget buffered bytes."""
        self._buf.clear()


__all__ = ["ALERT", "BROADCAST_ID", "ERR_ACCESS", "ERR_CRC", "ERR_DATA_LENGTH", "ERR_DATA_LIMIT", "ERR_DATA_RANGE",
           "ERR_INSTRUCTION", "ERR_RESULT_FAIL", "FAST_SYNC_READ", "HEADER", "PING", "Packet", "PacketReader", "READ",
           "REBOOT", "STATUS", "SYNC_READ", "SYNC_WRITE", "WRITE", "crc16", "packet", "status", "stuff", "unstuff"]
