"""Write a rosbag2 bag (Jazzy layout): ``<bag>/metadata.yaml`` + ``<bag>/<bag>_0.mcap``.

The MCAP file uses the ``ros2`` profile: one ``ros2msg`` schema per type with the
full nested definition, ``cdr`` channels whose user data holds the offered QoS
profiles (YAML string) and the type hash, messages stored as the serialized CDR
bytes they arrived as (nothing is decoded), chunks compressed with zstd or lz4
and closed after at most ``chunk_duration`` of log time (or wall time, see
:meth:`BagWriter.flush_if_due`), so a killed writer loses at most that much.
:meth:`BagWriter.close` writes the summary, a ``rosbag2`` metadata record and
``metadata.yaml``.

Example::

    with BagWriter("runs/r1") as bag:
        ch = bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        bag.write(ch, serialize_message(msg), log_time_ns=t)
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from importlib.metadata import version as _pkg_version
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from ..msg_definitions import message_definition, split_type, type_description_hash
from .metadata import (
    BagMetadata,
    FileRecord,
    TopicRecord,
    qos_yaml_string,
    write_metadata,
)

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
PROGRESS_FILE = ".sst_record_progress.json"
"""Counts the recorder had received, rewritten while recording, removed by a clean close."""
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def library_identifier() -> str:
    """The MCAP header's ``library`` string."""
    try:
        own = _pkg_version("sst_msgs_py")
    except Exception:  # not installed as a distribution
        own = "dev"
    return f"sst_msgs_py {own} (mcap {_pkg_version('mcap')})"


def storage_file_name(bag_dir: Path) -> str:
    """rosbag2's storage file name for a bag directory: ``<dirname>_0.mcap``."""
    return f"{bag_dir.resolve().name}_0.mcap"


@dataclass
class _Topic:
    record: TopicRecord
    channel_id: int
    sequence: int = 0


