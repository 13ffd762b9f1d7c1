#!/usr/bin/env python3
"""Recorder throughput before/after, writers side by side, player timing: all in one run.

Usage: bench/bench_recorder.py [--quick] [--seconds S] [--baseline COMMIT]

1. The recorder (a subprocess, over DDS on this host) records the loop's topics
   (targets, wrench, actuator commands, joint states, measured orientation,
   tracking error, deflection: 7 topics) published by this process at 1 kHz each,
   then flat out; once with the recorder of ``--baseline`` (default 6663a62, the
   code before the issue-13 rebuild, from ``bench/baseline.py``) and once with this
   tree's ``sst_record``, alternately, twice each. Printed per run: published vs
   recorded counts (must be equal on the reliable topics), sustained messages/s and
   the recorder's CPU (% of one core and µs per message, from /proc); then the
   after/before ratio of the flat-out sustained rate and of the CPU per message.
2. Writing the same messages to MCAP offline, messages/s: this tree's BagWriter
   (serialized bytes, as the recorder does), the baseline's BagWriter, rosbags'
   rosbag2 Writer (MCAP storage), and plain ``mcap_ros2.writer.Writer`` (encodes each
   message from Python objects).
3. Player timing: a 1 kHz bag replayed by :class:`sst_msgs_py.bag.player.Player`;
   |publish time - recorded offset| per message, p50/p99/max in ms.

``--quick`` (CI): 1 s phases, a few seconds in all. Full run: 60 s at 1 kHz. Exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(100, 200)))

BIN = Path(sys.executable).parent
LOOP = ("target_orientation", "wrench", "actuator_commands", "joint_states", "measured_orientation",
        "tracking_error", "deflection")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s), from /proc (0.0 where /proc is unavailable)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def make_messages():
    """One message per loop topic (rclpy objects) and their serialized bytes."""
    from geometry_msgs.msg import Quaternion, QuaternionStamped, Vector3Stamped, WrenchStamped
    from sensor_msgs.msg import JointState

    from sst_msgs_py import topics

    js = JointState(name=list(topics.JOINT_NAMES), position=[0.1, 0.2, 0.3], velocity=[0.0] * 3, effort=[0.0] * 3)
    js.header.frame_id = topics.BASE_FRAME
    msgs = {"target_orientation": Quaternion(w=1.0), "wrench": WrenchStamped(), "actuator_commands": js,
            "joint_states": js, "measured_orientation": QuaternionStamped(), "tracking_error": Vector3Stamped(),
            "deflection": Vector3Stamped()}
    return msgs


def _publish_phase(pubs: dict, msgs: dict, seconds: float, rate: float | None) -> tuple[dict, float]:
    """Publish every loop topic at ``rate`` Hz (None = flat out) for ``seconds``; (sent counts, duration)."""
    sent = dict.fromkeys(LOOP, 0)
    t0 = time.perf_counter()
    k = 0
    while True:
        now = time.perf_counter()
        if now - t0 >= seconds:
            break
        if rate is not None:
            target = t0 + k / rate
            if now < target:
                time.sleep(max(0.0, target - now - 0.0002))
                continue
        for n in LOOP:
            pubs[n].publish(msgs[n])
            sent[n] += 1
        k += 1
    return sent, time.perf_counter() - t0


RECORDER_MAIN = {"after": "sst_msgs_py.bag.recorder", "before": "sst_msgs_py.recorder_node"}
"""Module of the recorder's ``main`` in this tree and in the baseline commit."""


def recorder_process(side: str, commit: str | None, args: list[str]) -> subprocess.Popen:
    """The recorder of this tree (``side='after'``) or of ``commit`` (``'before'``) as a subprocess."""
    from baseline import source_roots

    env = os.environ.copy()
    env["PYTHONPATH"] = os.pathsep.join(source_roots(commit if side == "before" else None))
    code = f"import sys; from {RECORDER_MAIN[side]} import main; sys.exit(main())"
    return subprocess.Popen([sys.executable, "-c", code, *args], env=env, stdout=subprocess.DEVNULL,
                            stderr=open(os.environ.get("SST_BENCH_LOG", os.devnull), "w"))


