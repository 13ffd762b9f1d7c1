"""Shared helpers of the bag tests: messages serialised by rosbags (independent of our code)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore
from sst_msgs_py.bag.metadata import qos_dict
from sst_msgs_py.bag.writer import BagWriter

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_765_000_000_000_000_000


def joint_state(i: int, prefix: str = "gamma"):
    """A JointState with three joints and distinct values per ``i`` (rosbags message object)."""
    t = TYPESTORE.types
    stamp = t["builtin_interfaces/msg/Time"](sec=1000 + i // 100, nanosec=(i % 100) * 10_000_000)
    return t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="sst_base"),
        name=[f"{prefix}_{k}" for k in (1, 2, 3)],
        position=np.array([0.01 * i, -0.02 * i, 0.5 + i], dtype=np.float64),
        velocity=np.array([], dtype=np.float64), effort=np.array([1.0, 2.0, 3.0 * i], dtype=np.float64))


def vector3_stamped(i: int):
    """A Vector3Stamped with distinct values per ``i``."""
    t = TYPESTORE.types
    stamp = t["builtin_interfaces/msg/Time"](sec=1000 + i // 100, nanosec=(i % 100) * 10_000_000)
    return t["geometry_msgs/msg/Vector3Stamped"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="sst_base"),
        vector=t["geometry_msgs/msg/Vector3"](x=1e-3 * i, y=-2e-3 * i, z=3e-4))


def quaternion(i: int):
    """A geometry_msgs Quaternion (not normalised on purpose: the bag must not care)."""
    return TYPESTORE.types["geometry_msgs/msg/Quaternion"](x=0.1 * i, y=0.0, z=-0.5, w=1.0)


def cdr(msg, msgtype: str) -> bytes:
    """Serialise with rosbags."""
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype))


TOPICS = {
    "/joint_states": ("sensor_msgs/msg/JointState", joint_state),
    "/actuator_commands": ("sensor_msgs/msg/JointState", joint_state),
    "/deflection": ("geometry_msgs/msg/Vector3Stamped", vector3_stamped),
    "/target_orientation": ("geometry_msgs/msg/Quaternion", quaternion),
}


def write_sample_bag(bag_dir: Path, n: int = 250, period_ns: int = 10_000_000, **kwargs) -> dict:
    """Write ``n`` messages per topic of TOPICS at ``period_ns``; returns {topic: [(t, msg), ...]}."""
    written: dict[str, list] = {name: [] for name in TOPICS}
    with BagWriter(bag_dir, **kwargs) as bag:
        channels = {name: bag.add_topic(name, typ, offered_qos_profiles=[qos_dict(depth=10)])
                    for name, (typ, _) in TOPICS.items()}
        for i in range(n):
            for k, (name, (typ, make)) in enumerate(TOPICS.items()):
                msg = make(i)
                t = T0 + i * period_ns + k
                bag.write(channels[name], cdr(msg, typ), t)
                written[name].append((t, msg))
    return written
