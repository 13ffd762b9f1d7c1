"""Sequential, fault-tolerant scan of an MCAP file: what is intact, what is damaged, where.

:func:`scan_mcap` walks the records from the start (no index needed), opens and
CRC-checks every chunk, and never raises on damaged content: it reports it. The
reader uses it to validate a bag before anything is published, ``sst_bag
reindex`` uses it to recover the complete chunks of a file whose writer was killed.
"""

from __future__ import annotations

import os
import struct
from collections import defaultdict
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import get_chunk_data_stream

MAGIC = b"\x89MCAP0\r\n"


@dataclass
class ChunkInfo:
    """One chunk: file offset, time range (ns), message counts per channel, readable or not."""

    offset: int
    start_ns: int
    end_ns: int
    counts: dict[int, int] = field(default_factory=dict)
    error: str = ""


@dataclass
class McapScan:
    """Result of :func:`scan_mcap`; ``problem`` is '' for a complete, intact, indexed file."""

    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkInfo] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=lambda: defaultdict(int))
    data_end: bool = False
    footer: bool = False
    truncated_at: int | None = None
    not_mcap: str = ""
    lost_orphans: int = 0
    """Messages dropped because their channel record was in an unreadable chunk."""

    @property
    def bad_chunks(self) -> list[ChunkInfo]:
        """Chunks whose data could not be read (CRC, decompression or framing)."""
        return [c for c in self.chunks if c.error]

    @property
    def message_count(self) -> int:
        """Messages in the readable chunks."""
        return sum(self.counts.values())

    @property
    def problem(self) -> str:
        """A one-line description of what is wrong, or '' when the file is sound."""
        if self.size == 0:
            return "the file is empty (0 bytes)"
        if self.not_mcap:
            return self.not_mcap
        if self.bad_chunks:
            bad = self.bad_chunks[0]
            return (f"{len(self.bad_chunks)} corrupted chunk(s), first at byte {bad.offset}: {bad.error}")
        if self.truncated_at is not None and not self.data_end:
            return (f"the file ends at byte {self.truncated_at} without its summary: the writer did not "
                    "finish (killed?) or the file is truncated")
        if not self.footer:
            return "the file has no footer (truncated summary)"
        return ""


def _read_chunk_records(chunk: Chunk, info: ChunkInfo, scan: McapScan,
                        sink: list[tuple[int, int, int, int, bytes]] | None) -> None:
    stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    counts: dict[int, int] = defaultdict(int)
    messages = []
    schemas, channels = {}, {}
    while stream.count < length:
        opcode = stream.read1()
        rec_len = stream.read8()
        if rec_len > length - stream.count:
            raise ValueError("record overruns its chunk")
        body = ReadDataStream(BytesIO(stream.read(rec_len)))
        if opcode == Opcode.SCHEMA:
            s = Schema.read(body)
            schemas[s.id] = s
        elif opcode == Opcode.CHANNEL:
            c = Channel.read(body)
            channels[c.id] = c
        elif opcode == Opcode.MESSAGE:
            m = Message.read(body, rec_len)
            counts[m.channel_id] += 1
            messages.append((m.channel_id, m.log_time, m.publish_time, m.sequence, m.data))
    scan.schemas.update(schemas)
    scan.channels.update(channels)
    info.counts = dict(counts)
    for ch, n in counts.items():
        scan.counts[ch] += n
    if sink is not None:
        sink.extend(messages)


def scan_mcap(path: str | os.PathLike[str], *,
              messages: list[tuple[int, int, int, int, bytes]] | None = None) -> McapScan:
    """Scan ``path``; if ``messages`` is a list, append ``(channel, log_ns, publish_ns, seq, data)``
    of every message of every readable chunk (file order). Raises OSError only if unreadable."""
    path = Path(path)
    with path.open("rb") as f:
        raw = f.read()
    scan = McapScan(path=path, size=len(raw))
    if not raw:
        return scan
    if not raw.startswith(MAGIC):
        scan.not_mcap = f"not an MCAP file (starts with {raw[:8]!r}, expected the MCAP magic)"
        return scan
    pos = len(MAGIC)
    end = len(raw)
    while pos < end:
        if end - pos < 9:
            scan.truncated_at = pos
            break
        opcode = raw[pos]
        (length,) = struct.unpack_from("<Q", raw, pos + 1)
        body_start = pos + 9
        if length > end - body_start:
            scan.truncated_at = pos
            break
        body = raw[body_start:body_start + length]
        stream = ReadDataStream(BytesIO(body))
        try:
            if opcode == Opcode.HEADER:
                scan.header = Header.read(stream)
            elif opcode == Opcode.SCHEMA:
                s = Schema.read(stream)
                scan.schemas[s.id] = s
            elif opcode == Opcode.CHANNEL:
                c = Channel.read(stream)
                scan.channels[c.id] = c
            elif opcode == Opcode.CHUNK:
                chunk = Chunk.read(stream)
                info = ChunkInfo(pos, chunk.message_start_time, chunk.message_end_time)
                scan.chunks.append(info)
                try:
                    _read_chunk_records(chunk, info, scan, messages)
                except Exception as exc:  # any decompression/parse failure marks the chunk bad
                    info.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            elif opcode == Opcode.METADATA:
                scan.metadata.append(Metadata.read(stream))
            elif opcode == Opcode.DATA_END:
                scan.data_end = True
            elif opcode == Opcode.FOOTER:
                Footer.read(stream)
                scan.footer = raw.endswith(MAGIC) and body_start + length == end - len(MAGIC)
                break
        except Exception as exc:  # a record whose body does not parse: framing is lost
            if opcode == Opcode.CHUNK:
                scan.chunks.append(ChunkInfo(pos, 0, 0, error=f"unreadable chunk record: {exc}"))
            scan.truncated_at = pos
            break
        pos = body_start + length
    else:
        scan.truncated_at = pos
    orphans = [ch for ch in scan.counts if ch not in scan.channels]
    for ch in orphans:  # channel defined only in a lost chunk: its messages cannot be interpreted
        scan.lost_orphans += scan.counts.pop(ch)
    if messages is not None and orphans:
        messages[:] = [m for m in messages if m[0] in scan.channels]
    if scan.header is None and not scan.not_mcap:
        scan.not_mcap = "the MCAP file has no header record"
    return scan
