#!/usr/bin/env python3
"""ik_node's CPU per target at 1 kHz, in its own process, beside a bare node; before (6663a62) and after.

Usage: bench/bench_ik_cpu.py [--quick] [--seconds S] [--rate HZ] [--rounds N] [--baseline COMMIT]

Each node under test runs alone in a child process (``--serve KIND``), spun by the same
EventsExecutor loop; this process publishes targets on a small ring around the home pose at
``--rate`` and counts the commands coming back. The child's CPU time (utime + stime from
/proc/<pid>/stat) over the measured window divided by the targets sent is its CPU per target.
Kinds: ``bare`` (plain rclpy: takes the Quaternion, publishes a 3-joint JointState and a
DiagnosticStatus with one KeyValue, no math, no validation: the floor the issue compares against),
``ik`` (this tree's ik_node) and ``ik@COMMIT`` (ik_node of the baseline commit, its packages
extracted by bench/baseline.py). Printed side by side in one run; ratio ik/bare (aim <= 1.2) and
after/before (aim <= 1.1); the same for the round trip target -> command (p50/p99 of the time from
publishing a target to receiving its command on the probe; commands arrive in order, one per target). A second table times ik_node's target callback alone (``_on_target``
called in a loop, no DDS receive, no subscribers), before and after, interleaved. Needs Linux
(/proc). Exits 0.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def serve(kind: str, ns: str) -> None:
    """The node under test, spun until SIGTERM."""
    import rclpy
    from geometry_msgs.msg import Quaternion
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    if kind == "ik":
        from sst_kinematics.nodes.ik_node import IKNode

        node = IKNode("ik_node", namespace=ns)
    else:
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        from sensor_msgs.msg import JointState

        node = Node("bare_node", namespace=ns)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        cmd_pub = node.create_publisher(JointState, "actuator_commands", qos)
        st_pub = node.create_publisher(DiagnosticStatus, "target_status", qos)
        js = JointState(name=["gamma_1", "gamma_2", "gamma_3"])
        st = DiagnosticStatus(name="bare: target", message="accepted", values=[KeyValue(key="kci", value="")])

        def on_target(msg: Quaternion) -> None:
            js.position = [msg.x, msg.y, msg.z]
            js.header.stamp = node.get_clock().now().to_msg()
            cmd_pub.publish(js)
            st.values[0].value = repr(msg.w)
            st_pub.publish(st)

        node.create_subscription(Quaternion, "target_orientation", on_target, qos)
    run_served(node)


def run_served(node) -> None:
    """Spin ``node`` (rclpy initialised) on an EventsExecutor until SIGTERM, after printing ``ready``; shut down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    stop = [False]
    signal.signal(signal.SIGTERM, lambda *a: stop.__setitem__(0, True))
    ex = EventsExecutor()
    ex.add_node(node)
    print("ready", flush=True)
    try:
        while not stop[0]:
            ex.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()


