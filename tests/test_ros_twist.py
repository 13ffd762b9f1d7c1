"""ik_node's velocity servoing over DDS (issue 23): TwistStamped in, jerk-limited set-points out.

References: scipy's Rotation for the set-points' orientation rate (the FK of the commanded joints), finite
differences of the commands against the actuator limits (velocity, acceleration, jerk).
"""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from sst_bringup.bag_scenarios import run_schedule
from sst_bringup.bringup import Bringup
from sst_kinematics.drive.limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_JERK, DEFAULT_MAX_VELOCITY
from sst_kinematics.nodes.ik_node import IKNode
from sst_kinematics.sst.mechanism import SSTMechanism
from sst_msgs_py.testing.ros import RosHarness, unique_name

pytestmark = pytest.mark.ros

NS = "twist"
RATE = 100.0
MECH = SSTMechanism()


@pytest.fixture(scope="module")
def rig():
    with RosHarness() as h:
        node = h.add(IKNode(unique_name("ik_node"), namespace=NS, context=h.context,
                            parameter_overrides=[Parameter("rate_hz", value=RATE),
                                                 Parameter("servo.timeout", value=0.15)]))
        cmds = h.collect(JointState, f"/{NS}/actuator_commands")
        status = h.collect(DiagnosticStatus, f"/{NS}/target_status")
        pub = h.publisher(TwistStamped, f"/{NS}/target_twist")
        assert h.wait_for_subscribers(pub) and h.wait_for_publishers(f"/{NS}/actuator_commands")
        h.spin_for(0.3)
        yield h, node, cmds, status, pub


def twist(omega, frame="sst_base"):
    m = TwistStamped()
    m.header.frame_id = frame
    m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = (float(x) for x in omega)
    return m


SLOT = round(1e9 / RATE)
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)


def servo_run(namespace: str, omega, seconds: float, frame: str = "sst_base"):
    """ik_node alone on lock-step simulated time: a twist every 20 ms from 0.1 s for ``seconds``, run to 3 s after
    the first. On simulated time a stalled host cannot stretch the gap between two twists past servo.timeout.
    Returns (commands, statuses, the commanded orientation before the first twist, the run's end in ns)."""
    cmds: list[JointState] = []
    status: list[DiagnosticStatus] = []
    with Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, record=False, nodes=("ik_node",),
                 namespace=namespace, sim_step=1.0 / RATE,
                 overrides={"ik_node": {"rate_hz": RATE, "servo.timeout": 0.15}}) as b:
        probe = b.create_node("probe")
        probe.create_subscription(JointState, "actuator_commands", cmds.append, DEEP)
        probe.create_subscription(DiagnosticStatus, "target_status", status.append, DEEP)
        pub = probe.create_publisher(TwistStamped, "target_twist", DEEP)
        R0 = Rotation.from_quat(b.nodes["ik_node"]._commanded_q).as_matrix()
        t0 = b.clock.now_ns
        start, end = t0 + 100_000_000, t0 + 3_100_000_000
        schedule = [(start + k * 20_000_000, lambda: pub.publish(twist(omega, frame)))
                    for k in range(int(round(seconds / 0.02)))]
        run_schedule(b, schedule, end, False, namespace)
    return cmds, status, R0, end


def per_tick_rates(cmds, R0):
    """The base-frame angular velocity of the commanded set-points per servo tick (1/RATE of the servo's own
    time; a late timer call is a late tick, not a longer step): FK of each command, differences times RATE."""
    q = np.array([c.position for c in cmds])
    rot = Rotation.from_matrix(MECH.fk(q, np.broadcast_to(R0, (len(q), 3, 3))).R)
    return (rot[1:] * rot[:-1].inv()).as_rotvec() * RATE


def test_a_twist_stream_turns_the_set_point_and_rests_after_the_timeout():
    omega = np.array([0.0, 0.0, 0.3])
    cmds, status, R0, end = servo_run("twist_stream", omega, 1.0)
    assert [s.message for s in status][0] == "servoing" and status[-1].message.startswith("servo stopped")
    t = np.array([c.header.stamp.sec * 1_000_000_000 + c.header.stamp.nanosec for c in cmds])
    assert np.all(np.diff(t) > 0) and np.all((t - t[0]) % SLOT == 0)  # stamped by the clock, tick after tick
    q = np.array([c.position for c in cmds])
    v = np.diff(q, axis=0) * RATE
    a, j = np.diff(v, axis=0) * RATE, np.diff(v, n=2, axis=0) * RATE**2
    assert np.abs(v).max() <= DEFAULT_MAX_VELOCITY and np.abs(a).max() <= DEFAULT_MAX_ACCELERATION * 1.001
    assert np.abs(j).max() <= DEFAULT_MAX_JERK * 1.001
    rates = per_tick_rates(cmds, R0)
    cruise = rates[len(rates) // 3: len(rates) // 2]
    assert np.allclose(cruise, omega, atol=1e-3)  # turning about the base z axis at 0.3 rad/s per tick
    # at rest: the last step of the jerk-limited stop moves at most j dt^2 / 2, and nothing is sent after it
    assert np.abs(v[-1]).max() <= 0.5 * DEFAULT_MAX_JERK / RATE**2 * 1.01
    assert t[-1] < end - 1_000_000_000  # (a servo still ticking at rest would have sent up to the run's end)


def test_tool_frame_twist_is_rotated_into_the_base_frame():
    omega_tool = np.array([0.0, 0.2, 0.0])
    cmds, status, R, _ = servo_run("twist_tool", omega_tool, 0.6, frame="sst_tool")
    assert status[-1].message.startswith("servo stopped")
    rates = per_tick_rates(cmds, R)
    mid = rates[len(rates) // 3: len(rates) // 2]
    assert np.allclose(mid, R @ omega_tool, atol=5e-3)


@pytest.mark.parametrize("omega,frame,reason", [
    ([np.nan, 0.0, 0.0], "sst_base", "nan"),
    ([100.0, 0.0, 0.0], "sst_base", "absurd_magnitude"),
    ([0.1, 0.0, 0.0], "world", "wrong_frame"),
])
def test_bad_twists_are_refused_and_nothing_moves(rig, omega, frame, reason):
    h, node, cmds, status, pub = rig
    assert h.spin_until(lambda: node._servo is None, 5.0)
    h.spin_for(0.1)
    cmds.clear(), status.clear()
    before = node.diagnostics.rejections[reason]
    pub.publish(twist(omega, frame))
    assert h.spin_until(lambda: status, 5.0)
    h.spin_for(0.1)
    assert status[0].message.startswith(f"rejected: {reason}") and not cmds
    assert node.diagnostics.rejections[reason] == before + 1
