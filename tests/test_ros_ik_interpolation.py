"""ik_node's step targets with ``interpolate: true`` over DDS: a rest-to-rest move under the per-actuator limits.

The commands are checked by finite differences of their own stamps and positions (the stream's schedule), against
per-axis limits that differ from axis to axis; the last command against an independent IK of the target; a second
target mid-move against the first plan up to it and the acceleration limit across the seam (no velocity jump), on
lock-step simulated time so that it lands mid-move on a loaded host; the tool-rate cap
``max_angular_velocity`` against the geodesic angle; a path that leaves the workspace refused before anything moves.
"""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sst_bringup.bag_scenarios import run_schedule
from sst_bringup.bringup import Bringup
from sst_kinematics.nodes.ik_node import IKNode
from sst_msgs_py.testing.ros import RosHarness, unique_name
from trajectory_msgs.msg import JointTrajectory

from sst_kinematics import (
    SSTDesign,
    inverse_kinematics,
    matrix_from_quaternion,
    matrix_from_zyz,
    quaternion_from_matrix,
)

pytestmark = pytest.mark.ros

DESIGN = SSTDesign.isotropic()
RATE = 200.0  # Hz
V_MAX = np.array([0.5, 1.2, 0.8])  # rad/s per actuator: different on every axis
A_MAX = np.array([4.0, 20.0, 9.0])  # rad/s^2
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)
"""Every command kept (a late stream tick sends several at once: the contract's depth could drop some)."""
NO_CAP = 100.0  # max_angular_velocity above anything these limits allow: the limits alone time the move


@pytest.fixture(scope="module")
def rig():
    with RosHarness() as h:
        node = h.add(IKNode(unique_name("ik_node"), namespace="interp", context=h.context,
                            parameter_overrides=[Parameter("interpolate", value=True),
                                                 Parameter("max_angular_velocity", value=NO_CAP),
                                                 Parameter("rate_hz", value=RATE),
                                                 Parameter("limits.max_velocity", value=V_MAX.tolist()),
                                                 Parameter("limits.max_acceleration", value=A_MAX.tolist())]))
        cmds = h.collect(JointState, "/interp/actuator_commands", DEEP)
        status = h.collect(DiagnosticStatus, "/interp/target_status", DEEP)
        plans = h.collect(JointTrajectory, "/interp/planned_trajectory")
        pub = h.publisher(Quaternion, "/interp/target_orientation")
        assert h.wait_for_subscribers(pub) and h.wait_for_publishers("/interp/actuator_commands")
        h.spin_for(0.3)
        yield h, node, cmds, status, plans, pub