def spawn(script: Path, kind: str, ns: str, commit: str | None, *extra: str) -> subprocess.Popen:
    """``script --serve kind --ns ns *extra`` in a child (``commit``'s packages first on its path), once ready."""
    from baseline import source_roots

    env = os.environ.copy()
    if commit is not None:
        env["PYTHONPATH"] = os.pathsep.join(source_roots(commit) + [env.get("PYTHONPATH", "")])
    child = subprocess.Popen([sys.executable, str(script), "--serve", kind, "--ns", ns, *extra], env=env,
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None and child.stdout.readline().strip() == "ready"
    return child


def reap(child: subprocess.Popen) -> None:
    """SIGTERM the child; kill it if it has not exited 5 s later."""
    child.send_signal(signal.SIGTERM)
    try:
        child.wait(timeout=5.0)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


@contextmanager
def probe_node(name: str, ns: str) -> Iterator[tuple[EventsExecutor, Node, QoSProfile]]:
    """``(executor, node, qos)``: a node ``name`` in ``ns`` in a context of its own on an EventsExecutor (the node
    not yet added: its entities first), and the RELIABLE depth-10 profile of every bench topic; shut down on exit."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    ex = EventsExecutor(context=ctx)
    probe = Node(name, context=ctx, namespace=ns)
    try:
        yield ex, probe, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    finally:
        ex.shutdown(timeout_sec=0.5)
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)


def measure(kind: str, commit: str | None, seconds: float, rate_hz: float, idx: int) -> dict:
    """Start ``kind`` (of ``commit``'s packages for ik) in a child, drive it at ``rate_hz``; its CPU per target."""
    from geometry_msgs.msg import Quaternion
    from sensor_msgs.msg import JointState

    ns = f"/cpu_{kind}_{idx}_{os.getpid()}"
    child = spawn(Path(__file__).resolve(), kind, ns, commit)
    try:
        with probe_node("cpu_probe", ns) as (ex, probe, qos):
            got = [0]
            sent_at: list[float] = []  # perf_counter of each target sent in the measured window
            recv_at: list[tuple[float, tuple]] = []  # ... and the joint positions of each command received

            def on_command(msg: JointState) -> None:
                got[0] += 1
                recv_at.append((time.perf_counter(), tuple(msg.position)))

            probe.create_subscription(JointState, "actuator_commands", on_command, qos)
            pub = probe.create_publisher(Quaternion, "target_orientation", qos)
            ex.add_node(probe)
            from bench_nodes import target_ring

            msgs = target_ring(64, 0.05)
            end = time.monotonic() + 10.0
            while pub.get_subscription_count() < 1 or probe.count_publishers("actuator_commands") < 1:
                ex.spin_once(timeout_sec=0.01)
                if time.monotonic() > end:
                    raise RuntimeError(f"bench: {kind} did not match")

            def send(n: int) -> None:
                sent_at.append(time.perf_counter())
                pub.publish(msgs[n % len(msgs)])

            def drive(duration: float) -> int:
                from bench_nodes import paced

                return paced(ex, send, rate_hz, duration)

            drive(1.0)  # warm-up
            drain = time.perf_counter() + 0.5
            while got[0] < len(sent_at) and time.perf_counter() < drain:
                ex.spin_once(timeout_sec=0.01)
            got[0] = 0
            sent_at.clear()
            recv_at.clear()
            c0 = _cpu_seconds(child.pid)
            t0 = time.perf_counter()
            n = drive(seconds)
            c1 = _cpu_seconds(child.pid)
            wall = time.perf_counter() - t0
            drain = time.perf_counter() + 0.5
            while got[0] < n and time.perf_counter() < drain:
                ex.spin_once(timeout_sec=0.01)
    finally:
        reap(child)
    lat = round_trips(kind, msgs, sent_at, recv_at)
    m = len(lat)
    return {"kind": kind if commit is None else f"{kind}@{commit}", "sent": n, "received": got[0],
            "cpu_us_per_target": (c1 - c0) / max(n, 1) * 1e6, "cpu_fraction": (c1 - c0) / wall,
            "rtt_p50_us": lat[m // 2] if m else math.nan, "rtt_p99_us": lat[min(m - 1, int(0.99 * m))] if m else math.nan}


def round_trips(kind: str, msgs: list, sent_at: list[float], recv_at: list[tuple[float, tuple]]) -> list[float]:
    """Sorted round trips in us: each command matched to its target by content, not by order.

    Target n is ring message n % len(msgs); a command's joint positions identify its ring message
    (bare: the quaternion's x, y, z; ik: gamma of that target by this tree's IK, which the baseline
    reproduces to rounding). It answers the latest target of that message sent before it arrived
    (a message repeats every len(msgs) periods, far longer than a round trip), so a lost or rejected
    command costs one sample, not a shift of every later one.
    """
    import numpy as np

    from sst_kinematics import SSTDesign, ik_scalar

    if kind == "bare":
        expected = np.array([(m.x, m.y, m.z) for m in msgs])
    else:
        design = SSTDesign.isotropic()
        expected = np.array([ik_scalar(design, (m.x, m.y, m.z, m.w)).gamma for m in msgs])
    pending: list[list[float]] = [[] for _ in msgs]
    for n, t in enumerate(sent_at):
        pending[n % len(msgs)].append(t)
    heads = [0] * len(msgs)
    out = []
    for r, pos in recv_at:
        i = int(np.argmin(np.abs(expected - np.asarray(pos)).sum(axis=1)))
        q, h = pending[i], heads[i]
        while h + 1 < len(q) and q[h + 1] <= r:  # an earlier target of this message got no command
            h += 1
        if h < len(q) and q[h] <= r:
            out.append((r - q[h]) * 1e6)
            heads[i] = h + 1
    return sorted(out)


CALLBACK_SNIPPET = """
import json, math, sys, time
sys.path.insert(0, {here!r})
import rclpy
from bench_nodes import target_ring
from sst_kinematics.nodes.ik_node import IKNode
rclpy.init()
node = IKNode("ik_callback_bench")
msgs = target_ring(64, 0.05)
for k in range(500):
    node._on_target(msgs[k % 64])
best = math.inf
for _ in range(5):
    t0 = time.process_time()
    for k in range({n}):
        node._on_target(msgs[k % 64])
    best = min(best, (time.process_time() - t0) / {n} * 1e6)
node.destroy_node()
rclpy.try_shutdown()
print(json.dumps(best))
"""


def callback_cost(before: str, rounds: int, n: int = 2000) -> tuple[list[float], list[float]]:
    """Best-of-5 CPU us per ``_on_target`` call, (before, after) per round, interleaved."""
    from baseline import run

    code = CALLBACK_SNIPPET.format(here=str(HERE), n=n)
    old, new = [], []
    for _ in range(rounds):
        old.append(float(run(before, code)))
        new.append(float(run(None, code)))
    return old, new


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--serve", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--ns", default="", help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=5.0, help="measured seconds per node (default 5)")
    ap.add_argument("--rate", type=float, default=1000.0, help="targets per second (default 1000)")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds per node (default 2)")
    ap.add_argument("--baseline", default=None, help="the 'before' commit (default bench/baseline.py's BASELINE)")
    ap.add_argument("--quick", action="store_true", help="1 s, one round (CI)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seconds, args.rounds = 1.0, 1
    if args.serve:
        serve(args.serve, args.ns)
        return 0
    from baseline import BASELINE

    before = args.baseline or BASELINE
    runs: dict[str, list[dict]] = {}
    idx = 0
    for _ in range(args.rounds):  # interleaved, so drifting machine load hits every node alike
        for kind, commit in (("bare", None), ("ik", before), ("ik", None)):
            r = measure(kind, commit, args.seconds, args.rate, idx)
            idx += 1
            runs.setdefault(r["kind"], []).append(r)
    print(f"CPU per target of the node under test in its own process, {args.rate:.0f} Hz, {args.seconds:g} s x "
          f"{args.rounds} rounds (median of rounds)")
    print(f"{'node':16} {'sent':>7} {'recv':>7} {'CPU us/target':>14} {'CPU':>6} {'RTT p50 us':>11} {'p99 us':>8}")
    med, rtt = {}, {}
    for kind, rs in runs.items():
        med[kind] = statistics.median(r["cpu_us_per_target"] for r in rs)
        rtt[kind] = statistics.median(r["rtt_p50_us"] for r in rs)
        frac = sum(r["cpu_fraction"] for r in rs) / len(rs)
        p99 = statistics.median(r["rtt_p99_us"] for r in rs)
        print(f"{kind:16} {sum(r['sent'] for r in rs):7d} {sum(r['received'] for r in rs):7d} {med[kind]:14.1f} "
              f"{frac:6.2f} {rtt[kind]:11.0f} {p99:8.0f}")
    bare, after, old = med["bare"], med["ik"], med[f"ik@{before}"]
    print(f"CPU per target, ratio ik/bare: after {after / bare:.2f}, before {old / bare:.2f} (aim <= 1.20); "
          f"after/before {after / old:.2f} (aim <= 1.10)")
    print(f"round trip target -> command p50, ratio ik/bare: after {rtt['ik'] / rtt['bare']:.2f}, before "
          f"{rtt[f'ik@{before}'] / rtt['bare']:.2f}; after/before {rtt['ik'] / rtt[f'ik@{before}']:.2f} (aim <= 1.10)")
    old_cb, new_cb = callback_cost(before, args.rounds)
    print(f"ik_node target callback alone (best of 5 x 2000 calls, {args.rounds} interleaved rounds): "
          f"before {min(old_cb):.1f} us, after {min(new_cb):.1f} us, after/before {min(new_cb) / min(old_cb):.2f}")
    if not math.isfinite(after):
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
