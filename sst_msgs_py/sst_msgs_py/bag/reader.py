"""Open a rosbag2 MCAP bag for replay, inspection or plotting, after validating all of it.

:class:`BagReader` accepts a bag directory (``metadata.yaml`` + MCAP) or one
``.mcap`` file. Opening scans the whole file (:mod:`sst_msgs_py.bag.scan`) and
raises a :class:`BagError` subclass with a message saying what is wrong and what
to do (e.g. run ``sst_bag reindex``) for a missing path, a non-bag, an unfinished
recording, a truncated, empty, wrong-format or corrupted file, or metadata that
disagrees with the MCAP. So a caller that opened the bag never meets a bad record
half-way through a replay.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from .metadata import (
    METADATA_FILE,
    BagMetadata,
    BagMetadataError,
    TopicRecord,
    parse_qos_profiles,
    read_metadata,
)
from .scan import McapScan, scan_mcap


class BagError(ValueError):
    """A bag that cannot be read; the message says why and what to do."""


class BagNotFoundError(BagError):
    """The path does not exist."""


class NotABagError(BagError):
    """The path is not a rosbag2 MCAP bag (no metadata.yaml/.mcap, or not MCAP, or not ROS 2)."""


class UnfinishedBagError(BagError):
    """An MCAP without summary/metadata (recorder killed): ``sst_bag reindex`` recovers it."""


class CorruptBagError(BagError):
    """A damaged MCAP (corrupted chunk) or metadata that disagrees with it."""


def reindex_hint(path: Path) -> str:
    """The command that recovers ``path``."""
    return f"run `sst_bag reindex {path}` to recover it up to the last complete chunk"


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic name, log time (ns), publish time (ns), serialized CDR bytes."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def locate_bag(path: str | os.PathLike[str]) -> tuple[Path, Path | None, list[Path]]:
    """``(bag_dir, metadata_file_or_None, mcap_files)`` of a bag directory or an ``.mcap`` file."""
    p = Path(path)
    if not p.exists():
        raise BagNotFoundError(f"{p}: no such file or directory")
    if p.is_dir():
        meta = p / METADATA_FILE
        mcaps = sorted(p.glob("*.mcap"))
        if not meta.exists():
            if mcaps:
                raise UnfinishedBagError(
                    f"{p} has {mcaps[0].name} but no {METADATA_FILE}: the recording was not finalised "
                    f"(recorder killed?); {reindex_hint(p)}")
            raise NotABagError(f"{p} is not a bag directory (no {METADATA_FILE}, no .mcap file)")
        return p, meta, mcaps
    meta = p.parent / METADATA_FILE
    return p.parent, (meta if meta.exists() else None), [p]


class BagReader:
    """A validated rosbag2 MCAP bag (see module docstring). Context manager; cheap to keep open.

    Attributes:
        path: bag directory; files: its MCAP files; topics: TopicRecord per topic (QoS, counts);
        metadata: parsed metadata.yaml or None (single-file bag); start_ns, end_ns: log-time range.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path, meta_path, files = locate_bag(path)
        self.metadata: BagMetadata | None = None
        if meta_path is not None:
            try:
                self.metadata = read_metadata(meta_path.parent)
            except BagMetadataError as exc:
                raise CorruptBagError(f"{meta_path}: {exc}; {reindex_hint(self.path)} (rebuilds it)") from None
            if self.metadata.storage_identifier != "mcap":
                raise NotABagError(
                    f"{self.path}: storage '{self.metadata.storage_identifier}' is not supported (MCAP bags only)")
            if Path(path).is_dir():
                files = [self.path / f for f in self.metadata.relative_file_paths]
        if not files:
            raise NotABagError(f"{self.path}: metadata.yaml lists no storage file")
        for f in files:
            if not f.is_file():
                raise CorruptBagError(f"{self.path}: storage file {f.name} listed in {METADATA_FILE} is missing")
        self.files = files
        self.scans: list[McapScan] = [self._check(scan_mcap(f)) for f in files]
        self.topics = self._topics()
        self._check_counts()
        starts = [c.start_ns for s in self.scans for c in s.chunks if c.counts]
        ends = [c.end_ns for s in self.scans for c in s.chunks if c.counts]
        self.start_ns = min(starts) if starts else 0
        self.end_ns = max(ends) if ends else 0

    def _check(self, scan: McapScan) -> McapScan:
        problem = scan.problem
        name = scan.path
        if scan.size == 0:
            raise CorruptBagError(f"{name}: {problem}; nothing was recorded (or the file was emptied)")
        if scan.not_mcap:
            raise NotABagError(f"{name}: {problem}")
        if scan.header is not None and scan.header.profile != "ros2":
            raise NotABagError(f"{name}: MCAP profile is {scan.header.profile!r}, not 'ros2': not a ROS 2 bag")
        if scan.bad_chunks:
            raise CorruptBagError(f"{name}: {problem}; {reindex_hint(self.path)} (drops the damaged chunks)")
        if problem:
            raise UnfinishedBagError(f"{name}: {problem}; {reindex_hint(self.path)}")
        for ch in scan.channels.values():
            if ch.message_encoding != "cdr":
                raise NotABagError(f"{name}: channel {ch.topic} is encoded {ch.message_encoding!r}, not 'cdr'")
        return scan

    def _topics(self) -> dict[str, TopicRecord]:
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        qos: dict[str, Any] = {}
        hashes: dict[str, str] = {}
        for scan in self.scans:
            for cid, ch in scan.channels.items():
                counts[ch.topic] = counts.get(ch.topic, 0) + scan.counts.get(cid, 0)
                schema = scan.schemas.get(ch.schema_id)
                types[ch.topic] = schema.name if schema else ""
                qos.setdefault(ch.topic, ch.metadata.get("offered_qos_profiles", ""))
                hashes.setdefault(ch.topic, ch.metadata.get("topic_type_hash", ""))
        self._mcap_counts = counts
        if self.metadata is not None:
            return {t.name: t for t in self.metadata.topics}
        return {name: TopicRecord(name, types[name], parse_qos_profiles(qos[name]), hashes[name], counts[name])
                for name in counts}

    def _check_counts(self) -> None:
        if self.metadata is None:
            return
        for name, topic in self.topics.items():
            held = self._mcap_counts.get(name, 0)
            if held != topic.message_count:
                raise CorruptBagError(
                    f"{self.path}: {METADATA_FILE} says {topic.message_count} messages on {name}, the MCAP "
                    f"holds {held}; {reindex_hint(self.path)} (rebuilds {METADATA_FILE})")
        extra = set(self._mcap_counts) - set(self.topics)
        if extra:
            raise CorruptBagError(f"{self.path}: topics {sorted(extra)} are in the MCAP but not in {METADATA_FILE}; "
                                  f"{reindex_hint(self.path)}")

    @property
    def message_count(self) -> int:
        """Messages in the bag."""
        return sum(self._mcap_counts.values())

    @property
    def duration_ns(self) -> int:
        """Log-time span of the bag, ns."""
        return max(0, self.end_ns - self.start_ns)

    @property
    def size_bytes(self) -> int:
        """Total size of the storage files, bytes."""
        return sum(s.size for s in self.scans)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all if None) in log-time order, serialized."""
        wanted = None if topics is None else list(topics)
        for f in self.files:
            with f.open("rb") as stream:
                reader = make_reader(stream)
                for _schema, channel, msg in reader.iter_messages(topics=wanted, log_time_order=True):
                    yield BagMessage(channel.topic, msg.log_time, msg.publish_time, msg.data)

    def decoded_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, log_time_ns, message)`` decoded from the bag's own schemas (mcap-ros2-support)."""
        from mcap_ros2.decoder import DecoderFactory

        wanted = None if topics is None else list(topics)
        for f in self.files:
            with f.open("rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for _s, channel, msg, decoded in reader.iter_decoded_messages(topics=wanted, log_time_order=True):
                    yield channel.topic, msg.log_time, decoded

    def close(self) -> None:
        """Nothing to release (files are opened per iteration); for symmetry with the writer."""

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
