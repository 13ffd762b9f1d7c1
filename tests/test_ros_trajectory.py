"""ik_node's trajectories over DDS (issue 23): MultiDOFJointTrajectory in, set-points on the schedule out.

Independent references: the batched IK of the waypoints (where the set-point must be at each point's time), finite
differences of the commands against the actuator limits, the planned_trajectory message against the commands.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, QuaternionStamped, Transform
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sst_kinematics.drive.limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_JERK, DEFAULT_MAX_VELOCITY
from sst_kinematics.nodes.ik_node import IKNode
from sst_kinematics.so3.quaternions import matrix_from_quaternion, quaternion_from_matrix
from sst_kinematics.so3.rotvec import matrix_from_rotvec
from sst_kinematics.sst.mechanism import SSTMechanism
from sst_msgs_py.testing.ros import RosHarness, unique_name
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

pytestmark = pytest.mark.ros

RATE = 100.0
MECH = SSTMechanism()
NS = "traj"


def around_home(rotvecs):
    return quaternion_from_matrix(matrix_from_rotvec(np.asarray(rotvecs, dtype=float)) @ MECH.home())


def trajectory(quats, times, frame="sst_base", names=("platform",)):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame
    msg.joint_names = list(names)
    for q, t in zip(quats, times):
        tr = Transform()
        tr.rotation = Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))
        sec = int(t)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[tr], time_from_start=Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))))
    return msg


def stamp(m):
    """The stamp in integer ns (float seconds since the epoch would lose the ns)."""
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)
"""Every command kept: a late stream tick catches up with several at once, more than the contract's depth."""


@pytest.fixture(scope="module")
def rig():
    with RosHarness() as h:
        node = h.add(IKNode(unique_name("ik_node"), namespace=NS, context=h.context,
                            parameter_overrides=[Parameter("rate_hz", value=RATE),
                                                 Parameter("path_tolerance", value=0.05)]))
        cmds = h.collect(JointState, f"/{NS}/actuator_commands", DEEP)
        status = h.collect(DiagnosticStatus, f"/{NS}/target_status", DEEP)
        plans = h.collect(JointTrajectory, f"/{NS}/planned_trajectory")
        pub = h.publisher(MultiDOFJointTrajectory, f"/{NS}/target_trajectory")
        target = h.publisher(Quaternion, f"/{NS}/target_orientation")
        measured = h.publisher(QuaternionStamped, f"/{NS}/measured_orientation")
        assert h.wait_for_subscribers(pub) and h.wait_for_publishers(f"/{NS}/actuator_commands")
        assert h.wait_for_subscribers(measured) and h.wait_for_subscribers(target)
        h.spin_for(0.3)
        yield h, node, cmds, status, plans, pub, target, measured


def clear(h, node, *lists):
    """Wait until the node streams nothing, then forget what was received."""
    assert h.spin_until(lambda: node._stream is None, 10.0)
    h.spin_for(0.05)
    for x in lists:
        x.clear()


def wait_done(h, status, timeout=10.0):
    return h.spin_until(lambda: any(s.message in ("done",) or s.message.startswith("rejected") for s in status),
                        timeout)


def check_smooth(cmds):
    """Consecutive commands within the default actuator limits (velocity and acceleration by differences)."""
    q = np.array([c.position for c in cmds])
    v = np.diff(q, axis=0) * RATE
    a = np.diff(v, axis=0) * RATE
    assert np.abs(v).max() <= DEFAULT_MAX_VELOCITY * 1.001
    assert np.abs(a).max() <= DEFAULT_MAX_ACCELERATION * 1.001
    return q


def test_a_trajectory_is_streamed_on_its_schedule(rig):
    h, node, cmds, status, plans, pub, *_ = rig
    clear(h, node, cmds, status, plans)
    start = np.array(node._commanded_q)
    quats = around_home([[0.1, 0.0, 0.0], [0.1, 0.1, 0.0], [0.0, 0.05, -0.05]])
    times = [0.5, 1.0, 1.6]
    pub.publish(trajectory(quats, times))
    assert wait_done(h, status)
    h.spin_for(0.1)
    assert status[0].message.startswith("accepted: trajectory of 3 points, 1.600 s"), status[0].message
    assert status[-1].message == "done"
    assert {kv.key: kv.value for kv in status[-1].values}["point"] == "2"
    assert any(s.message == "executing" for s in status)
    n = int(round(1.6 * RATE)) + 1
    assert len(cmds) == n and len(plans) == 1 and len(plans[0].points) == n
    t = np.array([stamp(c) for c in cmds]) - stamp(cmds[0])
    assert np.all(t == np.round(np.arange(n) * 1e9 / RATE))  # stamps on the schedule, to the ns
    assert stamp(plans[0]) == stamp(cmds[0])
    q = check_smooth(cmds)
    assert np.allclose([p.positions for p in plans[0].points], q, atol=1e-12)
    # at t = 0 the current set-point, at each point's time the point's IK
    assert np.allclose(q[0], MECH.ik(matrix_from_quaternion(start)).q, atol=1e-9)
    for qk, tk in zip(quats, times):
        assert np.allclose(q[int(round(tk * RATE))], MECH.ik(matrix_from_quaternion(qk)).q, atol=1e-6)
    assert node.diagnostics.counters["trajectories_done"] >= 1