def bench_recorder(seconds: float, publisher_depth: int | None = None, catch_up_timeout: float = 60.0,
                   side: str = "after", commit: str | None = None) -> list[dict]:
    """One recorder subprocess (this tree's or ``commit``'s); phases at 1 kHz/topic then flat out."""
    import rclpy
    from sst_msgs_py.bag.reader import BagReader
    from sst_msgs_py.bag.writer import PROGRESS_FILE

    from sst_msgs_py import qos, topics

    tmp = Path(tempfile.mkdtemp(prefix="bench_rec_"))
    ns = f"b{os.getpid()}{side}{random.randint(0, 10**6)}"
    proc = recorder_process(side, commit, ["-o", str(tmp / "bag"), "--ros-args", "-r", f"__ns:=/{ns}"])
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_pub", context=context)
    msgs = make_messages()
    profiles = {n: qos.profile(topics.BY_NAME[n]) for n in LOOP}
    if publisher_depth is not None:  # a deeper publisher history than the contract's (what-if)
        profiles = {n: rclpy.qos.QoSProfile(depth=publisher_depth, reliability=p.reliability, history=p.history,
                                            durability=p.durability) for n, p in profiles.items()}
    pubs = {n: node.create_publisher(type(msgs[n]), f"/{ns}/{n}", profiles[n]) for n in LOOP}
    deadline = time.monotonic() + 20
    while any(p.get_subscription_count() == 0 for p in pubs.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    reliable = [n for n in LOOP if topics.BY_NAME[n].qos == "reliable"]
    progress = tmp / "bag" / PROGRESS_FILE

    def received() -> dict[str, int]:
        """What the recorder says it has received per loop topic (its progress file, rewritten at 10 Hz)."""
        try:
            return {k.rsplit("/", 1)[1]: v for k, v in json.loads(progress.read_text())["received"].items()}
        except (OSError, ValueError, KeyError):
            return {}

    # handshake: probes until the recorder has one on every topic (a reader drops samples of a writer it has
    # not discovered yet), so the counted phases start on a fully matched graph
    end = time.monotonic() + 20
    while not all(received().get(n, 0) >= 1 for n in LOOP) and time.monotonic() < end:
        for n in LOOP:
            pubs[n].publish(msgs[n])
        time.sleep(0.05)
    time.sleep(0.4)
    total = {n: received().get(n, 0) for n in LOOP}
    phases = []
    # phase 1: an offered rate the recorder keeps up with: every reliable message must arrive; CPU per message
    cpu0, w0 = cpu_seconds(proc.pid), time.perf_counter()
    sent, dt = _publish_phase(pubs, msgs, seconds, 1000.0)
    for n in LOOP:
        total[n] += sent[n]
    caught_up = False
    end = time.monotonic() + catch_up_timeout
    while time.monotonic() < end:
        if all(received().get(n, 0) >= total[n] for n in reliable):
            caught_up = True
            break
        time.sleep(0.02)
    cpu1, w1 = cpu_seconds(proc.pid), time.perf_counter()
    got = received()
    phases.append({"label": "1 kHz/topic", "sent": sum(sent.values()), "publish_rate": sum(sent.values()) / dt,
                   "sustained": sum(sent.values()) / (w1 - w0), "lag": (w1 - w0) - dt, "caught_up": caught_up,
                   "cpu": 100.0 * (cpu1 - cpu0) / (w1 - w0),
                   "cpu_us_per_msg": 1e6 * (cpu1 - cpu0) / max(1, sum(sent.values())),
                   "reliable_lost": {n: total[n] - got.get(n, 0) for n in reliable}})
    # phase 2: flat out; the recorder is the bottleneck, its rate = messages it took per second of the phase
    before, cpu0, w0 = received(), cpu_seconds(proc.pid), time.perf_counter()
    sent, dt = _publish_phase(pubs, msgs, seconds, None)
    time.sleep(0.15)  # the progress note lags by up to 0.1 s
    after, cpu1, w1 = received(), cpu_seconds(proc.pid), time.perf_counter()
    took = sum(after.get(n, 0) - before.get(n, 0) for n in LOOP)
    phases.append({"label": "flat out", "sent": sum(sent.values()), "publish_rate": sum(sent.values()) / dt,
                   "sustained": took / (w1 - w0), "lag": 0.0, "caught_up": True,
                   "cpu": 100.0 * (cpu1 - cpu0) / (w1 - w0), "cpu_us_per_msg": 1e6 * (cpu1 - cpu0) / max(1, took)})
    # let the backlog drain (until the counts stop moving) before stopping
    end, last, still = time.monotonic() + catch_up_timeout, -1, time.monotonic()
    while time.monotonic() < end and time.monotonic() - still < 0.5:
        now_count = sum(received().values())
        if now_count != last:
            last, still = now_count, time.monotonic()
        time.sleep(0.05)
    t_stop = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=20)
    stop_s = time.perf_counter() - t_stop
    node.destroy_node()
    rclpy.shutdown(context=context)
    bag = BagReader(tmp / "bag")
    recorded = {name.rsplit("/", 1)[1]: t.message_count for name, t in bag.topics.items()}
    summary = {"stop_s": stop_s, "recorded": sum(recorded.values()), "received": sum(received().values()) if
               progress.exists() else None, "phase1_reliable_lost": phases[0]["reliable_lost"]}
    phases.append(summary)
    shutil.rmtree(tmp, ignore_errors=True)
    return phases


