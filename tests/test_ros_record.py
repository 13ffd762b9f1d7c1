"""sst_record over real DDS: counts equal what was published; SIGINT/SIGTERM finalise; SIGKILL + reindex."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import Quaternion, WrenchStamped
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from sst_msgs_py.bag.reader import BagReader
from sst_msgs_py.bag.scan import scan_mcap
from sst_msgs_py.bag.writer import PROGRESS_FILE
from sst_msgs_py.testing.ros import stop_process, unique_name

from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent
TOPICS = {"/joint_states": (JointState, topics.JOINT_STATES), "/actuator_commands": (JointState, topics.ACTUATOR_COMMANDS),
          "/target_orientation": (Quaternion, topics.TARGET_ORIENTATION), "/wrench": (WrenchStamped, topics.WRENCH)}
RELIABLE_TOPICS = ("/joint_states", "/actuator_commands", "/target_orientation")


@pytest.fixture(scope="module")
def ros_node():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("record_test_publisher", context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def start_recorder(bag: Path, ns: str, *extra: str) -> subprocess.Popen:
    """sst_record in namespace ``/ns`` (a fresh one per test: the ghost of a SIGKILLed recorder stays in
    DDS discovery for its lease duration and would otherwise match the next test's publishers)."""
    return subprocess.Popen([str(BIN / "sst_record"), "-o", str(bag), *extra, "--ros-args", "-r", f"__ns:=/{ns}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def read_progress(bag: Path) -> dict[str, int]:
    """What the recorder says it has received per topic (its progress file, rewritten every 0.1 s)."""
    try:
        return json.loads((bag / PROGRESS_FILE).read_text())["received"]
    except (OSError, ValueError, KeyError):
        return {}


def probe_message(name: str):
    """A handshake probe, told apart from the counted messages by its content (see :func:`is_probe`)."""
    cls = TOPICS[name][0]
    if cls is JointState:
        return JointState(name=["probe"])
    if cls is Quaternion:
        return Quaternion(x=1.0, y=0.0, z=0.0, w=0.0)  # the counted ones have w = 1
    msg = WrenchStamped()
    msg.header.frame_id = "probe"
    return msg


def is_probe(msg) -> bool:
    if isinstance(msg, JointState):
        return list(msg.name) == ["probe"]
    if isinstance(msg, Quaternion):
        return msg.w == 0.0
    return msg.header.frame_id == "probe"


def counted(messages) -> dict[str, list]:
    """Per topic, the counted messages (probes left out) of ``(topic, serialized data)`` pairs, in order; a
    topic is one of :data:`TOPICS` by its last name (``/ns/joint_states`` is ``/joint_states``)."""
    out: dict[str, list] = {}
    for topic, data in messages:
        entry = TOPICS.get("/" + topic.rsplit("/", 1)[1])
        if entry is not None:
            msg = deserialize_message(data, entry[0])
            if not is_probe(msg):
                out.setdefault(topic, []).append(msg)
    return out


def counted_in_bag(bag: Path) -> dict[str, list]:
    return counted((m.topic, m.data) for m in BagReader(bag).messages())


def handshake(pubs: dict, ns: str, bag: Path, proc: subprocess.Popen, timeout: float = 15.0) -> None:
    """Publish probes until the recorder has received one on every topic.

    A publisher sees the subscription as soon as *it* has discovered the reader, but the reader drops
    samples from a writer it has not discovered yet, and a reliable VOLATILE writer then resends only its
    last 10: on a loaded host that end of the match can lag by a second. Once a probe has arrived on a topic
    the reader has matched that writer, so every counted message published after this must arrive. The
    probes still in flight may land later: they are told apart by content, not counted.
    """
    deadline = time.monotonic() + timeout
    while True:
        for name, pub in pubs.items():
            pub.publish(probe_message(name))
        time.sleep(0.05)
        got = read_progress(bag)
        if all(got.get(f"/{ns}{name}", 0) >= 1 for name in pubs):
            return
        assert time.monotonic() < deadline, f"the recorder did not receive every topic: {got}"
        assert proc.poll() is None, proc.communicate()


def publish(node, ns: str, rate_hz: float, duration_s: float, proc: subprocess.Popen, bag: Path,
            kill_after_s: float | None = None, ack_timeout: float = 2.0) -> int:
    """Wait until the recorder has subscribed to every topic and received a probe on each (:func:`handshake`),
    then publish ``rate_hz * duration_s`` counted messages per topic on a schedule (the k-th: stamp.sec = k,
    z = k); returns how many were published, or with ``kill_after_s`` how many before this thread SIGKILLed the
    recorder (at that time into the schedule; the rest are still published)."""
    pubs = {name: node.create_publisher(cls, f"/{ns}{name}", qos.profile(spec)) for name, (cls, spec) in TOPICS.items()}
    deadline = time.monotonic() + 15
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        assert time.monotonic() < deadline, "recorder never subscribed"
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    handshake(pubs, ns, bag, proc)
    n = int(rate_hz * duration_s)
    sent = n
    t0 = time.perf_counter()
    for k in range(n):
        while time.perf_counter() < t0 + k / rate_hz:
            time.sleep(0.0005)
        if kill_after_s is not None and sent == n and time.perf_counter() >= t0 + kill_after_s:
            proc.send_signal(signal.SIGKILL)  # (in this thread: exactly k messages were published before it)
            sent = k
        js = JointState(name=list(topics.JOINT_NAMES), position=[0.001 * k, 0.0, -0.001 * k])
        js.header.stamp.sec = k
        pubs["/joint_states"].publish(js)
        pubs["/actuator_commands"].publish(js)
        pubs["/target_orientation"].publish(Quaternion(x=0.0, y=0.0, z=float(k), w=1.0))
        w = WrenchStamped()
        w.header.stamp.sec = k
        pubs["/wrench"].publish(w)
    for p in pubs.values():
        p.wait_for_all_acked(Duration(seconds=ack_timeout))
        node.destroy_publisher(p)
    return sent


def index(msg) -> int:
    """The counted message's place k in the schedule."""
    return int(msg.z) if isinstance(msg, Quaternion) else msg.header.stamp.sec


def stop(proc: subprocess.Popen, sig: int) -> tuple[float, str]:
    """Signal the recorder; (its own seconds to stop: less what a loaded host made it wait, its stderr)."""
    return stop_process(proc, sig)


@pytest.mark.parametrize("sig,rate,duration", [(signal.SIGINT, 200.0, 5.0), (signal.SIGTERM, 200.0, 1.0)],
                         ids=["sigint-200Hz-5s", "sigterm"])
def test_counts_equal_published_and_signal_finalises(ros_node, tmp_path, sig, rate, duration):
    bag = tmp_path / "run"
    ns = f"t_{int(sig)}"
    proc = start_recorder(bag, ns)
    n = publish(ros_node, ns, rate, duration, proc, bag)
    time.sleep(0.3)
    elapsed, err = stop(proc, sig)
    assert proc.returncode == 0, err
    assert elapsed < 1.5, f"finalising took {elapsed:.2f} s"
    assert "Traceback" not in err
    with Reader(bag) as reader:  # rosbags: metadata.yaml and summary are complete
        counts = {c.topic: 0 for c in reader.connections}
        raw = []
        for conn, _t, data in reader.messages():
            counts[conn.topic] += 1
            raw.append((conn.topic, data))
        meta = {c.topic: c.ext.offered_qos_profiles[0].reliability.name for c in reader.connections}
    mine = counted(raw)
    for name in RELIABLE_TOPICS:  # reliable: exactly what was published, in order
        assert [index(m) for m in mine[f"/{ns}{name}"]] == list(range(n)), name
    # best effort (sensor data QoS): subscribed best effort, nearly everything on localhost, in order
    wrench = [index(m) for m in mine[f"/{ns}/wrench"]]
    assert len(wrench) >= 0.95 * n and wrench == sorted(set(wrench))
    # every contract topic it subscribed is listed, those that got nothing with count 0 (as rosbag2 does)
    assert set(meta) == {f"/{ns}/" + spec.name for spec in topics.ALL_TOPICS if not spec.name.startswith("/")} \
        | {spec.name for spec in topics.ALL_TOPICS if spec.name.startswith("/")}
    assert all(counts[t] == 0 for t in meta if t.removeprefix(f"/{ns}") not in TOPICS and t != "/diagnostics")
    assert meta.pop(f"/{ns}/wrench") == "BEST_EFFORT" and meta.pop(f"/{ns}/tool_imu") == "BEST_EFFORT"
    assert set(meta.values()) == {"RELIABLE"}


def on_disk(bag: Path) -> tuple[int, dict[str, list]]:
    """Messages in the complete chunks of the recorder's MCAP file now: (all, the counted ones per topic)."""
    files = sorted(bag.glob("*.mcap"))
    if not files:
        return 0, {}
    sink: list = []
    scan = scan_mcap(files[0], messages=sink)
    return scan.message_count, counted((scan.channels[ch].topic, data) for ch, _, _, _, data in sink)


def test_sigkill_idle_then_reindex_loses_nothing(ros_node, tmp_path):
    """Idle means idle: only the test's four topics are recorded. By default the recorder also takes
    the global ``/diagnostics`` (its own among them, 1 Hz), so a chunk was nearly always open at the kill
    and a few messages were lost by design (that first-attempt failure needed the reruns)."""
    bag = tmp_path / "killed"
    ns = unique_name("idle_kill")  # fresh per test: the killed recorder's ghost stays in discovery for a while
    proc = start_recorder(bag, ns, "--chunk-duration", "0.5", *(name.lstrip("/") for name in TOPICS))
    n = publish(ros_node, ns, 200.0, 2.5, proc, bag)
    # the kill comes once every counted reliable message is in a closed chunk and everything the recorder has
    # received is on disk (its timer closes a chunk <= chunk duration + one 0.1 s tick after its first message)
    deadline = time.monotonic() + 15.0
    while True:
        got = read_progress(bag)
        total, mine = on_disk(bag)
        if all(len(mine.get(f"/{ns}{name}", [])) == n for name in RELIABLE_TOPICS) and total == sum(got.values()):
            break
        assert time.monotonic() < deadline, (got, total, {t: len(v) for t, v in mine.items()}, n)
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    info = subprocess.run([str(BIN / "sst_bag"), "info", str(bag)], capture_output=True, text=True, timeout=30)
    assert info.returncode != 0 and "sst_bag reindex" in info.stderr and "Traceback" not in info.stderr
    play = subprocess.run([str(BIN / "sst_play"), str(bag)], capture_output=True, text=True, timeout=30)
    assert play.returncode != 0 and "sst_bag reindex" in play.stderr and "Traceback" not in play.stderr
    fix = subprocess.run([str(BIN / "sst_bag"), "reindex", str(bag)], capture_output=True, text=True, timeout=30)
    assert fix.returncode == 0, fix.stderr
    assert "lost 0 messages" in fix.stdout, fix.stdout
    # everything published had been received and flushed before the kill: the reindexed bag holds it, in order
    with Reader(bag) as reader:  # (rosbags: the rebuilt metadata.yaml and summary)
        raw = [(conn.topic, data) for conn, _t, data in reader.messages()]
    mine = counted(raw)
    for name in RELIABLE_TOPICS:
        assert [index(m) for m in mine[f"/{ns}{name}"]] == list(range(n)), name
    assert BagReader(bag).message_count == len(raw)


def test_sigkill_mid_stream_loss_is_bounded_and_reported(ros_node, tmp_path):
    """Kill while publishing at 200 Hz: what is lost is the end of each stream (at most the open chunk, 0.5 s,
    plus one timer period), never a message from the middle, and reindex reports a lower bound of it."""
    bag = tmp_path / "midstream"
    ns = unique_name("mid_kill")  # fresh per test: the killed recorder's ghost stays in discovery for a while
    proc = start_recorder(bag, ns, "--chunk-duration", "0.5", *(name.lstrip("/") for name in TOPICS))
    sent = publish(ros_node, ns, 200.0, 1.8, proc, bag, kill_after_s=1.6, ack_timeout=0.1)
    proc.communicate(timeout=10)
    assert proc.returncode == -signal.SIGKILL and 0 < sent < 360
    fix = subprocess.run([str(BIN / "sst_bag"), "reindex", str(bag)], capture_output=True, text=True, timeout=30)
    assert fix.returncode == 0, fix.stderr
    mine = counted_in_bag(bag)
    true_loss = 0
    for name in TOPICS:
        got = [index(m) for m in mine.get(f"/{ns}{name}", [])]
        if name in RELIABLE_TOPICS:  # a prefix of what was sent before the kill: nothing from the middle
            assert got == list(range(len(got))), name
        else:  # best effort: in order, some may be missing
            assert got == sorted(set(got)), name
        assert not got or got[-1] < sent, (name, got[-1], sent)  # nothing published after the kill
        # at most one chunk (0.5 s) plus one timer period (0.1 s) lost, with slack for a loaded CI host
        assert len(got) >= sent - 200.0 * (0.5 + 0.1 + 0.3), (name, len(got), sent)
        true_loss += sent - len(got)
    reported = int(fix.stdout.split("lost ")[1].split()[0])
    assert 0 <= reported <= true_loss, (reported, true_loss)  # a lower bound of the real loss, never more