def send(pub, q):
    pub.publish(Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def ik(R) -> np.ndarray:
    return np.asarray(inverse_kinematics(DESIGN, R).gamma)


def derivatives(cmds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, q_dot, q_ddot) by finite differences of the commands' stamps and positions."""
    ns = [stamp_ns(c) for c in cmds]
    t = np.array([(n - ns[0]) * 1e-9 for n in ns])  # from the first: exact in a double
    q = np.array([c.position for c in cmds])
    qd = np.diff(q, axis=0) / np.diff(t)[:, None]
    qdd = np.diff(qd, axis=0) / np.diff(t)[1:, None]
    return t, qd, qdd


def settle(h, node, cmds, final, timeout=10.0) -> None:
    assert h.spin_until(lambda: node._stream is None and cmds
                        and np.max(np.abs(np.array(cmds[-1].position) - final)) < 1e-12, timeout)
    h.spin_for(0.1)


def home_first(h, node, cmds, status):
    """Bring the set-point to the home pose (the previous test may have left it elsewhere), then clear."""
    home = matrix_from_zyz(*DESIGN.home_orientation_zyz)
    node._handle(Quaternion(**dict(zip("xyzw", map(float, quaternion_from_matrix(home))))), None)
    settle(h, node, cmds, ik(home))
    cmds.clear()
    status.clear()
    return home


@pytest.mark.parametrize("tight", [0, 1, 2])
def test_step_move_keeps_to_each_axis_limits_and_ends_at_the_ik_of_the_target(rig, tight):
    """Limits different on every axis, the ``tight`` axis the binding one (its velocity and acceleration limits the
    smallest for its travel): every axis within its own limits, the tight one at its velocity limit."""
    h, node, cmds, status, plans, pub = rig
    home = home_first(h, node, cmds, status)
    R1 = matrix_from_zyz(0.6, 0.75, 0.2)
    travel = np.abs(ik(R1) - ik(home))  # (0.038, 0.247, 0.075) rad
    v, a = np.array([1.5, 2.0, 1.7]), np.array([15.0, 25.0, 20.0])
    v[tight], a[tight] = 0.5 * travel[tight], 2.0 * travel[tight]  # ~2.2 s for it, < 0.3 s for the others
    node.set_parameters([Parameter("limits.max_velocity", value=v.tolist()),
                         Parameter("limits.max_acceleration", value=a.tolist())])
    try:
        send(pub, quaternion_from_matrix(R1))
        settle(h, node, cmds, ik(R1))
    finally:
        node.set_parameters([Parameter("limits.max_velocity", value=V_MAX.tolist()),
                             Parameter("limits.max_acceleration", value=A_MAX.tolist())])
    assert [s.message for s in status] == ["accepted", "done"]
    t, qd, qdd = derivatives(cmds)
    assert np.allclose(np.diff(t), 1.0 / RATE, atol=2e-9)  # one set-point per slot of the schedule
    peak_v, peak_a = np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)
    assert np.all(peak_v <= v * (1 + 1e-6)), (peak_v, v)
    assert np.all(peak_a <= a * 1.02), (peak_a, a)  # (a difference over two slots: the plan is checked at samples)
    assert peak_v[tight] > 0.9 * v[tight]  # time-optimal: the binding axis near its limit, not a slow crawl
    # no jump: the first command is the start (home) and the move starts and ends at rest
    assert np.max(np.abs(np.array(cmds[0].position) - ik(home))) < 1e-12
    assert np.all(np.abs(qd[0]) <= a / RATE) and np.all(np.abs(qd[-1]) <= a / RATE)  # from and to rest
    assert np.max(np.abs(np.array(cmds[-1].position) - ik(R1))) < 1e-12
    assert plans and len(plans[-1].points) == len(cmds)  # the plan published is what was streamed
    assert node.diagnostics.counters["targets_done"] >= 1


