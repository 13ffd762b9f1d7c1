"""sst_play over real DDS: recorded timing, filter/remap/clock/loop, and refusal of bad bags."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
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
from sst_msgs_py.bag.player import Player
from sst_msgs_py.bag.reader import BagReader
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


def play_timed(bag: Path, *args: str) -> subprocess.Popen:
    """``play`` with the ``sst_play`` logger at debug level: each publish is logged with its lateness."""
    return play(bag, *args, "--ros-args", "--log-level", "sst_play:=debug")


RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
PUBLISHED = re.compile(r"published (\S+) #(\d+) (-?[0-9.]+) ms late")


def sent_at(msg_info) -> float:
    """When the player published a message (s): the DDS source timestamp, its writer's clock at the write. The
    receive time adds the delivery, which is not the player's: under load the first samples, written before the
    subscriber's side of discovery had the writer, come by the reliable protocol's repair, bunched and up to
    0.13 s late (docs/reliability.md, "A suite without reruns")."""
    return msg_info["source_timestamp"] * 1e-9


def reported_lateness_ms(stderr: str, topic: str) -> np.ndarray:
    """The lateness sst_play logged for each publish on ``topic``, in order (ms)."""
    rows = [(int(k), float(ms)) for t, k, ms in PUBLISHED.findall(stderr) if t == topic]
    return np.array([ms for _, ms in sorted(rows)])


class ClockSamples:
    """Pairs (system clock, monotonic clock) taken every 5 ms while the ``with`` block runs.

    DDS stamps a sample with the system clock; the player schedules by the monotonic one. They are
    not the same clock: on this machine the system clock has run 0.5 % fast (stepped 0.5 ms every
    100 ms), which is 5 ms over a one-second replay. :meth:`monotonic` maps system times onto the
    monotonic clock by interpolating the pairs."""

    def __enter__(self) -> ClockSamples:
        self.pairs: list[tuple[float, float]] = [(time.time(), time.monotonic())]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(0.005):
            self.pairs.append((time.time(), time.monotonic()))

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.pairs.append((time.time(), time.monotonic()))

    def monotonic(self, wall: np.ndarray) -> np.ndarray:
        w, m = np.array(self.pairs).T
        assert w[0] <= wall.min() and wall.max() <= w[-1], "a publication outside the sampled interval"
        return np.interp(wall, w, m)


def assert_on_schedule(sent: np.ndarray, schedule: np.ndarray, reported_ms: np.ndarray,
                       clocks: ClockSamples) -> None:
    """Each publication is at ``t_start + schedule`` plus the lateness the player measured for it.

    The publication times are the DDS source timestamps (the system clock, at the write; mapped onto
    the monotonic clock by ``clocks``); the player's lateness is its own ``perf_counter`` at the wake-up
    minus its target. A host stall makes both late together (the player then catches up at once), so
    the test holds on any load. A wrong schedule does not: a player that adds up its sleeps (each
    target from the last publish), skips a gap or plays at another rate is on time by its own targets
    and off the recorded ones, by 14 ms or more here (most of the messages off, in either direction). A
    stall between the wake-up and the write (about 50 us of rclpy) makes a message later than the lateness
    it was logged with, never earlier: up to a tenth may be late so, none early."""
    assert len(reported_ms) == len(sent) == len(schedule)
    assert np.all(reported_ms >= 0.0), reported_ms  # never early
    off = (clocks.monotonic(sent) - schedule) * 1e3 - reported_ms  # t_start (ms) as each publication tells it
    off -= np.median(off)
    assert np.all(off > -3.0) and np.sum(off > 3.0) <= len(off) // 10, np.round(off, 2)


def test_replay_keeps_recorded_timing(node, tmp_path):
    bag = make_bag(tmp_path / "timing", topics=("/timing_a",))
    arrivals: list[tuple[float, float]] = []
    sub = node.create_subscription(Quaternion, "/timing_a", lambda m, info: arrivals.append((sent_at(info), m.z)),
                                   RELIABLE)
    with ClockSamples() as clocks:
        proc = play_timed(bag)
        spin_collect(node, proc)
        out, err = proc.communicate(timeout=10)
    node.destroy_subscription(sub)
    assert proc.returncode == 0, err
    assert [z for _, z in arrivals] == list(range(len(OFFSETS)))
    # the publications follow the recorded offsets, over the 300 ms gap too, and no lateness builds up
    assert_on_schedule(np.array([a for a, _ in arrivals]), OFFSETS, reported_lateness_ms(err, "/timing_a"), clocks)
    assert re.search(r"published 31 messages on 1 topic in [0-9.]+ s \(1 pass\); late median [0-9.]+ ms, "
                     r"max [0-9.]+ ms", out), out


def test_a_stalled_player_catches_up(node, tmp_path):
    """SIGSTOP sst_play for 0.2 s after its first message (what a busy host does to it): every publication,
    the ones due meanwhile too, stays on the recorded schedule plus the lateness the player measured (they
    go out late, nothing after them shifts). That they go out at once, with no wait between them, is a
    statement about the player's waits, checked on its own clock in test_catching_up_waits_for_nothing."""
    bag = make_bag(tmp_path / "stall", topics=("/stall_a",))
    sent: list[float] = []
    sub = node.create_subscription(Quaternion, "/stall_a", lambda m, info: sent.append(sent_at(info)), RELIABLE)
    with ClockSamples() as clocks:
        proc = play_timed(bag)
        executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        deadline = time.monotonic() + 20
        while not sent and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.002)
        executor.remove_node(node)
        proc.send_signal(signal.SIGSTOP)
        time.sleep(0.2)
        proc.send_signal(signal.SIGCONT)
        spin_collect(node, proc)
        out, err = proc.communicate(timeout=10)
    node.destroy_subscription(sub)
    assert proc.returncode == 0, err
    reported = reported_lateness_ms(err, "/stall_a")
    assert len(sent) == len(OFFSETS) and reported.max() > 100.0, reported  # the player saw its stall
    assert_on_schedule(np.array(sent), OFFSETS, reported, clocks)