def bench_recorders_together(seconds: float, commit: str, catch_up_timeout: float = 60.0) -> dict[str, dict]:
    """The baseline's and this tree's recorder on the same topics at the same time (same load on both):
    per recorder, messages taken per second and CPU per message, at 1 kHz/topic and flat out."""
    import rclpy
    from sst_msgs_py.bag.writer import PROGRESS_FILE

    from sst_msgs_py import qos, topics

    tmp = Path(tempfile.mkdtemp(prefix="bench_rec2_"))
    ns = f"t{os.getpid()}{random.randint(0, 10**6)}"
    procs = {side: recorder_process(side, commit, ["-o", str(tmp / side), "--ros-args", "-r", f"__ns:=/{ns}",
                                                   "-r", f"__node:=rec_{side}"]) for side in ("before", "after")}
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_pub2", context=context)
    msgs = make_messages()
    pubs = {n: node.create_publisher(type(msgs[n]), f"/{ns}/{n}", qos.profile(topics.BY_NAME[n])) for n in LOOP}

    def received(side: str) -> dict[str, int]:
        try:
            got = json.loads((tmp / side / PROGRESS_FILE).read_text())["received"]
            return {k.rsplit("/", 1)[1]: v for k, v in got.items()}
        except (OSError, ValueError, KeyError):
            return {}

    end = time.monotonic() + 30
    while time.monotonic() < end and not all(received(s).get(n, 0) >= 1 for s in procs for n in LOOP):
        for n in LOOP:
            pubs[n].publish(msgs[n])
        time.sleep(0.05)
    time.sleep(0.4)
    out: dict[str, dict] = {side: {} for side in procs}
    for label, rate in (("1 kHz/topic", 1000.0), ("flat out", None)):
        start = {s: (sum(received(s).values()), cpu_seconds(p.pid)) for s, p in procs.items()}
        w0 = time.perf_counter()
        sent, dt = _publish_phase(pubs, msgs, seconds, rate)
        time.sleep(0.15)
        w1 = time.perf_counter()
        for side, proc in procs.items():
            took = sum(received(side).values()) - start[side][0]
            cpu = cpu_seconds(proc.pid) - start[side][1]
            out[side][label] = {"sent": sum(sent.values()), "rate": took / (w1 - w0),
                                "cpu_us_per_msg": 1e6 * cpu / max(1, took), "cpu": 100.0 * cpu / (w1 - w0)}
        end, last, still = time.monotonic() + catch_up_timeout, -1, time.monotonic()
        while time.monotonic() < end and time.monotonic() - still < 0.5:  # both drain their backlog
            now_count = sum(sum(received(s).values()) for s in procs)
            if now_count != last:
                last, still = now_count, time.monotonic()
            time.sleep(0.05)
    for proc in procs.values():
        proc.send_signal(signal.SIGINT)
    for proc in procs.values():
        proc.wait(timeout=20)
    node.destroy_node()
    rclpy.shutdown(context=context)
    shutil.rmtree(tmp, ignore_errors=True)
    return out


OFFLINE_SNIPPET = """
import json, shutil, sys, tempfile, time
from pathlib import Path
from rclpy.serialization import serialize_message
sys.path.insert(0, {bench!r})
from bench_recorder import LOOP, make_messages
from sst_msgs_py.{writer_module} import BagWriter
from sst_msgs_py.topics import BY_NAME
data = {{name: serialize_message(m) for name, m in make_messages().items()}}
tmp = Path(tempfile.mkdtemp(prefix="bench_off_"))
t0 = time.perf_counter()
with BagWriter(tmp / "bag") as bag:
    chans = {{name: bag.add_topic(f"/{{name}}", BY_NAME[name].type) for name in LOOP}}
    for i in range({n}):
        name = LOOP[i % len(LOOP)]
        bag.write(chans[name], data[name], i * 1000)
rate = {n} / (time.perf_counter() - t0)
shutil.rmtree(tmp, ignore_errors=True)
print(json.dumps(rate))
"""


def bench_bag_writer(n: int, commit: str | None) -> float:
    """Messages/s of the BagWriter of this tree (``commit`` None) or of ``commit``, in a fresh interpreter."""
    from baseline import run

    module = "bag.writer" if commit is None else "bag_writer"
    return float(run(commit, OFFLINE_SNIPPET.format(bench=str(Path(__file__).parent), writer_module=module, n=n)))


