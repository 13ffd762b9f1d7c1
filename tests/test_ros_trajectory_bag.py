"""A recorded trajectory run (issue 23): ik_node, the sim drive and fk_node, recorded, then read back.

The in-process bringup on simulated time in lock-step (each tick settled on every message in flight, so the drive's
lag and the recording are the same on a loaded host), its recorder stamping with the header stamps; the inputs at
fixed simulated times. From the bag alone: the planned joint trajectory and the commands within the actuator limits
(velocity and acceleration, the commands by finite differences), the measured joint velocities within the velocity
limit, and the executed path (measured_orientation) within path_tolerance of the planned one (the FK of the planned
joints at each measurement's stamp, computed here); a velocity-servoing run's commands jerk-limited per tick.
"""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, Transform
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sst_bringup.bag_scenarios import run_schedule
from sst_bringup.bringup import Bringup
from sst_kinematics.drive.limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_VELOCITY
from sst_kinematics.so3.quaternions import matrix_from_quaternion, quaternion_from_matrix
from sst_kinematics.so3.rotvec import matrix_from_rotvec, relative_rotvec_from_matrices
from sst_kinematics.sst.mechanism import SSTMechanism
from sst_msgs_py.bag.reader import BagReader
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

NS = "tbag"
RATE = 100.0  # Hz, ik_node's set-point stream
DRIVE_RATE = 200.0  # Hz, the drive's joint_states
SIM_STEP = 0.005  # s, one drive cycle per tick
TOLERANCE = 0.03  # rad, ik_node's path_tolerance here (default 0.1): lock-step makes the drive's lag the same on
#                   a loaded host (about 0.014 rad at these speeds), so a tight bound holds and can catch a lag
MECH = SSTMechanism()
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)
TOPICS = ["actuator_commands", "joint_states", "planned_trajectory", "measured_orientation", "target_status"]


def ns(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def trajectory(rotvecs, times):
    msg = MultiDOFJointTrajectory(joint_names=["platform"])
    msg.header.frame_id = "sst_base"
    for phi, t in zip(rotvecs, times):
        q = quaternion_from_matrix(matrix_from_rotvec(np.asarray(phi, dtype=float)) @ MECH.home())
        tr = Transform(rotation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
        sec = int(t)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[tr], time_from_start=Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))))
    return msg


