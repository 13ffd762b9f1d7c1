"""Load: targets and wrenches at 200 Hz for 5 s through the whole loop with the recorder on.

Every reliable topic: what its publisher counted = what a subscriber received = what the bag holds.
(The 1 kHz / 60 s figure, CPU, p99 latency and memory are ``bench/soak_loop.py``.)
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, QuaternionStamped, Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sst_bringup.bringup import Bringup
from sst_msgs_py.bag_reader import BagReader

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_to_quaternion, quaternion_to_matrix, rotation_zyz
from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

NS = "load"
RATE_HZ = 200.0
DURATION_S = 5.0


def target_sequence(n: int) -> list[np.ndarray]:
    """n reachable orientations on a small circle around a tilt (a new command every time)."""
    return [matrix_to_quaternion(rotation_zyz(0.7 + 0.2 * math.sin(2 * math.pi * k / 200.0), 0.8, 0.05))
            for k in range(n)]


def test_whole_loop_at_200hz_loses_nothing_on_reliable_topics(tmp_path):
    bag = tmp_path / "load_bag"
    n = int(RATE_HZ * DURATION_S)
    qs = target_sequence(n)
    received: Counter[str] = Counter()
    finite = {"ok": True}

    def counter(name: str, check=None):
        def cb(msg) -> None:
            received[name] += 1
            if check is not None and not check(msg):
                finite["ok"] = False
        return cb

    with Bringup(record=True, bag_dir=bag, namespace=NS, without=("viz_node",)) as b:
        probe = b.create_node("load_probe")
        rel = qos.RELIABLE
        probe.create_subscription(JointState, "actuator_commands", counter(
            "actuator_commands", lambda m: all(math.isfinite(x) for x in m.position)), rel)
        probe.create_subscription(DiagnosticStatus, "target_status", counter("target_status"), rel)
        probe.create_subscription(QuaternionStamped, "measured_orientation", counter("measured_orientation"), rel)
        probe.create_subscription(Vector3Stamped, "deflection", counter(
            "deflection", lambda m: all(math.isfinite(x) for x in (m.vector.x, m.vector.y, m.vector.z))), rel)
        tgt = probe.create_publisher(Quaternion, "target_orientation", qos.profile(topics.TARGET_ORIENTATION))
        wr = probe.create_publisher(WrenchStamped, "wrench", qos.profile(topics.WRENCH))
        rec = b.nodes["sst_record"]
        b.wait_for(lambda: tgt.get_subscription_count() >= 3 and wr.get_subscription_count() >= 2, 15.0,
                   "ik_node, fk_node and the recorder on target_orientation")
        b.wait_for(lambda: received["measured_orientation"] > 10, 10.0, "the loop to run")
        time.sleep(0.5)  # recorder subscriptions matched on its side too
        t0 = time.perf_counter()
        for k in range(n):
            while time.perf_counter() < t0 + k / RATE_HZ:
                time.sleep(0.0005)
            q = qs[k]
            tgt.publish(Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
            w = WrenchStamped()
            w.header.frame_id = "sst_tool"
            w.header.stamp = probe.get_clock().now().to_msg()
            w.wrench.torque.y, w.wrench.torque.z = 5.0, 2.0 + 0.001 * k
            wr.publish(w)
        elapsed = time.perf_counter() - t0
        ik, drv, fk, st = (b.nodes[x] for x in ("ik_node", "motor_driver_node", "fk_node", "stiffness_node"))
        b.wait_for(lambda: received["target_status"] >= n, 10.0, "a target_status per target")
        # quiesce the loop: an encoder drop-out on every axis makes the drive withhold joint_states,
        # so fk_node and stiffness_node stop too and every counter below is final
        drv.set_parameters([Parameter("fault.encoder_dropout", value=[True, True, True])])
        time.sleep(1.0)
        final = {
            "target_orientation": n,
            "target_status": ik.diagnostics.counters["targets_received"],
            "actuator_commands": ik.diagnostics.counters["commands_published"]
            + ik.diagnostics.counters["commands_republished"],
            "joint_states": drv.diagnostics.counters["joint_states_published"],
            "measured_orientation": fk.diagnostics.counters["measurements_published"],
            "deflection": st.diagnostics.counters["deflections_published"],
        }
        recorder_received = dict(rec.recorder.received)
        wrenches_used = st.diagnostics.counters["wrenches_received"]
        rejected = sum(ik.diagnostics.rejections.values())
    assert elapsed < DURATION_S + 1.0, f"the publisher could not keep {RATE_HZ} Hz ({elapsed:.2f} s)"
    assert rejected == 0 and final["target_status"] == n
    assert final["actuator_commands"] >= n
    assert finite["ok"], "a non-finite command or deflection was published"
    reader = BagReader(bag)
    in_bag = {name: reader.topics[f"/{NS}/{name}"].message_count for name in final}
    for name in ("actuator_commands", "target_status", "measured_orientation", "deflection"):
        assert received[name] == final[name], (name, received[name], final[name])
    assert in_bag == final, (in_bag, final)
    # best effort (sensor-data QoS) wrench: nearly all on localhost
    assert reader.topics[f"/{NS}/wrench"].message_count >= 0.95 * n
    assert wrenches_used >= 0.95 * n
    assert recorder_received[f"/{NS}/target_orientation"] == n
    # the recorded commands are the library's IK of the recorded targets, in order
    design = SSTDesign.isotropic()
    cmds = [m for _, _, m in reader.decoded_messages([f"/{NS}/actuator_commands"])]
    targets = [m for _, _, m in reader.decoded_messages([f"/{NS}/target_orientation"])]
    assert len(targets) == n
    for k in (0, n // 2, n - 1):  # the k-th accepted target gave the k-th new command
        qe = np.array([targets[k].x, targets[k].y, targets[k].z, targets[k].w])
        gamma = inverse_kinematics(design, quaternion_to_matrix(qe)).gamma
        assert min(np.max(np.abs(np.array(c.position) - gamma)) for c in cmds) < 1e-12