class VirtualTime:
    """A stand-in for the player's ``time`` module: ``sleep`` advances the clock by exactly its argument, each
    clock read by 1 us (so the player's last-millisecond busy wait ends). Nothing else runs on it: the
    schedule, the waits and a stall are exact, whatever the host does."""

    def __init__(self) -> None:
        self.now = 1000.0

    def perf_counter(self) -> float:
        self.now += 1e-6
        return self.now

    monotonic = perf_counter

    def sleep(self, seconds: float) -> None:
        self.now += max(0.0, seconds)


class StallAfterFirst(BagReader):
    """The bag, with ``stall`` s of virtual time passing between the first message and the second."""

    def __init__(self, path, clock: VirtualTime, stall: float) -> None:
        super().__init__(path)
        self.clock, self.stall = clock, stall

    def messages(self, topics=None):
        it = super().messages(topics)
        yield next(it)
        self.clock.now += self.stall  # the player does not run for this long (a host stall)
        yield from it


def test_catching_up_waits_for_nothing(node, tmp_path, monkeypatch):
    """On a virtual clock, a 0.2 s stall after the first message: each message due during the stall goes out
    at the stall's end with no wait between them (within 0.1 ms), every other one at its recorded time
    (within the 1 ms busy wait); the lateness the player reports is that difference. Expected values from the
    recorded offsets alone: publish_k = max(t0 + offset_k, t0 + 0.2) after the first."""
    from sst_msgs_py.bag import player as player_module

    clock = VirtualTime()
    monkeypatch.setattr(player_module, "time", clock)
    bag = StallAfterFirst(make_bag(tmp_path / "virtual", topics=("/virtual_a",)), clock, 0.2)
    p = Player(node, bag)
    p.prepare()
    published: list[float] = []
    pub = p._publishers["/virtual_a"]
    monkeypatch.setattr(pub, "publish", lambda data: published.append(clock.now))
    t_first_read = clock.now
    stats = p.play(node.context.ok)
    assert stats.message_count == len(OFFSETS) == len(published)
    t0 = published[0]
    assert 0.0 <= t0 - t_first_read < 1e-4
    expected = np.maximum(t0 + OFFSETS, t0 + 0.2)
    expected[0] = t0  # the stall comes after the first
    err = np.array(published) - expected
    due_meanwhile = (OFFSETS > 0.0) & (OFFSETS < 0.2)
    assert due_meanwhile.sum() == 9
    assert np.all(err >= -1e-9) and np.all(err[due_meanwhile] < 1e-4), np.round(err * 1e3, 3)
    assert np.all(err[~due_meanwhile] < 1.1e-3), np.round(err * 1e3, 3)
    np.testing.assert_allclose(stats.lateness, np.array(published) - (t0 + OFFSETS), atol=2e-5)


