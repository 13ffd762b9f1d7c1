#!/usr/bin/env python3
"""motor_driver_node's CPU at rate_hz in its own process, beside a bare rclpy drive; before (a commit) and after.

Usage: bench/bench_drive_cpu.py [--quick] [--seconds S] [--rate-hz HZ] [--command-hz HZ] [--rounds N]
                                [--baseline COMMIT]

The drive half of the node path (target -> IK -> drive). Each node runs alone in a child process
(``--serve KIND``) on the same EventsExecutor loop as bench_ik_cpu.py; this process streams
``actuator_commands`` at ``--command-hz`` around the home pose and counts the ``joint_states``. The
child's CPU over the measured window (utime + stime from /proc) is its CPU fraction, and per
``joint_states`` published. Kinds: ``bare`` (plain rclpy, the floor: takes the JointState, a
``rate_hz`` timer publishes a 3-joint JointState with the commanded positions; no model, no checks,
no diagnostics), ``drive`` (this tree's motor_driver_node, the sim backend, autostart) and
``drive@COMMIT`` (motor_driver_node of the baseline commit, extracted by bench/baseline.py). Side by
side in one run, alternating, best of ``--rounds``: ratio drive/bare and after/before. A second table
times the cycle alone (``_tick`` called in a loop, no subscriber), before and after, interleaved.
Needs Linux (/proc). Exits 0.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

BEFORE = "c3e443b"
"""Default 'before': the last commit before the drive interface (issue 22)."""


def serve(kind: str, ns: str, rate_hz: float) -> None:
    """The node under test, spun until SIGTERM."""
    import rclpy
    from bench_ik_cpu import run_served
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    if kind == "drive":
        from sst_kinematics.nodes.motor_driver_node import MotorDriverNode

        node = MotorDriverNode("motor_driver_node", namespace=ns, parameter_overrides=[
            Parameter("rate_hz", value=rate_hz), Parameter("autostart", value=True)])
    else:
        node = Node("bare_drive", namespace=ns)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(JointState, "joint_states", qos)
        js = JointState(name=["gamma_1", "gamma_2", "gamma_3"], position=[0.0] * 3, velocity=[0.0] * 3,
                        effort=[0.0] * 3)
        goal = [0.0, 0.0, 0.0]

        def on_command(msg: JointState) -> None:
            goal[:] = msg.position

        def tick() -> None:
            js.position = goal
            js.header.stamp = node.get_clock().now().to_msg()
            pub.publish(js)

        node.create_subscription(JointState, "actuator_commands", on_command, qos)
        node.create_timer(1.0 / rate_hz, tick)
    run_served(node)


def measure(kind: str, commit: str | None, seconds: float, rate_hz: float, command_hz: float, idx: int) -> dict:
    """Start ``kind`` (of ``commit``'s packages for the drive) in a child, stream commands; its CPU."""
    from bench_ik_cpu import _cpu_seconds, probe_node, reap, spawn
    from bench_nodes import paced
    from sensor_msgs.msg import JointState

    ns = f"/dcpu_{kind}_{idx}_{os.getpid()}"
    child = spawn(Path(__file__).resolve(), kind, ns, commit, "--rate-hz", repr(rate_hz))
    try:
        with probe_node("dcpu_probe", ns) as (ex, probe, qos):
            got = [0]
            probe.create_subscription(JointState, "joint_states", lambda m: got.__setitem__(0, got[0] + 1), qos)
            pub = probe.create_publisher(JointState, "actuator_commands", qos)
            ex.add_node(probe)
            home = 0.9553166181245093  # the isotropic design's home gamma (rad), inside the strokes
            msgs = [JointState(name=["gamma_1", "gamma_2", "gamma_3"],
                               position=[home + 0.02 * math.sin(k / 10 + i) for i in range(3)]) for k in range(64)]
            end = time.monotonic() + 10.0
            while pub.get_subscription_count() < 1 or got[0] < 5:
                ex.spin_once(timeout_sec=0.01)
                if time.monotonic() > end:
                    raise RuntimeError(f"bench: {kind} did not match")

            def stream(duration: float) -> int:
                return paced(ex, lambda n: pub.publish(msgs[n % len(msgs)]), command_hz, duration)

            stream(1.0)  # warm-up
            got[0] = 0
            c0 = _cpu_seconds(child.pid)
            t0 = time.perf_counter()
            stream(seconds)
            c1 = _cpu_seconds(child.pid)
            wall = time.perf_counter() - t0
            received = got[0]
    finally:
        reap(child)
    return {"kind": kind if commit is None else f"{kind}@{commit}", "cpu_fraction": (c1 - c0) / wall,
            "cpu_us_per_state": (c1 - c0) / max(received, 1) * 1e6, "rate_hz": received / wall}


TICK_SNIPPET = """
import json, math, time
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sst_kinematics.nodes.motor_driver_node import MotorDriverNode
rclpy.init()
node = MotorDriverNode("drive_tick_bench", parameter_overrides=[Parameter("autostart", value=True)])
node.destroy_timer(node._timer)
cmd = JointState(name=["gamma_1", "gamma_2", "gamma_3"], position=[0.9, 0.95, 1.0])
node._on_command(cmd)
for _ in range(500):
    node._tick()
best = math.inf
for _ in range(5):
    t0 = time.process_time()
    for k in range({n}):
        if k % 5 == 0:
            node._on_command(cmd)
        node._tick()
    best = min(best, (time.process_time() - t0) / {n} * 1e6)
node.destroy_node()
rclpy.try_shutdown()
print(json.dumps(best))
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--serve", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--ns", default="", help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=5.0, help="measured seconds per node (default 5)")
    ap.add_argument("--rate-hz", type=float, default=500.0, help="the drive's rate_hz (default 500)")
    ap.add_argument("--command-hz", type=float, default=100.0, help="commands per second (default 100)")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds per node (default 2)")
    ap.add_argument("--baseline", default=BEFORE, help=f"the 'before' commit (default {BEFORE})")
    ap.add_argument("--quick", action="store_true", help="1 s, one round (CI)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seconds, args.rounds = 1.0, 1
    if args.serve:
        serve(args.serve, args.ns, args.rate_hz)
        return 0
    import subprocess

    from baseline import checkout, run

    try:
        checkout(args.baseline)
    except subprocess.CalledProcessError:
        print(f"skipped: commit {args.baseline} is not in this clone (a shallow checkout?)")
        return 0
    kinds = [("bare", None), ("drive", args.baseline), ("drive", None)]
    best: dict[str, dict] = {}
    for r in range(args.rounds):
        for i, (kind, commit) in enumerate(kinds):
            m = measure(kind, commit, args.seconds, args.rate_hz, args.command_hz, r * len(kinds) + i)
            if m["kind"] not in best or m["cpu_fraction"] < best[m["kind"]]["cpu_fraction"]:
                best[m["kind"]] = m
    print(f"drive CPU at rate_hz {args.rate_hz:g} Hz, commands at {args.command_hz:g} Hz, best of {args.rounds}"
          f" x {args.seconds:g} s")
    print(f"{'node':<22}{'CPU (core)':>12}{'us / joint_state':>18}{'joint_states/s':>16}")
    for m in best.values():
        print(f"{m['kind']:<22}{m['cpu_fraction']:>12.3f}{m['cpu_us_per_state']:>18.1f}{m['rate_hz']:>16.1f}")
    bare, before, after = best["bare"], best[f"drive@{args.baseline}"], best["drive"]
    print(f"ratio drive/bare (CPU per joint_state): {after['cpu_us_per_state'] / bare['cpu_us_per_state']:.2f}"
          f" (before: {before['cpu_us_per_state'] / bare['cpu_us_per_state']:.2f})")
    print(f"ratio after/before (CPU per joint_state): {after['cpu_us_per_state'] / before['cpu_us_per_state']:.2f}")
    old, new = [], []
    code = TICK_SNIPPET.format(n=2000)
    for _ in range(args.rounds):
        old.append(float(run(args.baseline, code)))
        new.append(float(run(None, code)))
    print(f"one cycle (_tick, a command every 5th), CPU us, best of 5 x 2000, {args.rounds} interleaved rounds:"
          f" before {min(old):.1f}, after {min(new):.1f}, after/before {min(new) / min(old):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