def test_second_target_mid_move_preempts_without_a_velocity_jump():
    """The second target lands mid-move at a fixed slot whatever the load: ik_node alone in the in-process bringup on
    lock-step simulated time (on wall time a stalled host can stream the whole move before the test sees 25
    commands). The commands follow the first plan up to the second target's time, then stop without a jump and
    move on one schedule to the second target, never reaching the first."""
    cmds: list[JointState] = []
    status: list[DiagnosticStatus] = []
    plans: list[JointTrajectory] = []
    overrides = {"interpolate": True, "max_angular_velocity": NO_CAP, "rate_hz": RATE,
                 "limits.max_velocity": V_MAX.tolist(), "limits.max_acceleration": A_MAX.tolist()}
    R1, R2 = matrix_from_zyz(0.6, 0.75, 0.2), matrix_from_zyz(0.9, 0.9, -0.2)  # gamma_2 turns back
    with Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, record=False, nodes=("ik_node",),
                 namespace="interp_preempt", sim_step=1.0 / RATE, overrides={"ik_node": overrides}) as b:
        probe = b.create_node("probe")
        probe.create_subscription(JointState, "actuator_commands", cmds.append, DEEP)
        probe.create_subscription(DiagnosticStatus, "target_status", status.append, DEEP)
        probe.create_subscription(JointTrajectory, "planned_trajectory", plans.append, DEEP)
        pub = probe.create_publisher(Quaternion, "target_orientation", DEEP)
        t0 = b.clock.now_ns
        t2 = t0 + 100_000_000 + 125_000_000  # 25 slots into the first move (the whole move takes ~0.9 s)
        run_schedule(b, [(t0 + 100_000_000, lambda: send(pub, quaternion_from_matrix(R1))),
                         (t2, lambda: send(pub, quaternion_from_matrix(R2)))], t0 + 3_000_000_000, False, "preempt")
    accepted = [s for s in status if s.message == "accepted"]
    assert len(accepted) == 2 and {kv.key: kv.value for kv in accepted[1].values}["preempted"] == "True"
    assert [s.message for s in status][-1] == "done"
    first = plans[0]  # the first move's plan, stamped with its sample 0
    plan_ns = [stamp_ns(first) + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
               for p in first.points]
    on_plan = [stamp_ns(c) == t_ns and np.max(np.abs(np.array(c.position) - p.positions)) < 1e-12
               for c, t_ns, p in zip(cmds, plan_ns, first.points)]
    assert False in on_plan, "the commands never left the first plan"
    seam = on_plan.index(False)  # the first command off the first plan: the stop's first slot
    assert seam >= 20  # the first plan, slot by slot (every command before the seam), until the second target came
    slot = round(1e9 / RATE)
    assert t2 - slot <= stamp_ns(cmds[seam]) <= t2  # pre-empted at the slot it arrived in (call_at: just before t2)
    assert not any(np.max(np.abs(np.array(c.position) - ik(R1))) < 1e-3 for c in cmds)  # never got to R1
    t, qd, qdd = derivatives(cmds)
    assert np.allclose(np.diff(t), 1.0 / RATE, atol=2e-9)  # one schedule across the pre-emption
    # across the seam (the jerk-limited stop, then the new move) the velocity changes at most A_MAX per second
    assert np.all(np.abs(qd).max(axis=0) <= V_MAX * (1 + 1e-6))
    assert np.all(np.abs(qdd).max(axis=0) <= A_MAX * 1.02), np.abs(qdd).max(axis=0)
    assert np.max(np.abs(np.array(cmds[-1].position) - ik(R2))) < 1e-12


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_max_angular_velocity_caps_the_tool_rate(rig):
    h, node, cmds, status, plans, pub = rig
    home = home_first(h, node, cmds, status)
    cap = 0.3
    node.set_parameters([Parameter("max_angular_velocity", value=cap)])
    try:
        R1 = matrix_from_zyz(0.6, 0.75, 0.2)
        angle = float(np.linalg.norm(_rotvec(home.T @ R1)))
        send(pub, quaternion_from_matrix(R1))
        settle(h, node, cmds, ik(R1))
        duration = (len(cmds) - 1) / RATE
        # the geodesic angle at <= cap rad/s takes >= angle / cap; the limits alone took well under it
        assert duration >= angle / cap - 1.0 / RATE
        assert duration < 1.6 * angle / cap  # the cap binds: not much slower than it allows
        _, qd, qdd = derivatives(cmds)
        assert np.all(np.abs(qd).max(axis=0) <= V_MAX * (1 + 1e-6))
        assert np.max(np.abs(np.array(cmds[-1].position) - ik(R1))) < 1e-12
    finally:
        node.set_parameters([Parameter("max_angular_velocity", value=NO_CAP)])


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (textbook axis-angle, independent of the node's code)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(angle))
    return angle * axis


def test_target_whose_path_leaves_the_workspace_is_refused(rig):
    h, node, cmds, status, plans, pub = rig
    a = matrix_from_zyz(0.451, 0.111, -0.425)
    b = matrix_from_zyz(0.698, 0.97, -0.949)
    for R in (a, b):  # both ends feasible: within the strokes, tool axis inside the base triangle
        assert inverse_kinematics(DESIGN, R).reachable and np.all(R[:, 2] >= 0)
    send(pub, quaternion_from_matrix(a))
    settle(h, node, cmds, ik(a))
    assert status[-1].message == "done"
    n = len(cmds)
    send(pub, quaternion_from_matrix(b))
    assert h.spin_until(lambda: status[-1].message.startswith("rejected"), 3.0)
    h.spin_for(0.2)
    assert len(cmds) == n  # nothing moved
    assert {kv.key: kv.value for kv in status[-1].values}["reason"] == "path_unreachable"

    # the straight path really leaves the feasible set somewhere (independent slerp and Eq. 1 sign)
    def slerp(q0, q1, s):
        if np.dot(q0, q1) < 0:
            q1 = -q1
        om = math.acos(min(1.0, float(np.dot(q0, q1))))
        return (math.sin((1 - s) * om) * q0 + math.sin(s * om) * q1) / math.sin(om)

    def feasible(R):
        sol = inverse_kinematics(DESIGN, R)
        side = np.einsum("ij,ij->i", np.cross(R[:, 2], sol.r), sol.t)
        return bool(sol.reachable) and bool(np.all(side >= -1e-12))

    qa, qb = quaternion_from_matrix(a), quaternion_from_matrix(b)
    assert not all(feasible(matrix_from_quaternion(slerp(qa, qb, s))) for s in np.linspace(0, 1, 201))
    # a target back toward home is accepted and streamed
    send(pub, quaternion_from_matrix(matrix_from_zyz(*DESIGN.home_orientation_zyz)))
    assert h.spin_until(lambda: len(cmds) > n + 3, 3.0)