def lockstep(bag_dir, namespace: str, nodes: tuple[str, ...], topics: list[str], ik: dict) -> Bringup:
    """The nodes on simulated time in lock-step (paused until run_schedule resumes it), recorded into bag_dir."""
    return Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, sim_step=SIM_STEP, namespace=namespace,
                   nodes=(*nodes, "sst_record"), record=True, bag_dir=bag_dir,
                   overrides={"ik_node": {"rate_hz": RATE, **ik}, "motor_driver_node": {"rate_hz": DRIVE_RATE},
                              "sst_record": {"topics": ",".join(topics), "use_header_stamp": True}})


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A 3-point trajectory sent 0.5 s after the start, recorded to 0.5 s after its planned end."""
    bag_dir = tmp_path_factory.mktemp("traj") / "bag"
    status: list[DiagnosticStatus] = []
    with lockstep(bag_dir, NS, ("ik_node", "motor_driver_node", "fk_node"), TOPICS,
                  {"path_tolerance": TOLERANCE}) as b:
        probe = b.create_node("probe")
        probe.create_subscription(DiagnosticStatus, "target_status", status.append, DEEP)
        pub = probe.create_publisher(MultiDOFJointTrajectory, "target_trajectory", qos.profile(topics.TARGET_TRAJECTORY))
        t0 = b.clock.now_ns
        msg = trajectory([[0.15, 0.0, 0.0], [0.1, 0.12, 0.0], [-0.05, 0.05, 0.05]], [0.6, 1.2, 2.0])
        run_schedule(b, [(t0 + 500_000_000, lambda: pub.publish(msg))], t0 + 3_000_000_000, False, "trajectory")
    assert any(s.message == "done" for s in status), [s.message for s in status if s.message != "executing"]
    return BagReader(bag_dir), bag_dir


def decoded(bag, topic):
    return [m for _t, _lt, m in bag.decoded_messages([f"/{NS}/{topic}"])]


def test_recorded_run_keeps_to_the_limits(run):
    bag, _ = run
    plans = decoded(bag, "planned_trajectory")
    assert len(plans) == 1
    p = plans[0]
    v = np.array([pt.velocities for pt in p.points])
    a = np.array([pt.accelerations for pt in p.points])
    assert np.abs(v).max() <= DEFAULT_MAX_VELOCITY and np.abs(a).max() <= DEFAULT_MAX_ACCELERATION
    cmds = [c for c in decoded(bag, "actuator_commands") if ns(c) >= ns(p)]
    assert len(cmds) == len(p.points)
    q = np.array([c.position for c in cmds])
    assert np.allclose(q, [pt.positions for pt in p.points], atol=1e-12)
    dt = np.diff([ns(c) for c in cmds]) * 1e-9
    vd = np.diff(q, axis=0) / dt[:, None]
    ad = np.diff(vd, axis=0) / dt[1:, None]
    assert np.abs(vd).max() <= DEFAULT_MAX_VELOCITY * 1.001 and np.abs(ad).max() <= DEFAULT_MAX_ACCELERATION * 1.001
    js = decoded(bag, "joint_states")
    assert np.abs([m.velocity for m in js]).max() <= DEFAULT_MAX_VELOCITY + 1e-9
    ends = [s.message for s in decoded(bag, "target_status") if s.message != "executing"]
    assert [e.split(":")[0] for e in ends] == ["accepted", "done"], ends  # not stopped by ik_node's path check


def test_recorded_path_within_the_tolerance(run):
    bag, _ = run
    p = decoded(bag, "planned_trajectory")[0]
    t_plan = np.array([pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec for pt in p.points])
    q_plan = np.array([pt.positions for pt in p.points])
    meas = [m for m in decoded(bag, "measured_orientation") if 0 <= (ns(m) - ns(p)) * 1e-9 <= t_plan[-1]]
    assert len(meas) > 100  # the drive publishes at 200 Hz for 2 s
    t = np.array([(ns(m) - ns(p)) * 1e-9 for m in meas])
    qi = np.stack([np.interp(t, t_plan, q_plan[:, i]) for i in range(3)], axis=1)
    Rm = matrix_from_quaternion(np.array([[m.quaternion.x, m.quaternion.y, m.quaternion.z, m.quaternion.w]
                                          for m in meas]))
    fk = MECH.fk(qi, Rm)  # the planned orientation at each stamp, warm-started at the measured one
    assert np.all(fk.converged)
    err = np.array([np.linalg.norm(relative_rotvec_from_matrices(a, b)) for a, b in zip(fk.R, Rm)])
    assert err.max() <= TOLERANCE
    assert err.max() > 0.0  # the drive lags: the check can fail


def test_the_trajectory_plot_has_its_panels(run, tmp_path):
    from sst_msgs_py.bag.plot_trajectory import trajectory_figures, trajectory_runs
    bag, _ = run
    runs = trajectory_runs(bag)
    assert len(runs) == 1
    assert np.allclose(runs[0]["max_velocity"], DEFAULT_MAX_VELOCITY)
    assert np.allclose(runs[0]["max_acceleration"], DEFAULT_MAX_ACCELERATION)
    paths = trajectory_figures(bag, tmp_path / "run.png")
    assert [p.rsplit("/", 1)[-1] for p in paths] == ["run_trajectory0.png"]
    import os
    assert os.path.getsize(paths[0]) > 20_000


@pytest.fixture(scope="module")
def servo_run(tmp_path_factory):
    """A recorded velocity-servoing run: from 0.3 s, 1 s of twists at 50 Hz turning about the base z axis, then
    silence to 2.3 s."""
    from geometry_msgs.msg import TwistStamped
    bag_dir = tmp_path_factory.mktemp("servo") / "bag"
    name = "sbag"
    status: list[DiagnosticStatus] = []
    with lockstep(bag_dir, name, ("ik_node", "motor_driver_node"), ["actuator_commands", "joint_states",
                                                                     "target_status"], {}) as b:
        probe = b.create_node("probe")
        probe.create_subscription(DiagnosticStatus, "target_status", status.append, DEEP)
        pub = probe.create_publisher(TwistStamped, "target_twist", qos.profile(topics.TARGET_TWIST))

        def twist(t_ns: int) -> None:
            m = TwistStamped()
            m.header.stamp = Time(nanoseconds=t_ns).to_msg()
            m.header.frame_id = "sst_base"
            m.twist.angular.z = 0.4
            pub.publish(m)

        t0 = b.clock.now_ns
        schedule = [(t, lambda t=t: twist(t)) for t in t0 + 300_000_000 + 20_000_000 * np.arange(50)]
        run_schedule(b, schedule, t0 + 2_300_000_000, False, "servo")
    assert any(s.message.startswith("servo stopped") for s in status), [s.message for s in status]
    return BagReader(bag_dir), name


def test_recorded_servo_run_is_jerk_limited(servo_run):
    """Per tick (the servo's step is 1/rate_hz whatever the wall clock): velocity, acceleration and jerk of the
    recorded commands within the default limits; the measured joint velocities within the velocity limit."""
    from sst_kinematics.drive.limits import DEFAULT_MAX_JERK
    bag, ns = servo_run
    q = np.array([m.position for _t, _lt, m in bag.decoded_messages([f"/{ns}/actuator_commands"])])
    assert len(q) > 80
    v = np.diff(q, axis=0) * RATE
    a = np.diff(v, axis=0) * RATE
    j = np.diff(a, axis=0) * RATE
    assert np.abs(v).max() <= DEFAULT_MAX_VELOCITY and np.abs(a).max() <= DEFAULT_MAX_ACCELERATION * 1.001
    assert np.abs(j).max() <= DEFAULT_MAX_JERK * 1.001
    assert np.abs(v).max() > 0.1  # it moved
    js = [m for _t, _lt, m in bag.decoded_messages([f"/{ns}/joint_states"])]
    assert np.abs([m.velocity for m in js]).max() <= DEFAULT_MAX_VELOCITY + 1e-9
