"""Damaged bags given to every bag tool: a clear error naming the problem, non-zero exit, no traceback,
never a partial replay; ``sst_bag reindex`` where it can help.

tests/test_ros_play.py covers a missing path, a non-bag directory, a zero-byte MCAP without metadata,
a text file, a truncated / killed bag, a corrupted *last* chunk and an unknown type for sst_play and
sst_bag info; this covers the damage those leave out (and sst_bag plot), checks with a subscriber that
nothing at all is published, and that reindex recovers what it can and says what was lost.
"""

from __future__ import annotations

import os
import shutil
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
from sst_msgs_py.bag.metadata import qos_dict
from sst_msgs_py.bag.writer import BagWriter

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent
TS = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_765_000_000_000_000_000
N = 40  # messages per bag, 25 ms apart, chunks of 0.25 s: 4 chunks
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)


def _quat(z: float) -> bytes:
    msg = TS.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=z, w=1.0)
    return bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/Quaternion"))  # serialised by rosbags, not our code


def make_bag(path: Path, topic: str) -> Path:
    with BagWriter(path, chunk_duration=0.25) as bag:
        ch = bag.add_topic(topic, "geometry_msgs/msg/Quaternion", offered_qos_profiles=[qos_dict(depth=10)])
        for k in range(N):
            bag.write(ch, _quat(float(k)), T0 + int(k * 0.025e9))
    return path


def _mcap(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def _corrupt_first_chunk(bag: Path) -> None:
    f = _mcap(bag)
    with f.open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) >= 3
    data = bytearray(f.read_bytes())
    start = chunks[0].chunk_start_offset
    for k in range(start + 60, start + 80):
        data[k] ^= 0xA5
    f.write_bytes(bytes(data))


def _damage(case: str, bag: Path) -> None:
    meta = bag / "metadata.yaml"
    if case == "empty directory":
        shutil.rmtree(bag)
        bag.mkdir()
    elif case == "zero-byte mcap with metadata":
        _mcap(bag).write_bytes(b"")
    elif case == "metadata not YAML":
        meta.write_text("rosbag2_bagfile_information: [unclosed\n")
    elif case == "mcap listed but missing":
        _mcap(bag).unlink()
    elif case == "corrupted first chunk":
        _corrupt_first_chunk(bag)
    elif case == "truncated with metadata":  # an interrupted copy of a finished bag
        data = _mcap(bag).read_bytes()
        _mcap(bag).write_bytes(data[: len(data) // 2])
    elif case == "magic then garbage":
        data = _mcap(bag).read_bytes()
        _mcap(bag).write_bytes(data[:8] + np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    elif case == "sqlite3 storage":
        meta.write_text(meta.read_text().replace("storage_identifier: mcap", "storage_identifier: sqlite3"))
    else:
        raise AssertionError(case)


CASES = {  # case: what the message must name
    "empty directory": "not a bag directory",
    "zero-byte mcap with metadata": "empty",
    "metadata not YAML": "not valid YAML",
    "mcap listed but missing": "missing",
    "corrupted first chunk": "corrupted chunk",
    "truncated with metadata": "sst_bag reindex",
    "magic then garbage": "no header",
    "sqlite3 storage": "not supported",
}
HELPS = {"metadata not YAML", "corrupted first chunk", "truncated with metadata"}
"""Cases whose message must point at ``sst_bag reindex``."""


def _topic(case: str) -> str:
    return "/bad_" + "".join(c if c.isalnum() else "_" for c in case)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("badbags")
    out = {}
    for case in CASES:
        bag = make_bag(root / _topic(case).strip("/"), _topic(case))
        _damage(case, bag)
        out[case] = bag
    out["good"] = make_bag(root / "good", "/bad_control")
    return out


@pytest.fixture(scope="module")
def runs(bags, tmp_path_factory):
    """Every tool on every damaged bag, all at once, while a subscriber listens on every bag's topic."""
    png = tmp_path_factory.mktemp("png")
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bad_bag_listener", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    heard: dict[str, int] = {}
    for case in [*CASES, "good"]:
        topic = "/bad_control" if case == "good" else _topic(case)
        heard[case] = 0
        node.create_subscription(Quaternion, topic, lambda _m, c=case: heard.__setitem__(c, heard[c] + 1),
                                 DEEP)
    procs = {}
    for case, bag in bags.items():
        procs[(case, "play")] = [str(BIN / "sst_play"), str(bag), "--fast", "--wait-for-subscribers", "10"]
        if case != "good":
            procs[(case, "info")] = [str(BIN / "sst_bag"), "info", str(bag)]
            procs[(case, "plot")] = [str(BIN / "sst_bag"), "plot", str(bag), "-o", str(png / f"{len(procs)}.png")]
    started = {k: subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   env=os.environ.copy()) for k, cmd in procs.items()}
    deadline = time.monotonic() + 60
    while any(p.poll() is None for p in started.values()) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    results = {}
    for key, p in started.items():
        if p.poll() is None:
            p.kill()
        out, err = p.communicate(timeout=10)
        results[key] = (p.returncode, out, err)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return results, heard


def test_control_the_good_bag_plays_to_the_listener(runs):
    results, heard = runs
    assert results[("good", "play")][0] == 0, results[("good", "play")]
    assert heard["good"] == N  # so the listener would have heard a damaged bag's messages too


@pytest.mark.parametrize("tool", ["play", "info", "plot"])
@pytest.mark.parametrize("case", list(CASES))
def test_damaged_bag_is_refused_clearly(runs, case, tool):
    results, heard = runs
    status, out, err = results[(case, tool)]
    assert status != 0, (out, err)
    assert "Traceback" not in err, err
    assert CASES[case] in err, err
    if case in HELPS:
        assert "sst_bag reindex" in err, err
    if tool == "play":
        assert heard[case] == 0, f"{heard[case]} messages of a damaged bag were published"
        assert "published" not in out


def _reindex(bag: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "sst_bag"), "reindex", str(bag)], capture_output=True, text=True, timeout=60)


