"""Isolation: two concurrent runs on different ROS_DOMAIN_IDs never see each other; discovery stays on this host.

Two ``sst_bringup`` processes run the same device (same namespace, same topics) on domains A and B;
probes on A, B and an unused domain C count what they see. One run is started without
ROS_AUTOMATIC_DISCOVERY_RANGE in its environment and must put itself on LOCALHOST.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from sensor_msgs.msg import JointState

from sst_msgs_py import qos

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent
NS = "iso"
A = 101 + os.getpid() % 40
B, C = A + 40, A + 80


def bringup(domain: int, keep_env_range: bool) -> subprocess.Popen:
    env = os.environ.copy()
    env["ROS_DOMAIN_ID"] = str(domain)
    if not keep_env_range:
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    return subprocess.Popen([str(BIN / "sst_bringup"), "--no-record", "--namespace", NS, "--without", "viz_node"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


class Probe:
    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(f"iso_probe_{domain}", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.js: list[JointState] = []
        self.node.create_subscription(JointState, f"/{NS}/joint_states", self.js.append, qos.RELIABLE)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def nodes(self) -> list[str]:
        return sorted(n for n, ns in self.node.get_node_names_and_namespaces() if ns == f"/{NS}")

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def test_two_runs_on_different_domains_never_see_each_other():
    procs = {A: bringup(A, keep_env_range=False), B: bringup(B, keep_env_range=True)}
    probes = {d: Probe(d) for d in (A, B, C)}
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not all(
                probes[d].node.count_publishers(f"/{NS}/joint_states") >= 1 and len(probes[d].js) > 50
                for d in (A, B)):
            for p in probes.values():
                p.spin(0.05)
            for d, proc in procs.items():
                assert proc.poll() is None, (d, proc.communicate())
        for p in probes.values():
            p.spin(1.0)  # a full second more: anything cross-domain would have been discovered by now
        for d in (A, B):
            p = probes[d]
            assert p.node.count_publishers(f"/{NS}/joint_states") == 1  # its own drive only
            assert p.node.count_subscribers(f"/{NS}/actuator_commands") == 1
            names = p.nodes()
            assert names.count("motor_driver_node") == 1 and names.count("ik_node") == 1, names
        c = probes[C]
        assert c.node.count_publishers(f"/{NS}/joint_states") == 0 and c.js == [] and c.nodes() == []
    finally:
        for p in probes.values():
            p.close()
        outs = {}
        for d, proc in procs.items():
            proc.send_signal(signal.SIGINT)
            try:
                outs[d] = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                outs[d] = proc.communicate()
    for d, proc in procs.items():
        assert proc.returncode == 0, outs[d][1]
        assert "Traceback" not in outs[d][1]
    # started without the variable, the bringup kept discovery on this host by itself
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in outs[A][0], outs[A][0]
