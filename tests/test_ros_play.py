"""sst_play over real DDS: recorded timing, filter/remap/clock/loop, and refusal of bad bags."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Quaternion
from mcap.reader import make_reader
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sst_msgs_py.bag.metadata import qos_dict
from sst_msgs_py.bag.writer import BagWriter

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
TS = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_700_000_000_000_000_000
# recorded log-time offsets (s): 20 ms steps, then a 300 ms gap, then 50 ms steps
OFFSETS = np.concatenate([np.arange(25) * 0.02, 0.78 + np.arange(6) * 0.05])


def quat(z: float) -> bytes:
    return bytes(TS.serialize_cdr(TS.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=z, w=1.0),
                                  "geometry_msgs/msg/Quaternion"))


def make_bag(path: Path, topics=("/a", "/c"), extra_type: str | None = None) -> Path:
    with BagWriter(path, chunk_duration=0.25) as bag:
        chans = {t: bag.add_topic(t, "geometry_msgs/msg/Quaternion", offered_qos_profiles=[qos_dict(depth=10)])
                 for t in topics}
        if extra_type:
            bag.add_topic("/tf", extra_type, offered_qos_profiles=[qos_dict()])
        for k, off in enumerate(OFFSETS):
            for j, t in enumerate(topics):
                bag.write(chans[t], quat(float(k)), T0 + int(off * 1e9) + j)
        if extra_type:
            tf = TS.types["tf2_msgs/msg/TFMessage"](transforms=[])
            bag.write(bag.channel("/tf"), bytes(TS.serialize_cdr(tf, extra_type)), T0 + 5)
    return path


@pytest.fixture(scope="module")
def node():
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("play_test", context=context)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


def spin_collect(node, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.002)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.remove_node(node)


def play(bag: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "sst_play"), str(bag), "--wait-for-subscribers", "10", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())


RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def sent_at(msg_info) -> float:
    """When the player published a message (s): the DDS source timestamp, its writer's clock at the write. The
    receive time adds the delivery, which is not the player's: under load the first samples, written before the
    subscriber's side of discovery had the writer, come by the reliable protocol's repair, bunched and up to
    0.13 s late (docs/reliability.md, "A suite without reruns")."""
    return msg_info["source_timestamp"] * 1e-9


def lateness_ms(sent: np.ndarray, schedule: np.ndarray) -> np.ndarray:
    """How late each publication is against ``t_start + schedule`` (ms), ``t_start`` the latest start the
    publications allow (the least late one on time). A player that schedules against its start is late by each
    message's own wake-up latency; one that adds up its sleeps, skips a gap or plays at another rate drifts."""
    r = sent - schedule
    return (r - r.min()) * 1e3


def test_replay_keeps_recorded_timing(node, tmp_path):
    bag = make_bag(tmp_path / "timing", topics=("/timing_a",))
    arrivals: list[tuple[float, float]] = []
    sub = node.create_subscription(Quaternion, "/timing_a", lambda m, info: arrivals.append((sent_at(info), m.z)),
                                   RELIABLE)
    proc = play(bag)
    spin_collect(node, proc)
    out, err = proc.communicate(timeout=10)
    node.destroy_subscription(sub)
    assert proc.returncode == 0, err
    assert [z for _, z in arrivals] == list(range(len(OFFSETS)))
    t = np.array([a for a, _ in arrivals])
    # the intervals between publications follow the recorded ones, and no lateness builds up over the replay
    # (nor over the 300 ms gap): each publication is late only by its own wake-up, which a loaded host may make
    # tens of ms for one message, not for most
    err_ms = np.abs(np.diff(t) - np.diff(OFFSETS)) * 1e3
    late = lateness_ms(t, OFFSETS)
    assert np.median(err_ms) < 5.0, err_ms
    assert np.median(late) < 5.0 and np.median(late[-10:]) < 5.0, late


def test_rate_filter_remap_clock(node, tmp_path):
    bag = make_bag(tmp_path / "remap", topics=("/rm_a", "/rm_c"))
    got_b, got_c, clocks = [], [], []
    subs = [node.create_subscription(Quaternion, "/rm_b", lambda m, info: got_b.append(sent_at(info)), RELIABLE),
            node.create_subscription(Quaternion, "/rm_c", lambda m: got_c.append(m), RELIABLE),
            node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                     10)]
    proc = play(bag, "--rate", "2.0", "--topics", "/rm_a", "--remap", "/rm_a:=/rm_b", "--clock", "50")
    spin_collect(node, proc)
    out, err = proc.communicate(timeout=10)
    for s in subs:
        node.destroy_subscription(s)
    assert proc.returncode == 0, err
    assert len(got_b) == len(OFFSETS) and got_c == []
    late = lateness_ms(np.array(got_b), OFFSETS / 2.0)  # twice as fast (1x: the last one 0.5 s late)
    assert np.median(late) < 5.0 and np.median(late[-10:]) < 5.0, late
    assert len(clocks) >= 10
    assert T0 <= min(clocks) and max(clocks) <= T0 + int(OFFSETS[-1] * 1e9) + 100_000_000
    assert clocks == sorted(clocks)


