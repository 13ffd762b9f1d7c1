"""The simulated clock settles on delivery counts: every node of the process tracked, nothing in flight at the
next /clock (receive times included), a lost message a counted timeout and never a hang."""

import pytest
from geometry_msgs.msg import Quaternion, QuaternionStamped, Vector3Stamped, WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from sst_bringup.bag_scenarios import HOME_PHI
from sst_bringup.bringup import Bringup
from sst_bringup.demo_script import zyz_target
from std_msgs.msg import String

from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

STAMPED = {"joint_states": JointState, "measured_orientation": QuaternionStamped, "tracking_error": Vector3Stamped,
           "deflection": Vector3Stamped, "deflected_orientation": QuaternionStamped, "actuator_commands": JointState}
UNSTAMPED = {"compensated_target": Quaternion}


def loaded_run() -> list[tuple]:
    """A compensated run under a changing tool torque; every message the probe got as
    (topic, probe's receive time ns, header stamp ns or None, content)."""
    got: list[tuple] = []
    with Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, compensate=True, record=False,
                 without=("viz_node",), sim_step=0.01,
                 overrides={"motor_driver_node": {"rate_hz": 100.0, "servo.noise_std": 2e-6, "servo.seed": 5}}) as b:
        probe = b.create_node("probe")  # made while the loop runs: tracked in the loop thread
        clock = probe.get_clock()

        def keep(topic):
            def cb(msg):
                header = getattr(msg, "header", None)
                stamp = None if header is None else Time.from_msg(header.stamp).nanoseconds
                content = (tuple(msg.position) if isinstance(msg, JointState) else
                           (msg.x, msg.y, msg.z, msg.w) if isinstance(msg, Quaternion) else
                           (msg.quaternion.x, msg.quaternion.y, msg.quaternion.z, msg.quaternion.w)
                           if isinstance(msg, QuaternionStamped) else (msg.vector.x, msg.vector.y, msg.vector.z))
                got.append((topic, clock.now().nanoseconds, stamp, content))
            return cb
        for topic, cls in {**STAMPED, **UNSTAMPED}.items():
            probe.create_subscription(cls, topic, keep(topic), qos.RELIABLE_INPUT)
        target = probe.create_publisher(Quaternion, "target_orientation", qos.RELIABLE)
        wrench = probe.create_publisher(WrenchStamped, "wrench", qos.RELIABLE)
        b.wait_matched(20.0)
        t0 = b.clock.now_ns

        def send_target(theta, phi, psi):
            x, y, z, w = zyz_target("", theta, phi, psi, True).quaternion
            target.publish(Quaternion(x=x, y=y, z=z, w=w))

        def send_wrench(t_ns, tz):
            msg = WrenchStamped()
            msg.header.stamp = Time(nanoseconds=t_ns).to_msg()
            msg.header.frame_id = topics.TOOL_FRAME
            msg.wrench.torque.y, msg.wrench.torque.z = 15.0, tz
            wrench.publish(msg)
        b.call_at((t0 + 50_000_000) * 1e-9, lambda: send_target(45.0, HOME_PHI, 0.0))
        for k in range(12):
            t_ns = t0 + 100_000_000 + k * 50_000_000
            b.call_at(t_ns * 1e-9, lambda t_ns=t_ns, k=k: send_wrench(t_ns, 20.0 + k))
        b.call_at((t0 + 400_000_000) * 1e-9, lambda: send_target(60.0, 45.0, 10.0))
        b.call_at((t0 + 800_000_000) * 1e-9, lambda: setattr(b.clock, "paused", True))
        b.resume()
        b.wait_for(lambda: b.clock.held, 60.0, "the end of the run")
        assert b.delivery.pending() == []
        assert b.clock.settle_timeouts == 0
        tracked = {(node, topic) for _s, topic, node, _c in b.delivery._subs.values()}
        # every sim-time node's clock reader, the probe's included, is settled on
        assert {n for n, t in tracked if t == "/clock"} >= {"probe", "ik_node", "fk_node", "stiffness_node",
                                                            "compensator_node", "motor_driver_node"}
    return got


def test_every_message_is_handled_before_the_next_clock_and_runs_repeat_exactly():
    a = loaded_run()
    topics = {t for t, *_ in a}
    assert topics >= set(STAMPED) | set(UNSTAMPED)
    # receive time = the tick it was caused in: never a tick late (nothing was in flight at the next /clock);
    # a wrench stamped t (due at t) is handled on the tick before t, so what it triggers may carry t
    for topic, received, stamp, _ in a:
        if stamp is not None:
            assert stamp - 10_000_000 <= received <= stamp, (topic, received, stamp)
    b = loaded_run()
    assert a == b  # same messages, same order, same receive times


def test_a_message_that_never_arrives_is_a_counted_timeout_not_a_hang():
    with Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, record=False, settle_timeout=0.3,
                 nodes=["motor_driver_node", "fk_node"]) as b:
        node = b.create_node("lossy")
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        pub = node.create_publisher(String, "lossy_topic", best_effort)
        got = []
        # a reliable reader never matches a best-effort writer: what is published never arrives
        node.create_subscription(String, "lossy_topic", got.append, QoSProfile(depth=1))
        b.resume()
        b.wait_sim(0.05)
        t1 = b.now_s + 0.02
        b.call_at(t1, lambda: pub.publish(String(data="lost")))
        b.wait_until(t1 + 0.2, wall_timeout=30.0)  # the clock goes on after the timeout
        ticks = b.clock.ticks
        b.wait_sim(0.1, wall_timeout=30.0)
        assert b.clock.ticks > ticks
        assert b.clock.settle_timeouts == 1  # once: the lost message is forgiven, later ticks do not wait for it
        b.clock.paused = True
        b.wait_for(lambda: b.clock.held, 10.0, "the clock to stop")
        assert got == [] and b.delivery.pending() == []
