"""rosbag2 ``metadata.yaml`` (version 9, as ROS 2 Jazzy writes it): data classes, read, write.

Layout (key order as Jazzy's yaml-cpp emits it)::

    rosbag2_bagfile_information:
      version: 9
      storage_identifier: mcap
      duration: {nanoseconds: N}
      starting_time: {nanoseconds_since_epoch: N}
      message_count: N
      topics_with_message_count:
        - topic_metadata:
            name: /joint_states
            type: sensor_msgs/msg/JointState
            serialization_format: cdr
            offered_qos_profiles:      # v9: a YAML sequence, policies as lower-case names
              - {history: keep_last, depth: 10, reliability: reliable, durability: volatile,
                 deadline: {sec, nsec}, lifespan: {sec, nsec}, liveliness: automatic,
                 liveliness_lease_duration: {sec, nsec}, avoid_ros_namespace_conventions: false}
            type_description_hash: RIHS01_...
          message_count: N
      compression_format: ""           # MCAP compresses its chunks itself
      compression_mode: ""
      relative_file_paths: [<bag>_0.mcap]
      files: [{path, starting_time, duration, message_count}]
      custom_data: {}                  # a map (rosbag2 reads it with as<map>)
      ros_distro: jazzy

(The MCAP channel's ``offered_qos_profiles`` user-data entry is the same list
serialised as a YAML *string*.) Pure Python, no rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

METADATA_FILE = "metadata.yaml"
VERSION = 9
ROS_DISTRO = "jazzy"
INFINITE_NS = 2**63 - 1
"""rmw's infinite duration (``RMW_DURATION_INFINITE``), in ns."""


class BagMetadataError(ValueError):
    """A metadata.yaml that is missing, unreadable or not rosbag2's layout."""