def bench_rosbags_writer(n: int) -> float:
    """Messages/s of rosbags' rosbag2 Writer (version 9, MCAP storage) on the same serialized messages."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter
    from sst_msgs_py.msg_definitions import message_definition, type_description_hash
    from sst_msgs_py.topics import BY_NAME

    data = {name: serialize_message(m) for name, m in make_messages().items()}
    tmp = Path(tempfile.mkdtemp(prefix="bench_rosbags_"))
    t0 = time.perf_counter()
    with RosbagsWriter(tmp / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {name: writer.add_connection(f"/{name}", BY_NAME[name].type,
                                             msgdef=message_definition(BY_NAME[name].type),
                                             rihs01=type_description_hash(BY_NAME[name].type)) for name in LOOP}
        for i in range(n):
            name = LOOP[i % len(LOOP)]
            writer.write(conns[name], i * 1000, data[name])
    rate = n / (time.perf_counter() - t0)
    shutil.rmtree(tmp, ignore_errors=True)
    return rate


def bench_offline(n: int) -> dict:
    """Messages/s writing ``n`` loop messages: BagWriter (bytes) vs plain mcap_ros2 Writer (objects)."""
    from mcap_ros2.writer import Writer as Ros2Writer
    from rclpy.serialization import serialize_message
    from sst_msgs_py.bag.writer import BagWriter
    from sst_msgs_py.msg_definitions import message_definition
    from sst_msgs_py.topics import BY_NAME

    msgs = make_messages()
    data = {name: serialize_message(m) for name, m in msgs.items()}
    tmp = Path(tempfile.mkdtemp(prefix="bench_off_"))
    t0 = time.perf_counter()
    with BagWriter(tmp / "ours") as bag:
        chans = {name: bag.add_topic(f"/{name}", BY_NAME[name].type) for name in LOOP}
        for i in range(n):
            name = LOOP[i % len(LOOP)]
            bag.write(chans[name], data[name], i * 1000)
    ours = n / (time.perf_counter() - t0)

    def as_dict(m):
        if hasattr(m, "get_fields_and_field_types"):
            return {f: as_dict(getattr(m, f)) for f in m.get_fields_and_field_types()}
        if isinstance(m, list | tuple) or hasattr(m, "tolist"):
            return [as_dict(x) for x in m]
        return m

    dicts = {name: as_dict(m) for name, m in msgs.items()}
    t0 = time.perf_counter()
    with (tmp / "plain.mcap").open("wb") as f:
        writer = Ros2Writer(f)
        schemas = {name: writer.register_msgdef(BY_NAME[name].type, message_definition(BY_NAME[name].type))
                   for name in LOOP}
        for i in range(n):
            name = LOOP[i % len(LOOP)]
            writer.write_message(f"/{name}", schemas[name], dicts[name], log_time=i * 1000)
        writer.finish()
    plain = n / (time.perf_counter() - t0)
    shutil.rmtree(tmp, ignore_errors=True)
    return {"ours": ours, "plain": plain}


def bench_player(seconds: float) -> dict:
    """Player timing at 1 kHz (in process): lateness of each publish vs its recorded offset, ms."""
    import rclpy
    from geometry_msgs.msg import Quaternion
    from rclpy.serialization import serialize_message
    from sst_msgs_py.bag.player import Player
    from sst_msgs_py.bag.reader import BagReader
    from sst_msgs_py.bag.writer import BagWriter

    tmp = Path(tempfile.mkdtemp(prefix="bench_play_"))
    n = int(1000 * seconds)
    with BagWriter(tmp / "bag") as bag:
        ch = bag.add_topic(f"/bp{os.getpid()}", "geometry_msgs/msg/Quaternion")
        for i in range(n):
            data = serialize_message(Quaternion(x=float(i), w=1.0))[:-8]  # rclpy pads 8 bytes
            bag.write(ch, data, 1_000_000_000 + i * 1_000_000)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_player", context=context)
    player = Player(node, BagReader(tmp / "bag"))
    stats = player.play(context.ok)
    node.destroy_node()
    rclpy.shutdown(context=context)
    shutil.rmtree(tmp, ignore_errors=True)
    late = np.abs(np.asarray(stats.lateness)) * 1e3
    return {"published": stats.message_count, "expected": n, "p50": float(np.percentile(late, 50)),
            "p99": float(np.percentile(late, 99)), "max": float(late.max())}


def print_recording(side: str, phases: list[dict], summary: dict) -> None:
    for r in phases:
        print(f"  {side:6s} {r['label']:12s} published {r['sent']:7d} at {r['publish_rate']:7.0f} msg/s; recorder "
              f"took {r['sustained']:7.0f} msg/s"
              + (f" (caught up {r['lag']:5.2f} s after the publisher{'' if r['caught_up'] else ', NEVER'})"
                 if r["label"] != "flat out" else "")
              + f", CPU {r['cpu']:5.1f} % of a core, {r['cpu_us_per_msg']:5.1f} us/msg")
    lost = sum(summary["phase1_reliable_lost"].values())
    print(f"  {side:6s} reliable messages lost at 1 kHz/topic: {lost}; bag holds {summary['recorded']} messages; "
          f"SIGINT to finalised bag: {summary['stop_s']:.2f} s")


def main(argv: list[str] | None = None) -> int:
    from baseline import BASELINE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 s phases for CI")
    ap.add_argument("--seconds", type=float, help="length of each recording phase (default 20, quick 1)")
    ap.add_argument("--rounds", type=int, help="before/after recorder runs each (default 2, quick 1)")
    ap.add_argument("--baseline", default=BASELINE, help=f"commit measured as 'before' (default {BASELINE})")
    ap.add_argument("--publisher-depth", type=int, help="publisher KEEP_LAST depth (default: the contract QoS)")
    args = ap.parse_args(argv)
    seconds = args.seconds or (1.0 if args.quick else 20.0)
    rounds = args.rounds or (1 if args.quick else 2)
    try:
        depth = args.publisher_depth or "contract QoS"
        print(f"recorder, {len(LOOP)} loop topics, {seconds:g} s per phase, publisher depth {depth}, before = "
              f"{args.baseline}, after = this tree, {rounds} round(s) alternately "
              f"(ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']})")
        flat: dict[str, list[dict]] = {"before": [], "after": []}
        steady: dict[str, list[dict]] = {"before": [], "after": []}
        for _ in range(rounds):
            for side in ("before", "after"):
                *phases, summary = bench_recorder(seconds, args.publisher_depth, 5.0 if args.quick else 60.0,
                                                  side=side, commit=args.baseline)
                print_recording(side, phases, summary)
                steady[side].append(phases[0])
                flat[side].append(phases[1])
        best = {side: max(r["sustained"] for r in runs) for side, runs in flat.items()}
        cpu = {side: min(r["cpu_us_per_msg"] for r in runs) for side, runs in steady.items()}
        print(f"  recorder sustained rate flat out, best of {rounds}: before {best['before']:7.0f} msg/s, after "
              f"{best['after']:7.0f} msg/s, after/before {best['after'] / best['before']:.2f}; CPU per message at "
              f"1 kHz/topic, best of {rounds}: before {cpu['before']:.1f} us, after {cpu['after']:.1f} us, "
              f"after/before {cpu['after'] / cpu['before']:.2f}")
        for k in range(rounds):
            both = bench_recorders_together(seconds, args.baseline, 5.0 if args.quick else 60.0)
            for label in ("1 kHz/topic", "flat out"):
                b, a = both["before"][label], both["after"][label]
                print(f"  together, round {k + 1}, {label:12s}: published {b['sent']:7d}; took before {b['rate']:7.0f} "
                      f"msg/s ({b['cpu_us_per_msg']:5.1f} us/msg), after {a['rate']:7.0f} msg/s "
                      f"({a['cpu_us_per_msg']:5.1f} us/msg); after/before rate {a['rate'] / b['rate']:.2f}, "
                      f"CPU per message {a['cpu_us_per_msg'] / b['cpu_us_per_msg']:.2f}")
        n = 20_000 if args.quick else 200_000
        before_w, after_w = bench_bag_writer(n, args.baseline), bench_bag_writer(n, None)
        rosbags_w = bench_rosbags_writer(n)
        o = bench_offline(n)
        print(f"offline write of {n} loop messages, msg/s: BagWriter after (mcap public API) {after_w:9.0f}, "
              f"before (private chunk builder) {before_w:9.0f}, after/before {after_w / before_w:.2f}; rosbags "
              f"Writer {rosbags_w:9.0f}; plain mcap-ros2-support Writer (objects) {o['plain']:9.0f}, "
              f"BagWriter/plain {o['ours'] / o['plain']:.1f}x")
        p = bench_player(min(seconds, 10.0))
        print(f"player at 1 kHz: published {p['published']}/{p['expected']}, |publish time - recorded offset| "
              f"p50 {p['p50']:.3f} ms  p99 {p['p99']:.3f} ms  max {p['max']:.3f} ms")
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
