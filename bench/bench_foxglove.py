#!/usr/bin/env python3
"""CPU per loop message with the Foxglove bridge off and on, measured side by side in one run.

Usage: bench/bench_foxglove.py [--quick] [--seconds S] [--rounds N]

One in-process loop on wall time (ik_node, motor_driver_node, fk_node, viz_node; the
simulated drive publishes joint_states at its rate) runs through these phases, in
turn, ``rounds`` times:

* ``off``: no bridge;
* ``idle``: the bridge node, no client (it must cost next to nothing);
* ``client``: a client (another process) subscribed to every channel, default throttle (50 Hz);
* ``unthrottled``: the same client, ``throttle_hz`` 0 (every message forwarded).

Printed per phase: the process's CPU (all threads: executor, the SDK's server threads)
per joint_states message in microseconds (median over rounds), its ratio to ``off``,
and the messages the client received per second. The client's own CPU is not counted
(it is a separate process). On a loaded machine these ratios scatter; so a second part
times the bridge's per-message callback itself (best of 5 x N calls), beside what any
Python subscriber pays to deserialise the same JointState (rclpy ``deserialize_message``):
a message dropped by the throttle, and one forwarded to a subscribed client.
``--quick`` (CI): 1 s phases, one round, fewer calls. Exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(100, 200)))

PHASES = ("off", "idle", "client", "unthrottled")


def run_client(port: int) -> int:
    """Client process: subscribe to every channel, read and count until SIGTERM; print the count."""
    from websockets.sync.client import connect

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    n = 0
    ws = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None, legacy=True)
    ws.recv(timeout=10)
    adv = json.loads(ws.recv(timeout=10))
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": c["id"], "channelId": c["id"]}
                                                             for c in adv["channels"]]}))
    print("subscribed", flush=True)
    while not stop:
        try:
            m = ws.recv(timeout=0.2)
        except TimeoutError:
            continue
        n += isinstance(m, bytes)
    print(n, flush=True)
    close_draining(ws)
    return 0


def close_draining(ws) -> None:
    """Close the connection while reading what is still queued.

    websockets pauses reading the socket once 16 frames wait unread, so a plain close()
    after a backlog never sees the server's close frame and waits its 10 s close_timeout.
    """
    import threading

    from websockets.exceptions import ConnectionClosed

    def drain() -> None:
        try:
            for _ in ws:
                pass
        except ConnectionClosed:
            pass
    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    ws.close()
    reader.join()


def callback_costs(calls: int) -> dict[str, float]:
    """Seconds per call: deserialising a JointState, and the bridge's callback dropping / forwarding it."""
    import threading
    import timeit

    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from sst_bringup.bringup import Bringup
    from sst_bringup.foxglove_bridge_node import FoxgloveBridgeNode
    from websockets.sync.client import connect

    from sst_msgs_py import topics

    js = JointState(name=list(topics.JOINT_NAMES), position=[0.1, 0.2, 0.3], velocity=[0.0] * 3, effort=[0.0] * 3)
    data = serialize_message(js)
    out: dict[str, float] = {}

    def best(fn) -> float:
        return min(timeit.repeat(fn, number=calls, repeat=5)) / calls

    out["deserialize JointState (any Python subscriber)"] = best(lambda: deserialize_message(data, JointState))
    with Bringup(nodes=[]) as b:
        node = FoxgloveBridgeNode("bench_cb", context=b.context, parameter_overrides=[Parameter("port", value=0)])
        b.add_node(node, own=True)
        bridge = node.bridge
        ws = connect(f"ws://127.0.0.1:{bridge.port}", subprotocols=["foxglove.sdk.v1"], max_size=None, legacy=True)
        ws.recv(timeout=10)
        adv = json.loads(ws.recv(timeout=10))
        cid = next(c["id"] for c in adv["channels"] if c["topic"] == "/joint_states")
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": cid}]}))
        stop = threading.Event()

        def drain() -> None:
            while not stop.is_set():
                try:
                    ws.recv(timeout=0.1)
                except TimeoutError:
                    pass
        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
        b.wait_for(lambda: bool(bridge.ros_subscriptions), 10.0, "the subscription")
        f = bridge._forwards["joint_states"]
        callback = bridge._callback(f)
        f.last_ns = time.monotonic_ns() + 10**12  # always within the period: dropped
        out["bridge callback, throttled (dropped)"] = best(lambda: callback(data))
        f.period_ns = 0
        out["bridge callback, forwarded to a client"] = best(lambda: callback(data))
        stop.set()
        reader.join()
        close_draining(ws)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="1 s phases, one round (CI)")
    p.add_argument("--seconds", type=float, default=5.0, help="length of a phase in s")
    p.add_argument("--rounds", type=int, default=3, help="times every phase is run")
    p.add_argument("--client", type=int, default=None, help=argparse.SUPPRESS)
    ns = p.parse_args(argv)
    if ns.client is not None:
        return run_client(ns.client)
    seconds, rounds = (1.0, 1) if ns.quick else (ns.seconds, ns.rounds)

    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from sst_bringup.bringup import Bringup
    from sst_bringup.foxglove_bridge_node import FoxgloveBridgeNode

    from sst_msgs_py import qos

    per_msg: dict[str, list[float]] = {ph: [] for ph in PHASES}
    received: dict[str, list[float]] = {ph: [] for ph in PHASES}
    cores: dict[str, list[float]] = {ph: [] for ph in PHASES}
    with Bringup(nodes=["ik_node", "motor_driver_node", "fk_node", "viz_node"]) as b:
        probe = b.create_node("bench_probe")
        count = [0]
        probe.create_subscription(JointState, "joint_states", lambda _: count.__setitem__(0, count[0] + 1),
                                  qos.RELIABLE, raw=True)
        b.wait_for(lambda: count[0] > 100, 20.0, "the loop")

        def bridge(throttle: float) -> FoxgloveBridgeNode:
            node = FoxgloveBridgeNode(f"bench_bridge_{time.monotonic_ns()}", context=b.context,
                                      parameter_overrides=[Parameter("port", value=0),
                                                           Parameter("throttle_hz", value=throttle)])
            b.add_node(node)
            return node

        def drop(node: FoxgloveBridgeNode) -> None:
            done = []
            b.call_at(time.time(), lambda: (b.executor.remove_node(node), node.destroy_node(), done.append(1)))
            b.wait_for(lambda: bool(done), 10.0, "the bridge to go")

        for _ in range(rounds):
            for phase in PHASES:
                node = client = None
                if phase != "off":
                    node = bridge(0.0 if phase == "unthrottled" else 50.0)
                if phase in ("client", "unthrottled"):
                    client = subprocess.Popen([sys.executable, __file__, "--client", str(node.bridge.port)],
                                              stdout=subprocess.PIPE, text=True)
                    assert client.stdout.readline().strip() == "subscribed"
                    b.wait_for(lambda n=node: len(n.bridge.ros_subscriptions) > 10, 10.0, "the subscriptions")
                time.sleep(0.3)
                c0, n0, t0 = time.process_time(), count[0], time.monotonic()
                time.sleep(seconds)
                cpu, msgs, wall = time.process_time() - c0, count[0] - n0, time.monotonic() - t0
                per_msg[phase].append(1e6 * cpu / max(msgs, 1))
                cores[phase].append(100.0 * cpu / wall)
                if client is not None:
                    client.send_signal(signal.SIGTERM)
                    try:
                        out, _ = client.communicate(timeout=10)
                    except subprocess.TimeoutExpired:
                        client.kill()
                        raise SystemExit(f"the {phase} client did not exit within 10 s of SIGTERM") from None
                    received[phase].append(int(out.split()[-1]) / wall)
                if node is not None:
                    drop(node)
    base = statistics.median(per_msg["off"])
    print(f"CPU of the loop process per joint_states message ({rounds} round(s) of {seconds:g} s per phase; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"{'phase':<12} {'us/msg':>8} {'ratio':>6} {'% core':>7} {'client msgs/s':>14}")
    for phase in PHASES:
        m = statistics.median(per_msg[phase])
        got = f"{statistics.median(received[phase]):.0f}" if received[phase] else "-"
        print(f"{phase:<12} {m:8.1f} {m / base:6.2f} {statistics.median(cores[phase]):7.1f} {got:>14}")
    costs = callback_costs(2000 if ns.quick else 20000)
    ref = costs["deserialize JointState (any Python subscriber)"]
    print("per message, best of 5 (the bridge's own work vs deserialising the message)")
    for what, s in costs.items():
        print(f"{what:<48} {1e6 * s:7.2f} us  {s / ref:5.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