def test_loop_until_sigint(node, tmp_path):
    bag = make_bag(tmp_path / "loop", topics=("/loop_a",))
    got = []
    sub = node.create_subscription(Quaternion, "/loop_a", lambda m: got.append(m.z), RELIABLE)
    proc = play(bag, "--loop", "--rate", "4.0")
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + 20
    while len(got) < int(1.5 * len(OFFSETS)) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=10)
    executor.remove_node(node)
    node.destroy_subscription(sub)
    assert len(got) >= int(1.5 * len(OFFSETS))
    assert got[len(OFFSETS)] == 0.0  # the second pass starts again at the first message
    assert proc.returncode == 0 and "Traceback" not in err


def _truncate(src: Path, dst: Path) -> Path:
    """Cut the MCAP in the middle of its last chunk (what SIGKILL of a writer leaves)."""
    shutil.copytree(src, dst)
    f = next(dst.glob("*.mcap"))
    with f.open("rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[-1]
    f.write_bytes(f.read_bytes()[: chunk.chunk_start_offset + 20])
    return dst


def _corrupt_chunk(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    f = next(dst.glob("*.mcap"))
    with f.open("rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[-1]
    data = bytearray(f.read_bytes())
    for k in range(chunk.chunk_start_offset + 50, chunk.chunk_start_offset + 70):
        data[k] ^= 0xA5
    f.write_bytes(bytes(data))
    return dst


def test_bad_bags_are_refused_without_traceback(tmp_path):
    good = make_bag(tmp_path / "good")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "empty_0.mcap").write_bytes(b"")
    (tmp_path / "sqlite").mkdir()
    (tmp_path / "sqlite" / "x.db3").write_bytes(b"SQLite format 3\x00" + bytes(100))
    (tmp_path / "text.mcap").write_text("definitely not mcap\n")
    killed = _truncate(good, tmp_path / "killed")
    (killed / "metadata.yaml").unlink()
    cases = {
        "missing": (tmp_path / "nope", "no such file"),
        "not a bag": (tmp_path / "sqlite", "not a bag"),
        "empty": (tmp_path / "empty", "sst_bag reindex"),  # no metadata: unfinished
        "wrong format": (tmp_path / "text.mcap", "not an MCAP file"),
        "truncated": (_truncate(good, tmp_path / "trunc"), "sst_bag reindex"),
        "corrupted chunk": (_corrupt_chunk(good, tmp_path / "corrupt"), "corrupted chunk"),
        "killed": (killed, "sst_bag reindex"),
        "unknown type": (make_bag(tmp_path / "tf", extra_type="tf2_msgs/msg/TFMessage"), "tf2_msgs"),
    }
    procs = {name: subprocess.Popen([str(BIN / "sst_play"), str(path)], stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True) for name, (path, _) in cases.items()}
    infos = {name: subprocess.Popen([str(BIN / "sst_bag"), "info", str(path)], stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
             for name, (path, _) in cases.items() if name != "unknown type"}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=30)
        assert proc.returncode != 0, name
        assert "Traceback" not in err and cases[name][1] in err, (name, err)
        assert "published" not in out, name  # nothing was played
    for name, proc in infos.items():
        out, err = proc.communicate(timeout=30)
        assert proc.returncode != 0 and "Traceback" not in err and cases[name][1] in err, (name, err)


def test_recovered_bag_plays(node, tmp_path):
    """A killed recording, reindexed, plays every recovered message."""
    good = make_bag(tmp_path / "orig", topics=("/rec_a",))
    bag = _truncate(good, tmp_path / "rec")
    (bag / "metadata.yaml").unlink()
    fix = subprocess.run([str(BIN / "sst_bag"), "reindex", str(bag)], capture_output=True, text=True, timeout=30)
    assert fix.returncode == 0, fix.stderr
    recovered = int(fix.stdout.split("recovered ")[1].split()[0])
    assert 0 < recovered < len(OFFSETS)
    got = []
    sub = node.create_subscription(Quaternion, "/rec_a", lambda m: got.append(m.z), RELIABLE)
    proc = play(bag, "--fast")
    spin_collect(node, proc)
    out, err = proc.communicate(timeout=10)
    node.destroy_subscription(sub)
    assert proc.returncode == 0, err
    assert got == [float(k) for k in range(recovered)]