class BagWriter:
    """A rosbag2 MCAP bag being written; a context manager (``close`` on exit, even on error).

    Args:
        bag_dir: bag directory to create (must not exist, or be empty).
        compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'`` (per chunk).
        chunk_duration: maximum log-time span of one chunk, s (also the wall-time
            limit of :meth:`flush_if_due`).
        chunk_size: chunk size in bytes (uncompressed) at which a chunk is closed early.
        custom_data: string pairs stored in ``metadata.yaml`` ``custom_data``.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], *, compression: str = "zstd",
                 chunk_duration: float = 1.0, chunk_size: int = 4 * 1024 * 1024,
                 custom_data: dict[str, str] | None = None) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        if not chunk_duration > 0:
            raise ValueError(f"chunk_duration must be > 0 s, got {chunk_duration!r}")
        self.path = Path(bag_dir)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise FileExistsError(f"bag directory {self.path} already exists and is not empty")
        self.path.mkdir(parents=True, exist_ok=True)
        self.file_name = storage_file_name(self.path)
        self.mcap_path = self.path / self.file_name
        self.compression = compression
        self.chunk_duration_ns = int(chunk_duration * 1e9)
        self.custom_data = dict(custom_data or {})
        self._lock = threading.Lock()
        self._stream = open(self.mcap_path, "wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library=library_identifier())
        self._stream.flush()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._chunk_first_ns: int | None = None  # log time of the open chunk's first message
        self._chunk_opened_wall = time.monotonic()
        self._start_ns: int | None = None
        self._end_ns = 0
        self.closed = False
        self.metadata: BagMetadata | None = None

    # -- topics --------------------------------------------------------------------
    def add_topic(self, name: str, msgtype: str, *, offered_qos_profiles: list[dict[str, Any]] | None = None,
                  type_hash: str | None = None, definition: str | None = None) -> int:
        """Register a topic (fully qualified name, ``pkg/msg/Name`` type); returns its channel id.

        The schema is the installed nested ``.msg`` definition unless ``definition``
        is given. A topic already added returns its existing channel (same type required).
        """
        pkg, tname = split_type(msgtype)
        msgtype = f"{pkg}/msg/{tname}"
        with self._lock:
            self._check_open()
            if name in self._topics:
                existing = self._topics[name]
                if existing.record.type != msgtype:
                    raise ValueError(f"topic {name} already recorded as {existing.record.type}, not {msgtype}")
                return existing.channel_id
            if msgtype not in self._schemas:
                text = definition if definition is not None else message_definition(msgtype)
                self._schemas[msgtype] = self._writer.register_schema(msgtype, SCHEMA_ENCODING, text.encode())
            profiles = list(offered_qos_profiles or [])
            thash = type_description_hash(msgtype) if type_hash is None else type_hash
            channel_id = self._writer.register_channel(
                name, MESSAGE_ENCODING, self._schemas[msgtype],
                metadata={"offered_qos_profiles": qos_yaml_string(profiles), "topic_type_hash": thash})
            self._flush_locked()  # the channel record reaches the file at once: a crash cannot orphan the topic
            topic = _Topic(TopicRecord(name, msgtype, profiles, thash), channel_id)
            self._topics[name] = topic
            self._by_channel[channel_id] = topic
            return channel_id

    def channel(self, name: str) -> int | None:
        """Channel id of a registered topic, or None."""
        topic = self._topics.get(name)
        return topic.channel_id if topic else None

    # -- messages ------------------------------------------------------------------
    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message to a channel; times in ns."""
        with self._lock:
            if self.closed:
                raise ValueError(f"bag {self.path} is closed")
            topic = self._by_channel[channel_id]
            first = self._chunk_first_ns
            if first is None:
                self._chunk_first_ns = log_time_ns
                self._chunk_opened_wall = time.monotonic()
            elif log_time_ns - first >= self.chunk_duration_ns or first - log_time_ns >= self.chunk_duration_ns:
                self._flush_locked()
                self._chunk_first_ns = log_time_ns
                self._chunk_opened_wall = time.monotonic()
            seq = topic.sequence
            self._writer.add_message(channel_id, log_time_ns, data,
                                     log_time_ns if publish_time_ns is None else publish_time_ns, sequence=seq)
            topic.sequence = seq + 1  # = the topic's message count
            if log_time_ns > self._end_ns:
                self._end_ns = log_time_ns
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = log_time_ns

    def flush(self) -> None:
        """Close the open chunk and push it to the file (the OS), so a crash after this loses nothing."""
        with self._lock:
            if not self.closed:
                self._flush_locked()

    def flush_if_due(self) -> bool:
        """Flush if the open chunk has messages and has been open ``chunk_duration`` of wall time."""
        with self._lock:
            if self.closed or self._chunk_first_ns is None:
                return False
            if (time.monotonic() - self._chunk_opened_wall) * 1e9 < self.chunk_duration_ns:
                return False
            self._flush_locked()
            return True

    def _flush_locked(self) -> None:
        self._writer.flush()
        self._chunk_first_ns = None  # no message in the open chunk

    def _check_open(self) -> None:
        if self.closed:
            raise ValueError(f"bag {self.path} is closed")

    # -- state ---------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {name: t.sequence for name, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Messages written in total."""
        return sum(t.sequence for t in self._topics.values())

    def write_progress(self, received: dict[str, int]) -> None:
        """Record (atomically) how many messages per topic the recorder has received so far.

        ``sst_bag reindex`` compares these with what it recovers after a crash.
        """
        path = self.path / PROGRESS_FILE
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"received": received, "wall_time": time.time()}))
        os.replace(tmp, path)

    def build_metadata(self) -> BagMetadata:
        """The metadata.yaml content for what has been written so far."""
        start = self._start_ns or 0
        duration = max(0, self._end_ns - start) if self._start_ns is not None else 0
        topics = [TopicRecord(t.record.name, t.record.type, list(t.record.offered_qos_profiles),
                              t.record.type_description_hash, t.sequence)
                  for t in self._topics.values()]
        count = sum(t.message_count for t in topics)
        return BagMetadata(topics=topics, files=[FileRecord(self.file_name, start, duration, count)],
                           starting_time_ns=start, duration_ns=duration,
                           custom_data=self.custom_data or None)

    def close(self) -> BagMetadata:
        """Finish the MCAP (summary, indexes, ``rosbag2`` metadata record) and write metadata.yaml."""
        with self._lock:
            if self.closed:
                assert self.metadata is not None
                return self.metadata
            self._flush_locked()
            metadata = self.build_metadata()
            info = metadata.to_dict()["rosbag2_bagfile_information"]
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": yaml.safe_dump(info, sort_keys=False), "ROS_DISTRO": metadata.ros_distro})
            self._writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            write_metadata(self.path, metadata)
            (self.path / PROGRESS_FILE).unlink(missing_ok=True)
            self.closed = True
            self.metadata = metadata
            return metadata

    def abort(self) -> None:
        """Close the file without a summary (what a crash leaves), for tests and error paths."""
        with self._lock:
            if not self.closed:
                self._stream.close()
                self.closed = True

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

