"""One definition of the actuator limits, read by both: a params file sets ``limits.*`` once under ``/**``; ik_node
plans under them and the simulated drive moves under them, per axis.

The in-process bringup on simulated time (lock-step: deterministic on a loaded host) with per-axis limits that
differ from axis to axis and from the defaults. From the joint_states: a jump (interpolate false, so nothing but the
drive limits the motion) moves every axis at, and never above, its own velocity limit; then a retimed trajectory,
planned at those limits, is followed within the path tolerance (the drive is not slower than the plan either): the
lag is measured here against planned_trajectory, and ik_node's own path check never stops it.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, Transform
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from sst_bringup.bringup import Bringup, default_params_file
from sst_kinematics.drive.limits import REMOVED_DRIVE_PARAMS
from sst_kinematics.nodes.motor_driver_node import MotorDriverNode
from sst_msgs_py.testing.ros import RosHarness, unique_name
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_from_zyz, quaternion_from_matrix

pytestmark = pytest.mark.ros

DESIGN = SSTDesign.isotropic()
V_MAX = [0.4, 1.1, 0.7]  # rad/s per actuator: not the defaults (3), different on every axis
A_MAX = [8.0, 30.0, 15.0]  # rad/s^2
PATH_TOLERANCE = 0.03  # rad
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)


def params_file(tmp_path: Path) -> Path:
    """The default params file with the limits changed once, under /** (nothing per node), and a stiffer servo
    loop (a following lag of 2 zeta / omega_n x velocity, well inside the path tolerance at these speeds)."""
    doc = yaml.safe_load(default_params_file().read_text())
    shared = doc["/**"]["ros__parameters"]
    shared["limits"] = {"max_velocity": V_MAX, "max_acceleration": A_MAX, "max_jerk": [1200.0] * 3}
    doc["/**/motor_driver_node"]["ros__parameters"]["servo"]["natural_frequency"] = 250.0
    doc["/**/ik_node"]["ros__parameters"].update({"retime": True, "path_tolerance": PATH_TOLERANCE})
    out = tmp_path / "limits.yaml"
    out.write_text(yaml.safe_dump(doc))
    return out


def stamp_ns(msg) -> int:
    return Time.from_msg(msg.header.stamp).nanoseconds


def quat(R) -> Quaternion:
    x, y, z, w = (float(v) for v in quaternion_from_matrix(R))
    return Quaternion(x=x, y=y, z=z, w=w)