@pytest.mark.parametrize("make,reason", [
    (lambda q: trajectory([], []), "empty_trajectory"),
    (lambda q: trajectory(q, [0.5, 0.5]), "times_not_increasing"),
    (lambda q: trajectory(q, [1.0, 0.5]), "times_not_increasing"),
    (lambda q: trajectory([q[0], [np.nan, 0, 0, 1]], [0.5, 1.0]), "bad_rotation"),
    (lambda q: trajectory([q[0], 1.2 * q[1]], [0.5, 1.0]), "bad_rotation"),
    (lambda q: trajectory(q, [0.5, 1.0], frame="world"), "wrong_frame"),
    (lambda q: trajectory(q, [0.5, 1.0], names=()), "joint_names_mismatch"),
    (lambda q: trajectory(q, [0.5, 1.0], names=("a", "b")), "joint_names_mismatch"),
    (lambda q: trajectory(q, [0.02, 0.04]), "velocity_limit"),
    (lambda q: trajectory(around_home([[0.05, 0, 0], [0.07, 0, 0]]), [1.0, 1.03]), "acceleration_limit"),
    (lambda q: trajectory(around_home([[0.1, 0, 0], [1.5, 0, 0]]), [0.5, 1.0]), "unreachable"),
])
def test_bad_trajectories_are_refused_and_nothing_moves(rig, make, reason):
    h, node, cmds, status, plans, pub, *_ = rig
    clear(h, node, cmds, status, plans)
    before = node.diagnostics.rejections[reason]
    pub.publish(make(around_home([[0.05, 0, 0], [0.1, 0.02, 0]])))
    assert h.spin_until(lambda: status, 5.0)
    h.spin_for(0.1)
    assert status[0].message.startswith(f"rejected: {reason}"), status[0].message
    assert not cmds and not plans
    assert node.diagnostics.rejections[reason] == before + 1


def test_retime_accepts_the_too_fast_timing_within_the_limits(rig):
    h, node, cmds, status, plans, pub, *_ = rig
    clear(h, node, cmds, status, plans)
    node.set_parameters([Parameter("retime", value=True)])
    try:
        pub.publish(trajectory(around_home([[0.05, 0, 0], [0.1, 0.02, 0]]), [0.02, 0.04]))
        assert wait_done(h, status)
        h.spin_for(0.1)
    finally:
        node.set_parameters([Parameter("retime", value=False)])
    assert status[0].message.startswith("accepted") and "(retimed)" in status[0].message
    check_smooth(cmds)
    assert np.allclose(cmds[-1].position, MECH.ik(matrix_from_quaternion(around_home([0.1, 0.02, 0]))).q, atol=1e-9)


def test_a_new_trajectory_preempts_without_a_velocity_jump(rig):
    h, node, cmds, status, plans, pub, *_ = rig
    clear(h, node, cmds, status, plans)
    pub.publish(trajectory(around_home([[0.3, 0.0, 0.0]]), [0.4]))
    assert h.spin_until(lambda: len(cmds) > 20, 5.0)  # moving at about 1 rad/s: stopping in one step would
    # need about 100 rad/s^2
    second = around_home([[0.1, 0.1, 0.0], [0.0, 0.15, 0.0]])
    last = second[1]
    pub.publish(trajectory(second, [0.5, 1.0]))
    assert h.spin_until(lambda: sum(s.message.startswith("accepted") for s in status) == 2, 5.0)
    assert h.spin_until(lambda: status[-1].message == "done", 10.0)
    h.spin_for(0.1)
    accepted = [s for s in status if s.message.startswith("accepted")]
    assert [kv.value for kv in accepted[1].values if kv.key == "preempted"] == ["True"]
    check_smooth(cmds)  # one stream: no jump in position, velocity within a, at the switch as well
    t = np.array([stamp(c) for c in cmds])
    dt = np.diff(t)
    assert np.all(np.abs(dt - 10_000_000) <= 1), dt[np.abs(dt - 10_000_000) > 1]  # one schedule through the switch
    assert np.allclose(cmds[-1].position, MECH.ik(matrix_from_quaternion(last)).q, atol=1e-6)


def test_path_tolerance_stops_the_motion(rig):
    h, node, cmds, status, plans, pub, target, measured = rig
    clear(h, node, cmds, status, plans)
    pub.publish(trajectory(around_home([[0.2, 0.0, 0.0]]), [1.0]))
    assert h.spin_until(lambda: len(cmds) > 30, 5.0)
    far = around_home([-0.2, 0.0, 0.0])
    m = QuaternionStamped()
    m.header = cmds[-1].header
    m.header.frame_id = "sst_base"
    m.quaternion = Quaternion(x=float(far[0]), y=float(far[1]), z=float(far[2]), w=float(far[3]))
    measured.publish(m)
    assert h.spin_until(lambda: any(s.message.startswith("stopped: path_tolerance") for s in status), 5.0)
    n = len(cmds)
    h.spin_for(0.5)
    check_smooth(cmds)
    assert len(cmds) < 110  # stopped well before the 101 + braking samples of the whole motion
    # at rest: the last step of a jerk-limited stop moves at most j dt^2 / 2 per step
    assert np.abs(np.subtract(cmds[-1].position, cmds[-2].position)).max() * RATE <= 0.5 * DEFAULT_MAX_JERK / RATE**2 * 1.01
    assert not any(s.message == "done" for s in status) and n <= len(cmds)
    assert node.diagnostics.counters["trajectories_path_tolerance"] == 1
    # a step target after the stop is taken as before
    clear(h, node, cmds, status)
    q = around_home([0.05, 0.0, 0.0])
    target.publish(Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
    assert h.spin_until(lambda: status and status[-1].message == "accepted", 5.0)