def test_reindex_rebuilds_unreadable_metadata_and_loses_nothing(bags, tmp_path):
    bag = shutil.copytree(bags["metadata not YAML"], tmp_path / "meta")
    fix = _reindex(bag)
    assert fix.returncode == 0, fix.stderr
    assert f"recovered {N} messages" in fix.stdout and "nothing lost" in fix.stdout
    info = subprocess.run([str(BIN / "sst_bag"), "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and str(N) in info.stdout, info.stderr


def _recovered_after_corrupt_chunk(bags, tmp_path) -> tuple[subprocess.CompletedProcess, int]:
    bag = shutil.copytree(bags["corrupted first chunk"], tmp_path / "corrupt")
    fix = _reindex(bag)
    assert fix.returncode == 0, fix.stderr
    recovered = int(fix.stdout.split("recovered ")[1].split()[0])
    from rosbags.rosbag2 import Reader  # an independent reader of the recovered bag
    with Reader(bag) as reader:
        zs = [TS.deserialize_cdr(raw, "geometry_msgs/msg/Quaternion").z for _c, _t, raw in reader.messages()]
    assert len(zs) == recovered and 0 < recovered < N
    assert zs == sorted(zs) and set(zs) <= {float(k) for k in range(N)}  # intact messages, in order
    return fix, recovered


def test_reindex_drops_a_corrupted_chunk_and_keeps_the_rest(bags, tmp_path):
    fix, _ = _recovered_after_corrupt_chunk(bags, tmp_path)
    assert "dropped 1 corrupted chunk" in fix.stdout


def test_reindex_reports_how_many_a_corrupted_chunk_lost(bags, tmp_path):
    fix, recovered = _recovered_after_corrupt_chunk(bags, tmp_path)
    assert f"lost {N - recovered} messages" in fix.stdout, fix.stdout
