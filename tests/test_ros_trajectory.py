"""ik_node's trajectories over DDS (issue 23): MultiDOFJointTrajectory in, set-points on the schedule out.

Independent references: the batched IK of the waypoints (where the set-point must be at each point's time), finite
differences of the commands against the actuator limits, the planned_trajectory message against the commands.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, QuaternionStamped, Transform
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sst_bringup.bag_scenarios import run_schedule
from sst_bringup.bringup import Bringup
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


SLOT = round(1e9 / RATE)


def lockstep_ik(namespace: str) -> Bringup:
    """ik_node alone on lock-step simulated time (paused until run_schedule resumes it): an input lands at a fixed
    slot of a stream whatever the load (on wall time a stalled host can stream a whole move before the test acts)."""
    return Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, record=False, nodes=("ik_node",),
                   namespace=namespace, sim_step=1.0 / RATE,
                   overrides={"ik_node": {"rate_hz": RATE, "path_tolerance": 0.05}})


def ik_probe(b: Bringup) -> tuple[Node, list[JointState], list[DiagnosticStatus], list[JointTrajectory]]:
    """A probe node in ``b`` on ik_node's outputs (every message kept): (node, commands, statuses, plans)."""
    node = b.create_node("probe")
    cmds: list[JointState] = []
    status: list[DiagnosticStatus] = []
    plans: list[JointTrajectory] = []
    for msg_type, topic, out in ((JointState, "actuator_commands", cmds), (DiagnosticStatus, "target_status", status),
                                 (JointTrajectory, "planned_trajectory", plans)):
        node.create_subscription(msg_type, topic, out.append, DEEP)
    return node, cmds, status, plans


def seam_of(cmds, plan) -> int:
    """Index of the first command off ``plan`` (stamp and position, slot by slot from the plan's stamp)."""
    on_plan = [stamp(c) == stamp(plan) + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
               and np.max(np.abs(np.array(c.position) - p.positions)) < 1e-12 for c, p in zip(cmds, plan.points)]
    assert False in on_plan, "the commands never left the first plan"
    return on_plan.index(False)


def test_a_new_trajectory_preempts_without_a_velocity_jump():
    second = around_home([[0.1, 0.1, 0.0], [0.0, 0.15, 0.0]])
    with lockstep_ik("traj_preempt") as b:
        probe, cmds, status, plans = ik_probe(b)
        pub = probe.create_publisher(MultiDOFJointTrajectory, "target_trajectory", DEEP)
        t0 = b.clock.now_ns
        t2 = t0 + 100_000_000 + 20 * SLOT  # 20 slots into the 0.4 s move, at about 1 rad/s: stopping in one step
        # would need about 100 rad/s^2
        run_schedule(b, [(t0 + 100_000_000, lambda: pub.publish(trajectory(around_home([[0.3, 0.0, 0.0]]), [0.4]))),
                         (t2, lambda: pub.publish(trajectory(second, [0.5, 1.0])))],
                     t0 + 2_500_000_000, False, "preempt")
    accepted = [s for s in status if s.message.startswith("accepted")]
    assert len(accepted) == 2 and [kv.value for kv in accepted[1].values if kv.key == "preempted"] == ["True"]
    assert status[-1].message == "done"
    seam = seam_of(cmds, plans[0])
    assert seam >= 15  # the first plan, slot by slot, until the second trajectory came
    assert t2 - SLOT <= stamp(cmds[seam]) <= t2  # pre-empted at the slot it arrived in
    check_smooth(cmds)  # one stream: no jump in position, velocity within a, at the switch as well
    dt = np.diff([stamp(c) for c in cmds])
    assert np.all(np.abs(dt - SLOT) <= 1), dt[np.abs(dt - SLOT) > 1]  # one schedule through the switch
    assert np.allclose(cmds[-1].position, MECH.ik(matrix_from_quaternion(second[1])).q, atol=1e-6)


def test_path_tolerance_stops_the_motion():
    far, step = around_home([-0.2, 0.0, 0.0]), around_home([0.05, 0.0, 0.0])

    def measure(pub):
        m = QuaternionStamped()  # a measurement far from the plan, stamped with the last set-point's time
        m.header = cmds[-1].header
        m.header.frame_id = "sst_base"
        m.quaternion = Quaternion(x=float(far[0]), y=float(far[1]), z=float(far[2]), w=float(far[3]))
        pub.publish(m)

    with lockstep_ik("traj_tolerance") as b:
        node = b.nodes["ik_node"]
        probe, cmds, status, plans = ik_probe(b)
        pub = probe.create_publisher(MultiDOFJointTrajectory, "target_trajectory", DEEP)
        measured = probe.create_publisher(QuaternionStamped, "measured_orientation", DEEP)
        target = probe.create_publisher(Quaternion, "target_orientation", DEEP)
        t0 = b.clock.now_ns
        t_meas, t_step = t0 + 100_000_000 + 30 * SLOT, t0 + 1_600_000_000  # 30 slots into the 1 s trajectory
        run_schedule(b, [(t0 + 100_000_000, lambda: pub.publish(trajectory(around_home([[0.2, 0.0, 0.0]]), [1.0]))),
                         (t_meas, lambda: measure(measured)),
                         (t_step, lambda: target.publish(Quaternion(x=float(step[0]), y=float(step[1]),
                                                                    z=float(step[2]), w=float(step[3]))))],
                     t0 + 2_500_000_000, False, "path_tolerance")
        counters = dict(node.diagnostics.counters)
    messages = [s.message for s in status]
    stop = next(i for i, m in enumerate(messages) if m.startswith("stopped: path_tolerance"))
    assert "done" not in messages[:stop + 1] and counters["trajectories_path_tolerance"] == 1
    moved = [c for c in cmds if stamp(c) < t_step - SLOT]  # the trajectory and its stop (the step's first command
    # is stamped with the slot the target arrived in, just before t_step)
    seam = seam_of(moved, plans[0])
    assert seam >= 25 and t_meas - SLOT <= stamp(moved[seam]) <= t_meas  # on the plan until the measurement's slot
    check_smooth(moved)
    assert len(moved) < 110  # stopped well before the 101 + braking samples of the whole motion
    # at rest: the last step of a jerk-limited stop moves at most j dt^2 / 2 per step
    assert np.abs(np.subtract(moved[-1].position, moved[-2].position)).max() * RATE \
        <= 0.5 * DEFAULT_MAX_JERK / RATE**2 * 1.01
    # a step target after the stop is taken as before
    assert messages[stop + 1:] and messages[stop + 1] == "accepted", messages[stop:]
    assert np.allclose(cmds[-1].position, MECH.ik(matrix_from_quaternion(step)).q, atol=1e-6)