class SlowFirstRead(BagReader):
    """A bag whose first message takes 1 s to read (a big first chunk on a slow disk)."""

    def messages(self, topics=None):
        time.sleep(1.0)
        yield from super().messages(topics)


def test_the_clock_starts_after_the_first_read(node, tmp_path):
    bag = SlowFirstRead(make_bag(tmp_path / "slow", topics=("/slow_a",)))
    stats = Player(node, bag).play(node.context.ok)
    assert stats.message_count == len(OFFSETS)
    assert stats.lateness[0] < 0.5, stats.lateness[:5]  # 1 s or more if the read were on the schedule


def test_a_context_shut_down_mid_play_ends_it_as_ctrl_c_does(tmp_path):
    """rclpy's SIGINT handler shuts the context down at once, and a publish under way then fails (RCLError)
    before the KeyboardInterrupt is raised (a loaded host widens that window: sst_play exited 1 with a
    traceback). The player takes it as the Ctrl-C: it stops and returns what it published."""
    bag = BagReader(make_bag(tmp_path / "shut", topics=("/shut_a",)))
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("shut_test", context=context)
    try:
        player = Player(n, bag, rate=4.0, loop=True)
        player.prepare()
        shut = threading.Timer(0.5, lambda: rclpy.shutdown(context=context))
        shut.start()
        stats = player.play(lambda: True)  # (never stops by itself: only the failing publish ends it)
        shut.join()
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)
    assert not context.ok() and stats.message_count > 0


def test_rate_filter_remap_clock(node, tmp_path):
    bag = make_bag(tmp_path / "remap", topics=("/rm_a", "/rm_c"))
    got_b, got_c, clocks = [], [], []
    subs = [node.create_subscription(Quaternion, "/rm_b", lambda m, info: got_b.append(sent_at(info)), RELIABLE),
            node.create_subscription(Quaternion, "/rm_c", lambda m: got_c.append(m), RELIABLE),
            node.create_subscription(Clock, "/clock", lambda m, info: clocks.append(
                (m.clock.sec * 10**9 + m.clock.nanosec, sent_at(info))), RELIABLE)]
    with ClockSamples() as wall:
        proc = play_timed(bag, "--rate", "2.0", "--topics", "/rm_a", "--remap", "/rm_a:=/rm_b", "--clock", "50")
        spin_collect(node, proc)
        out, err = proc.communicate(timeout=10)
    for s in subs:
        node.destroy_subscription(s)
    assert proc.returncode == 0, err
    assert len(got_b) == len(OFFSETS) and got_c == []
    # twice as fast (at 1x the last publication would be 0.5 s off)
    reported = reported_lateness_ms(err, "/rm_b")
    assert_on_schedule(np.array(got_b), OFFSETS / 2.0, reported, wall)
    assert_clock_at_rate(clocks, 2.0, 50.0, np.array(got_b), OFFSETS / 2.0, reported, wall)


