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
from sensor_msgs.msg import JointState
from sst_bringup.bringup import Bringup, BringupError
from sst_msgs_py.bag.reader import BagReader

from sst_kinematics import (
    SSTDesign,
    inverse_kinematics,
    matrix_from_quaternion,
    matrix_from_zyz,
    quaternion_from_matrix,
)
from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

NS = "load"
RATE_HZ = 200.0
DURATION_S = 5.0
TOPICS = ("target_orientation", "target_status", "actuator_commands", "joint_states", "measured_orientation",
          "deflection")
"""The reliable topics checked (the wrench is best effort by contract)."""
PROBED = ("actuator_commands", "target_status", "measured_orientation", "deflection")


def target_sequence(n: int) -> list[np.ndarray]:
    """n reachable orientations on a small circle around a tilt (a new command every time)."""
    return [quaternion_from_matrix(matrix_from_zyz(0.7 + 0.2 * math.sin(2 * math.pi * k / 200.0), 0.8, 0.05))
            for k in range(n)]


def test_whole_loop_at_200hz_loses_nothing_on_reliable_topics(tmp_path, record_property):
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

    # the drive starts unconfigured (no joint_states), so the loop is quiet while every subscription
    # matches; the counters are read as baselines, the drive is brought up, the load runs, the drive is
    # deactivated and the final counters are read once the loop is quiet again
    with Bringup(record=True, bag_dir=bag, namespace=NS, without=("viz_node",), activate=False) as b:
        probe = b.create_node("load_probe")
        # a counting probe must not drop what it is sent: under load the bringup's one executor falls
        # behind, and a KEEP_LAST 10 reader queue then overwrites samples DDS has already acknowledged
        # (the nodes' own inputs use the same deep profile, qos.input_profile)
        rel = qos.RELIABLE_INPUT
        probe.create_subscription(JointState, "actuator_commands", counter(
            "actuator_commands", lambda m: all(math.isfinite(x) for x in m.position)), rel)
        probe.create_subscription(DiagnosticStatus, "target_status", counter("target_status"), rel)
        probe.create_subscription(QuaternionStamped, "measured_orientation", counter("measured_orientation"), rel)
        probe.create_subscription(Vector3Stamped, "deflection", counter(
            "deflection", lambda m: all(math.isfinite(x) for x in (m.vector.x, m.vector.y, m.vector.z))), rel)
        tgt = probe.create_publisher(Quaternion, "target_orientation", qos.profile(topics.TARGET_ORIENTATION))
        wr = probe.create_publisher(WrenchStamped, "wrench", qos.profile(topics.WRENCH))
        rec = b.nodes["sst_record"].recorder
        ik, drv, fk, st = (b.nodes[x] for x in ("ik_node", "motor_driver_node", "fk_node", "stiffness_node"))
        b.wait_for(lambda: tgt.get_subscription_count() >= 3 and wr.get_subscription_count() >= 2, 15.0,
                   "ik_node, fk_node and the recorder on target_orientation")
        b.wait_for(lambda: all(f"/{NS}/{name}" in rec.received for name in TOPICS), 15.0, "the recorder")
        # one participant (one context) holds every endpoint here, so both ends of each match are made
        # at once; ik_node holds no command yet, so a match gives no re-send to wait for

        def published() -> dict[str, int]:
            c = ik.diagnostics.counters
            return {"target_orientation": sent[0], "target_status": c["targets_received"],
                    "actuator_commands": c["commands_published"] + c["commands_republished"],
                    "joint_states": drv.diagnostics.counters["joint_states_published"],
                    "measured_orientation": fk.diagnostics.counters["measurements_published"],
                    "deflection": st.diagnostics.counters["deflections_published"]}

        def recorded() -> dict[str, int]:
            got = rec.received
            return {name: got[f"/{NS}/{name}"] for name in TOPICS}

        sent = [0]
        base_pub, base_rec, base_recv = published(), recorded(), dict(received)
        assert drv.bring_up(), drv.failure
        b.wait_for(lambda: received["measured_orientation"] > base_recv.get("measured_orientation", 0) + 10, 10.0,
                   "the loop to run")
        t0 = time.perf_counter()
        for k in range(n):
            while time.perf_counter() < t0 + k / RATE_HZ:
                time.sleep(0.0005)
            q = qs[k]
            tgt.publish(Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
            sent[0] += 1
            w = WrenchStamped()
            w.header.frame_id = "sst_tool"
            w.header.stamp = probe.get_clock().now().to_msg()
            w.wrench.torque.y, w.wrench.torque.z = 5.0, 2.0 + 0.001 * k
            wr.publish(w)
        elapsed = time.perf_counter() - t0
        deadline = time.monotonic() + 10.0
        while received["target_status"] - base_recv.get("target_status", 0) < n and time.monotonic() < deadline:
            time.sleep(0.01)
        drv.trigger_deactivate()
        snapshot: dict[str, dict[str, int]] = {}

        def settled() -> bool:
            """Every message counted by its publisher has reached the probe and the recorder (read at one instant)."""
            pub, recd, recv = published(), recorded(), dict(received)
            snapshot.update(pub=pub, rec=recd, recv=recv)
            return (all(recv.get(name, 0) - base_recv.get(name, 0) == pub[name] - base_pub[name] for name in PROBED)
                    and all(recd[name] - base_rec[name] == pub[name] - base_pub[name] for name in TOPICS))

        try:
            b.wait_for(settled, 10.0, "the probe and the recorder to receive what was published")
        except BringupError:
            pass  # the assertions below say what is missing
        end_pub, end_rec, end_recv = snapshot["pub"], snapshot["rec"], snapshot["recv"]
        wrenches_used = st.diagnostics.counters["wrenches_received"]
        held_wrench = st._wrench
        rejected = sum(ik.diagnostics.rejections.values())
    recorder_total = recorded()  # after close: a joint_state in flight at the deactivation may follow the snapshot
    final = {name: end_pub[name] - base_pub[name] for name in TOPICS}
    got = {name: end_recv.get(name, 0) - base_recv.get(name, 0) for name in PROBED}
    in_recorder = {name: end_rec[name] - base_rec[name] for name in TOPICS}
    # (the publisher keeps to its schedule, catching up after a stall in a burst: on a loaded host the offered
    # load comes burstier, not lighter; the rate it achieved is recorded, the promise is what follows)
    record_property("offered_rate_hz", round(n / elapsed, 1))
    assert rejected == 0 and final["target_status"] == n, (final, got, in_recorder)
    assert final["actuator_commands"] >= n
    assert finite["ok"], "a non-finite command or deflection was published"
    reader = BagReader(bag)
    in_bag = {name: reader.topics[f"/{NS}/{name}"].message_count for name in TOPICS}
    assert got == {name: final[name] for name in PROBED}, (got, final)
    assert in_recorder == final, (in_recorder, final)
    assert in_bag == recorder_total  # the bag holds all the recorder received
    record_property("reliable_messages", sum(final.values()))
    record_property("wrench_loss", n - reader.topics[f"/{NS}/wrench"].message_count)
    # best effort (sensor-data QoS) wrench: nearly all on localhost
    assert reader.topics[f"/{NS}/wrench"].message_count >= 0.95 * n
    # stiffness_node reads the wrench with the sensor-data profile (KEEP_LAST 5): when its executor falls
    # behind (one executor runs every node here, on a loaded host) older wrenches give way to newer ones,
    # by design, so the share it used depends on the machine; what it must hold is the newest one sent
    assert 0 < wrenches_used <= n
    assert held_wrench is not None and held_wrench.torque == pytest.approx((0.0, 5.0, 2.0 + 0.001 * (n - 1)), abs=1e-12)
    # the recorded commands are the library's IK of the recorded targets, in order
    design = SSTDesign.isotropic()
    cmds = [m for _, _, m in reader.decoded_messages([f"/{NS}/actuator_commands"])]
    targets = [m for _, _, m in reader.decoded_messages([f"/{NS}/target_orientation"])]
    assert len(targets) == n
    for k in (0, n // 2, n - 1):  # the k-th accepted target gave the k-th new command
        qe = np.array([targets[k].x, targets[k].y, targets[k].z, targets[k].w])
        gamma = inverse_kinematics(design, matrix_from_quaternion(qe)).gamma
        assert min(np.max(np.abs(np.array(c.position) - gamma)) for c in cmds) < 1e-12


BUSY_N = 200


def _commands(k: int) -> JointState:
    return JointState(name=list(topics.JOINT_NAMES), position=[0.6 + 0.001 * k, 0.7, 0.8])


def _targets(k: int) -> Quaternion:
    q = quaternion_from_matrix(matrix_from_zyz(0.7 + 0.001 * k, 0.8, 0.05))
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


BUSY_CASES = {
    "ik_node": ("sst_kinematics.nodes.ik_node", "IKNode", "target_orientation", Quaternion, _targets,
                "targets_received"),
    "compensator_node": ("sst_stiffness.nodes.compensator_node", "CompensatorNode", "target_orientation", Quaternion,
                         _targets, "targets_received"),
    "motor_driver_node": ("sst_kinematics.nodes.motor_driver_node", "MotorDriverNode", "actuator_commands",
                          JointState, _commands, "commands_accepted"),
}


@pytest.mark.parametrize("case", list(BUSY_CASES))
def test_busy_consumer_loses_no_input(case):
    """200 inputs at 1 kHz while the node's executor is busy (not spinning): every one is handled afterwards.

    Regression test: with the contract's KEEP_LAST 10 as subscription depth only the last 10 survived
    (DDS acknowledges a sample once it is queued); the nodes now use ``qos.input_profile``."""
    import importlib

    from sst_msgs_py.testing.ros import RosHarness, unique_name

    module, cls, topic, msg_type, make, counter = BUSY_CASES[case]
    node_cls = getattr(importlib.import_module(module), cls)
    ns = f"busy_{case}"
    with RosHarness() as h:
        node = h.add(node_cls(unique_name(case), namespace=ns, context=h.context))
        if case == "motor_driver_node":
            assert node.bring_up()  # a lifecycle node: follows commands once active
        pub = h.publisher(msg_type, f"/{ns}/{topic}")
        assert h.wait_for_subscribers(pub, 1, 10.0)
        h.spin_for(0.3)
        t0 = time.perf_counter()
        for k in range(BUSY_N):  # nothing spins meanwhile: the node is "busy"
            while time.perf_counter() < t0 + k / 1000.0:
                pass
            pub.publish(make(k))
        time.sleep(0.2)
        assert h.spin_until(lambda: node.diagnostics.counters[counter] >= BUSY_N, 3.0), \
            f"{case} handled {node.diagnostics.counters[counter]} of {BUSY_N}"