def test_planner_and_drive_read_one_definition_and_the_drive_keeps_to_each_axis_limit(tmp_path):
    js: list[JointState] = []
    plans: list[JointTrajectory] = []
    status: list[DiagnosticStatus] = []
    with Bringup(params_file(tmp_path), sim_time=True, real_time_factor=0.0, start_paused=True, record=False,
                 compensate=False, without=("viz_node",), sim_step=0.002) as b:
        ik, drv = b.nodes["ik_node"], b.nodes["motor_driver_node"]
        # one definition: both nodes read the params file's /** limits
        for node in (ik, drv):
            assert [list(node.get_parameter(f"limits.{k}").value) for k in ("max_velocity", "max_acceleration")] \
                == [V_MAX, A_MAX], node.get_name()
        probe = b.create_node("probe")
        probe.create_subscription(JointState, "joint_states", js.append, DEEP)
        probe.create_subscription(JointTrajectory, "planned_trajectory", plans.append, DEEP)
        probe.create_subscription(DiagnosticStatus, "target_status", status.append, DEEP)
        target = probe.create_publisher(Quaternion, "target_orientation", DEEP)
        traj = probe.create_publisher(MultiDOFJointTrajectory, "target_trajectory", DEEP)
        b.wait_matched(20.0)
        b.resume()
        home = matrix_from_zyz(*DESIGN.home_orientation_zyz)
        R1 = matrix_from_zyz(0.2, 0.6, 0.5)  # gamma (0.62, 1.26, 0.61) from (0.785, 0.785, 0.785)
        g1 = np.asarray(inverse_kinematics(DESIGN, R1).gamma)

        # 1. a jump: the drive alone limits the motion, every axis at its own limit
        b.call_at(b.clock.now_ns * 1e-9 + 0.05, lambda: target.publish(quat(R1)))
        b.wait_for(lambda: js and np.max(np.abs(np.array(js[-1].position) - g1)) < 1e-4, 120.0, "the jump to settle")
        b.wait_sim(0.2, wall_timeout=60.0)
        jump = list(js)
        v = np.abs(np.array([m.velocity for m in jump])).max(axis=0)
        assert np.all(v <= np.array(V_MAX) * (1 + 1e-9)), v
        assert np.all(v >= 0.999 * np.array(V_MAX)), v  # each axis travels long enough to cruise at its limit
        t = np.array([stamp_ns(m) for m in jump]) * 1e-9
        q = np.array([m.position for m in jump])
        dt = np.diff(t)
        fd = np.abs(np.diff(q, axis=0) / dt[:, None]).max(axis=0)  # the positions agree with the velocities
        assert np.all(fd <= np.array(V_MAX) + 2 * 2 * np.pi / 2**20 / dt.min()), fd  # (+ two encoder counts)

        # 2. a trajectory back home, retimed at the limits: followed within the path tolerance
        n0, s0 = len(js), len(status)
        msg = MultiDOFJointTrajectory()
        msg.header.frame_id = "sst_base"
        msg.joint_names = ["sst_tool"]
        for k, R in enumerate((home,), start=1):
            p = MultiDOFJointTrajectoryPoint()
            p.transforms = [Transform(rotation=quat(R))]
            p.time_from_start.sec = k
            msg.points.append(p)
        b.call_at(b.clock.now_ns * 1e-9 + 0.05, lambda: traj.publish(msg))
        b.wait_for(lambda: any(s.message in ("done",) or s.message.startswith(("stopped", "rejected"))
                               for s in status[s0:]), 120.0, "the trajectory to end")
        b.wait_sim(0.3, wall_timeout=60.0)
        ends = [s.message for s in status[s0:] if s.message == "done" or s.message.startswith(("stopped", "rej"))]
        assert ends == ["done"], ends
        plan = plans[-1]
        t_plan = stamp_ns(plan) + np.array([p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec for p in plan.points])
        q_plan = np.array([p.positions for p in plan.points])
        qd_plan = np.abs(np.array([p.velocities for p in plan.points])).max(axis=0)
        assert np.max(qd_plan / V_MAX) > 0.9  # retimed: planned at the limits
        run = [m for m in js[n0:] if t_plan[0] <= stamp_ns(m) <= t_plan[-1]]
        assert len(run) > 100
        v = np.abs(np.array([m.velocity for m in run])).max(axis=0)
        assert np.all(v <= np.array(V_MAX) * (1 + 1e-9)), v
        lag = max(np.max(np.abs(np.array(m.position) - [np.interp(stamp_ns(m), t_plan, q_plan[:, i])
                                                        for i in range(3)])) for m in run)
        assert lag < PATH_TOLERANCE, lag


def test_the_drive_refuses_bad_limits_and_the_parameters_they_replaced():
    """A limit that is not 3 finite values > 0 is refused on set with the reason; a removed backend parameter
    that duplicated a limit refuses the start (in-process: ValueError; as a process: exit status 2), naming the
    limits.* parameter to use."""
    with RosHarness() as h:
        for name, replacement in REMOVED_DRIVE_PARAMS.items():
            value = [1.0, 1.0, 1.0] if name == "canopen.max_velocity" else 1.0
            with pytest.raises(ValueError, match=f"{name} was removed: set {replacement}"):
                MotorDriverNode(unique_name("motor_driver_node"), context=h.context,
                                parameter_overrides=[Parameter(name, value=value)])
        drv = h.add(MotorDriverNode(unique_name("motor_driver_node"), context=h.context,
                                    parameter_overrides=[Parameter("limits.max_velocity", value=V_MAX)]))
        assert list(drv.get_parameter("limits.max_velocity").value) == V_MAX
        for bad, why in (([1.0, 2.0], "exactly 3 values"), ([1.0, float("nan"), 1.0], "finite"),
                         ([1.0, 0.0, 1.0], "> 0"), ([1.0, -2.0, 1.0], "> 0"), ([float("inf")] * 3, "finite")):
            result = drv.set_parameters([Parameter("limits.max_acceleration", value=bad)])[0]
            assert not result.successful and why in result.reason, (bad, result.reason)
        assert list(drv.get_parameter("limits.max_acceleration").value) == [60.0] * 3
    run = subprocess.run([sys.executable, "-m", "sst_kinematics.nodes.motor_driver_node", "--ros-args", "-p",
                          "servo.max_velocity:=1.0"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "servo.max_velocity was removed: set limits.max_velocity" in run.stderr, run.stderr