def test_wait_for_subscribers_waits_for_the_clock_reader_too(node, tmp_path):
    """``--clock`` with ``--wait-for-subscribers``: a /clock reader that comes 1.5 s after the played topic's (the
    bag lasts 1.03 s) still gets the clock from the bag's start, T0 first: the player waited for it as well."""
    bag = make_bag(tmp_path / "clockwait", topics=("/cw_a",))
    got, clocks = [], []
    sub = node.create_subscription(Quaternion, "/cw_a", got.append, RELIABLE)
    proc = play(bag, "--topics", "/cw_a", "--clock", "50")
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    executor.remove_node(node)
    assert got == [], "the player did not wait for the /clock reader"
    clock_sub = node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), RELIABLE)
    spin_collect(node, proc)
    out, err = proc.communicate(timeout=10)
    node.destroy_subscription(sub)
    node.destroy_subscription(clock_sub)
    assert proc.returncode == 0, err
    assert len(got) == len(OFFSETS)
    assert len(clocks) >= 3 and clocks[0] == T0, clocks[:3]


def assert_clock_at_rate(clocks: list[tuple[int, float]], rate: float, hz: float, sent: np.ndarray,
                         schedule: np.ndarray, reported_ms: np.ndarray, wall: ClockSamples) -> None:
    """/clock is the bag time at its write, advancing ``rate`` bag seconds per second, on the messages'
    timeline, at most once per 1 / ``hz`` s. By stamps, not counts: each clock value c (ns) written at w (its
    DDS source timestamp, on the monotonic clock) tells a start w - (c - T0) / rate; the player computes c
    from the time just before the write, so a stall there only makes that start later, never earlier. The
    starts agree with the one the messages tell (``assert_on_schedule``), so a clock at 1x (its starts spread
    over half the replay), one that steps with the messages (late by up to a step) or runs ahead fails."""
    values = np.array([c for c, _ in clocks], dtype=np.int64)
    assert len(values) >= 3 and values[0] == T0, values[:3]  # the bag's start first
    # held there while --wait-for-subscribers waited for every reader to have it: the replay starts at the last
    k = int(np.flatnonzero(values == T0)[-1])
    assert np.all(values[:k + 1] == T0)
    values, clocks = values[k:], clocks[k:]
    assert np.all(np.diff(values) >= 0)  # never backwards
    elapsed = (values - T0) * 1e-9 / rate  # s of replay by each clock value
    starts = (wall.monotonic(np.array([w for _, w in clocks])) - elapsed) * 1e3  # ms
    msg_start = np.median((wall.monotonic(sent) - schedule) * 1e3 - reported_ms)
    off = starts - msg_start
    assert np.all(off > -3.0) and abs(np.median(off)) < 3.0, np.round(off, 2)
    # at most one tick per period of the clock's own timeline (the first, at the start, is extra)
    bins = np.floor(elapsed[1:] * hz + 1e-6).astype(int)
    assert np.all(np.diff(bins) > 0), bins


def test_a_topic_absent_from_the_bag_is_warned_about_and_the_rest_played(node, tmp_path):
    """``--topics A B`` with B not in the bag (as ros2 bag play does): a warning naming B, A played in full."""
    bag = make_bag(tmp_path / "absent", topics=("/ab_a", "/ab_c"))
    got_a, got_c = [], []
    subs = [node.create_subscription(Quaternion, "/ab_a", got_a.append, RELIABLE),
            node.create_subscription(Quaternion, "/ab_c", got_c.append, RELIABLE)]
    proc = play(bag, "--fast", "--topics", "/ab_a", "/ab_nowhere")
    spin_collect(node, proc)
    out, err = proc.communicate(timeout=10)
    for s in subs:
        node.destroy_subscription(s)
    assert proc.returncode == 0, err
    assert "not in the bag, not played: /ab_nowhere" in err, err
    assert [m.z for m in got_a] == [float(k) for k in range(len(OFFSETS))] and got_c == []
    assert f"published {len(OFFSETS)} messages on 1 topic" in out, out
    none = subprocess.run([str(BIN / "sst_play"), str(bag), "--topics", "/ab_nowhere"], capture_output=True,
                          text=True, timeout=60)
    assert none.returncode == 1 and "none of the topics" in none.stderr and "Traceback" not in none.stderr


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
    assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]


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