def _time(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_dict(*, history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
             durability: str = "volatile", deadline_ns: int = 0, lifespan_ns: int = 0,
             liveliness: str = "automatic", liveliness_lease_duration_ns: int = 0,
             avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile in v9 form (policy names lower case, durations as sec/nsec)."""
    return {
        "history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
        "deadline": _time(deadline_ns), "lifespan": _time(lifespan_ns), "liveliness": liveliness,
        "liveliness_lease_duration": _time(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def _duration_ns(value: Any) -> int:
    ns = getattr(value, "nanoseconds", value)
    return int(ns)


def qos_dict_from_profile(profile: Any) -> dict[str, Any]:
    """v9 QoS dict from an rclpy ``QoSProfile`` (duck-typed: enum ``.name``, Duration ``.nanoseconds``)."""
    return qos_dict(
        history=profile.history.name.lower(), depth=profile.depth,
        reliability=profile.reliability.name.lower(), durability=profile.durability.name.lower(),
        deadline_ns=_duration_ns(profile.deadline), lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


def qos_yaml_string(profiles: list[dict[str, Any]]) -> str:
    """The profiles as one YAML string (the MCAP channel's ``offered_qos_profiles`` entry)."""
    if not profiles:
        return ""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip()


def parse_qos_profiles(value: Any) -> list[dict[str, Any]]:
    """Offered QoS profiles from metadata or MCAP channel data: a list, a YAML string or empty."""
    if value in (None, ""):
        return []
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise BagMetadataError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    if not isinstance(value, list) or not all(isinstance(p, dict) for p in value):
        raise BagMetadataError("offered_qos_profiles must be a list of QoS profiles")
    return value


@dataclass
class TopicRecord:
    """One topic of a bag: name (fully qualified), ROS type, offered QoS, type hash, count."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0
    serialization_format: str = "cdr"

    def to_dict(self) -> dict[str, Any]:
        """The ``topics_with_message_count`` entry."""
        return {
            "topic_metadata": {
                "name": self.name, "type": self.type, "serialization_format": self.serialization_format,
                "offered_qos_profiles": self.offered_qos_profiles,
                "type_description_hash": self.type_description_hash,
            },
            "message_count": int(self.message_count),
        }


@dataclass
class FileRecord:
    """One storage file of a bag (path relative to the bag directory)."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagMetadata:
    """The content of a rosbag2 ``metadata.yaml``; times in ns since the Unix epoch (or sim time)."""

    topics: list[TopicRecord]
    files: list[FileRecord]
    starting_time_ns: int = 0
    duration_ns: int = 0
    storage_identifier: str = "mcap"
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: dict[str, str] | None = None
    ros_distro: str = ROS_DISTRO
    version: int = VERSION

    @property
    def message_count(self) -> int:
        """Total number of messages over all topics."""
        return sum(t.message_count for t in self.topics)

    @property
    def relative_file_paths(self) -> list[str]:
        """Storage files, relative to the bag directory."""
        return [f.path for f in self.files]

    def to_dict(self) -> dict[str, Any]:
        """The whole document, ``{'rosbag2_bagfile_information': {...}}``, in Jazzy's key order."""
        info = {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": self.message_count,
            "topics_with_message_count": [t.to_dict() for t in self.topics],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": self.relative_file_paths,
            "files": [
                {"path": f.path, "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                 "duration": {"nanoseconds": int(f.duration_ns)}, "message_count": int(f.message_count)}
                for f in self.files
            ],
            "custom_data": dict(self.custom_data or {}),  # yaml-cpp reads a map: never null
            "ros_distro": self.ros_distro,
        }
        return {"rosbag2_bagfile_information": info}

    def to_yaml(self) -> str:
        """The YAML text of ``metadata.yaml``."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    @classmethod
    def from_dict(cls, doc: Any) -> BagMetadata:
        """Parse a loaded ``metadata.yaml`` document; BagMetadataError if it is not rosbag2's layout."""
        try:
            info = doc["rosbag2_bagfile_information"]
            version = int(info["version"])
            if version < 4:
                raise BagMetadataError(f"rosbag2 metadata version {version} is too old (need >= 4)")
            topics = [
                TopicRecord(
                    name=str(t["topic_metadata"]["name"]), type=str(t["topic_metadata"]["type"]),
                    offered_qos_profiles=parse_qos_profiles(t["topic_metadata"].get("offered_qos_profiles")),
                    type_description_hash=str(t["topic_metadata"].get("type_description_hash") or ""),
                    message_count=int(t["message_count"]),
                    serialization_format=str(t["topic_metadata"]["serialization_format"]),
                )
                for t in info.get("topics_with_message_count") or []
            ]
            files = [
                FileRecord(str(f["path"]), int(f["starting_time"]["nanoseconds_since_epoch"]),
                           int(f["duration"]["nanoseconds"]), int(f["message_count"]))
                for f in info.get("files") or []
            ]
            if not files:
                files = [FileRecord(str(p), 0, 0, 0) for p in info.get("relative_file_paths") or []]
            custom = info.get("custom_data")
            return cls(
                topics=topics, files=files,
                starting_time_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(info["duration"]["nanoseconds"]),
                storage_identifier=str(info["storage_identifier"]),
                compression_format=str(info.get("compression_format") or ""),
                compression_mode=str(info.get("compression_mode") or ""),
                custom_data={str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else None,
                ros_distro=str(info.get("ros_distro") or ""),
                version=version,
            )
        except BagMetadataError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise BagMetadataError(f"metadata.yaml is not a rosbag2 bag description ({type(exc).__name__}: {exc})") from None


def read_metadata(bag_dir: str | os.PathLike[str]) -> BagMetadata:
    """Read ``bag_dir/metadata.yaml``; BagMetadataError if missing or invalid."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        text = path.read_text()
    except OSError as exc:
        raise BagMetadataError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagMetadataError(f"{path} is not valid YAML: {exc}") from None
    return BagMetadata.from_dict(doc)


def write_metadata(bag_dir: str | os.PathLike[str], metadata: BagMetadata) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (temporary file, then rename); returns its path."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(metadata.to_yaml())
    os.replace(tmp, path)
    return path
