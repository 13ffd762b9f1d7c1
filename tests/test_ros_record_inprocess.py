"""Recorder as a class inside a process (as the bringup uses it): header stamps, regex discovery."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import rclpy
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sst_msgs_py.bag.reader import BagReader
from sst_msgs_py.bag.recorder import Recorder
from sst_msgs_py.testing.ros import RosHarness
from std_msgs.msg import String

pytestmark = pytest.mark.ros


@contextmanager
def recorder_node(name: str, namespace: str) -> Iterator[tuple[Node, Executor]]:
    """``(node, executor)``: the node a test's Recorder runs on, in a private context (:class:`RosHarness`),
    spun by its executor; all shut down on exit."""
    with RosHarness() as ros:
        yield ros.add(rclpy.create_node(name, namespace=namespace, context=ros.context)), ros.executor


def test_inprocess_recorder_header_stamp_and_regex(tmp_path):
    with recorder_node("inproc_rec", "/ip") as (node, executor):
        rec = Recorder(node, tmp_path / "bag", topics=["joint_states"], regex=r"^/ip/extra_\w+$",
                       use_header_stamp=True, discovery_period=0.1)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        js_pub = node.create_publisher(JointState, "joint_states", qos)
        extra_pub = node.create_publisher(String, "/ip/extra_text", qos)
        ignored = node.create_publisher(String, "/ip/other_text", qos)
        deadline = time.monotonic() + 10
        while (js_pub.get_subscription_count() == 0 or extra_pub.get_subscription_count() == 0) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert extra_pub.get_subscription_count() == 1 and ignored.get_subscription_count() == 0
        stamps = []
        for k in range(40):
            msg = JointState(name=["gamma_1"], position=[float(k)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1234 + k, 5_000 * k
            stamps.append((1234 + k) * 10**9 + 5_000 * k)
            js_pub.publish(msg)
            extra_pub.publish(String(data=f"m{k}"))
            ignored.publish(String(data="x"))
            executor.spin_once(timeout_sec=0.001)
        end = time.monotonic() + 5
        while sum(rec.counts.values()) < 80 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        meta = rec.close()
        assert rec.close() is meta  # idempotent
    assert {t.name: t.message_count for t in meta.topics} == {"/ip/joint_states": 40, "/ip/extra_text": 40}
    bag = BagReader(tmp_path / "bag")
    assert bag.topics["/ip/extra_text"].type == "std_msgs/msg/String"
    assert [m.log_time_ns for m in bag.messages(["/ip/joint_states"])] == stamps
    texts = [msg.data for _t, _lt, msg in bag.decoded_messages(["/ip/extra_text"])]
    assert texts == [f"m{k}" for k in range(40)]


def test_exclude_holds_for_topics_discovered_after_the_start(tmp_path):
    """regex + exclude: topics that appear after the recorder started are matched on discovery; one that
    matches the exclude is never subscribed nor recorded, however long it publishes. Ordered without sleeps:
    /dx/skip_a is in the recorder node's graph before /dx/keep_a is created, so the discovery pass that
    subscribes keep_a has seen skip_a too; later passes run while both keep publishing."""
    with recorder_node("excl_rec", "/dx") as (node, executor):
        rec = Recorder(node, tmp_path / "bag", regex=r"^/dx/", exclude=r"skip", discovery_period=0.05)
        assert rec.topics == []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        other = rclpy.create_node("excl_pub", namespace="/dx", context=node.context)
        executor.add_node(other)
        skip = other.create_publisher(String, "/dx/skip_a", qos)
        deadline = time.monotonic() + 10
        while "/dx/skip_a" not in dict(node.get_topic_names_and_types()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert "/dx/skip_a" in dict(node.get_topic_names_and_types())
        keep = other.create_publisher(String, "/dx/keep_a", qos)
        while keep.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert keep.get_subscription_count() == 1
        passes = [0]
        discover = rec._discover

        def counted() -> None:
            passes[0] += 1
            discover()
        timer = node.create_timer(0.05, counted)
        k = 0
        while (passes[0] < 5 or rec.counts.get("/dx/keep_a", 0) < 20) and time.monotonic() < deadline + 10:
            keep.publish(String(data=f"k{k}"))
            skip.publish(String(data=f"s{k}"))
            k += 1
            executor.spin_once(timeout_sec=0.01)
        node.destroy_timer(timer)
        assert passes[0] >= 5, "five more discovery passes while both published"
        assert skip.get_subscription_count() == 0
        meta = rec.close()
    assert [t.name for t in meta.topics] == ["/dx/keep_a"]
    bag = BagReader(tmp_path / "bag")
    assert set(bag.topics) == {"/dx/keep_a"}
    kept = [int(m.data[1:]) for _t, _lt, m in bag.decoded_messages(["/dx/keep_a"])]
    assert len(kept) >= 20 and kept == list(range(kept[0], kept[0] + len(kept)))  # in order, none lost between


def test_subscribed_topic_without_messages_is_listed_with_count_zero(tmp_path):
    """As rosbag2's writer does: a subscribed topic that got no message is in metadata.yaml (count 0) and its
    schema and channel are in the MCAP, so rosbags and mcap list it too."""
    with recorder_node("inproc_rec0", "/ip0") as (node, executor):
        rec = Recorder(node, tmp_path / "bag", topics=["joint_states", "wrench", "target_status"])
        js_pub = node.create_publisher(JointState, "joint_states", QoSProfile(depth=10))
        deadline = time.monotonic() + 10
        while js_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for k in range(5):
            js_pub.publish(JointState(name=["gamma_1"], position=[float(k)]))
        end = time.monotonic() + 5
        while sum(rec.counts.values()) < 5 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        meta = rec.close()
    expected = {"/ip0/joint_states": 5, "/ip0/wrench": 0, "/ip0/target_status": 0}
    assert {t.name: t.message_count for t in meta.topics} == expected
    import yaml
    doc = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in doc["topics_with_message_count"]} == expected
    from mcap.reader import make_reader
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert channels == {"/ip0/joint_states": "sensor_msgs/msg/JointState",
                        "/ip0/wrench": "geometry_msgs/msg/WrenchStamped",
                        "/ip0/target_status": "diagnostic_msgs/msg/DiagnosticStatus"}
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / "bag") as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == expected
