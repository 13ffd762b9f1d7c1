"""The node suite driving the 3-RRR (``mechanism: rrr``) over real DDS: IK commands, the closed loop, rejections,
parameter validation, markers."""

import math
import re

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Quaternion, QuaternionStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sst_kinematics.nodes.fk_node import FKNode
from sst_kinematics.nodes.ik_node import IKNode
from sst_kinematics.nodes.motor_driver_node import MotorDriverNode
from sst_kinematics.nodes.viz_node import VizNode
from sst_kinematics.rrr.design import RRRDesign
from sst_kinematics.rrr.ik import inverse_kinematics
from sst_msgs_py.testing.ros import RosHarness, latest_status, q_of, quat_angle, status_values, unique_name
from visualization_msgs.msg import MarkerArray

from sst_kinematics import matrix_from_rotvec, quaternion_from_matrix

pytestmark = pytest.mark.ros

AGILE = RRRDesign.agile_eye()
MIXED = RRRDesign.from_degrees(80, 95, 50, 60)
SHORT = RRRDesign.from_degrees(60, 60, 45, 45)  # angle(u_i, v_i) <= 120 deg: big tilts open a leg


DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL, depth=1)


def rrr_params(design: RRRDesign, mode: str = "+++", **extra) -> list[Parameter]:
    out = [Parameter("mechanism", value="rrr"), Parameter("rrr.mode", value=mode)]
    out += [Parameter(f"rrr.{k}", value=float(getattr(design, k))) for k in ("alpha1", "alpha2", "beta1", "beta2")]
    return out + [Parameter(k, value=v) for k, v in extra.items()]


def quat_msg(R) -> Quaternion:
    q = quaternion_from_matrix(R)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def closure_residual(design: RRRDesign, R, theta) -> float:
    """max |w_i . v_i - cos alpha2| from the geometry written out here (not the library's IK)."""
    worst = 0.0
    for i in range(3):
        eta = 2 * math.pi * i / 3
        u = np.array([math.sin(design.beta1) * math.cos(eta), math.sin(design.beta1) * math.sin(eta),
                      math.cos(design.beta1)])
        t = np.array([-math.sin(eta), math.cos(eta), 0.0])
        e = np.cross(u, t)
        w = math.cos(design.alpha1) * u + math.sin(design.alpha1) * (math.cos(theta[i]) * t + math.sin(theta[i]) * e)
        v = np.asarray(R) @ design.v0[i]
        worst = max(worst, abs(float(w @ v) - math.cos(design.alpha2)))
    return worst


@pytest.fixture(scope="module")
def h():
    with RosHarness() as harness:
        yield harness


def test_commands_equal_the_library_ik_in_the_set_working_mode(h):
    ik = h.add(IKNode(unique_name("ik_node"), context=h.context, parameter_overrides=rrr_params(MIXED, "+-+")))
    cmds = h.collect(JointState, "actuator_commands")
    status = h.collect(DiagnosticStatus, "target_status")
    pub = h.publisher(Quaternion, "target_orientation")
    assert h.wait_for_subscribers(pub, 1)
    for rv in ([0.1, 0.2, 0.05], [0.3, -0.1, 0.2], [-0.2, 0.1, -0.3]):
        R = matrix_from_rotvec(rv)
        n = len(cmds)
        pub.publish(quat_msg(R))
        assert h.spin_until(lambda n=n: len(cmds) > n, 3.0)
        expected = inverse_kinematics(MIXED, R, "+-+").theta
        got = np.array(cmds[-1].position)
        assert list(cmds[-1].name) == ["gamma_1", "gamma_2", "gamma_3"]
        assert np.max(np.abs(got - expected)) < 1e-12
        assert closure_residual(MIXED, R, got) < 1e-9
        # the other working mode of leg 2 is a different command: the mode really is the one set
        assert abs(inverse_kinematics(MIXED, R, "+++").theta[1] - got[1]) > 0.1
    assert h.spin_until(lambda: len(status) >= 3, 2.0)
    assert all(s.level == DiagnosticStatus.OK for s in status[-3:])
    # the 3-RRR's joints are reported under their own symbol theta, not the SST's gamma
    vals = status_values(status[-1])
    assert "gamma" not in vals and vals["mode"] == "+-+"
    theta = np.array([float(x) for x in vals["theta"].split(",")])
    assert np.allclose(theta, cmds[-1].position, atol=0.0, rtol=0.0)
    h.remove(ik)


def test_unreachable_target_rejected_with_the_leg_named(h):
    ik = h.add(IKNode(unique_name("ik_node"), context=h.context, parameter_overrides=rrr_params(SHORT)))
    cmds = h.collect(JointState, "actuator_commands")
    status = h.collect(DiagnosticStatus, "target_status")
    pub = h.publisher(Quaternion, "target_orientation")
    assert h.wait_for_subscribers(pub, 1)
    R_bad = matrix_from_rotvec([2.0, 0.0, 0.0])
    # independent: leg 2's axes u_2, v_2 are further apart than the two links can reach (120 deg)
    v2 = R_bad @ SHORT.v0[1]
    u2 = np.array([math.sin(SHORT.beta1) * math.cos(2 * math.pi / 3), math.sin(SHORT.beta1) * math.sin(2 * math.pi / 3),
                   math.cos(SHORT.beta1)])
    excess = math.acos(float(u2 @ v2)) - math.radians(120.0)
    assert excess > 0.01
    pub.publish(quat_msg(R_bad))
    assert h.spin_until(lambda: len(status) >= 1, 3.0)
    h.spin_for(0.2)
    s = status[-1]
    assert s.level == DiagnosticStatus.WARN and status_values(s)["reason"] == "unreachable"
    assert "leg 2 cannot close" in s.message and "above" in s.message and "leg 1" not in s.message, s.message
    said = float(re.search(r"is ([0-9.eE+-]+) rad above", s.message).group(1))
    assert said == pytest.approx(excess, rel=1e-5)
    assert not cmds
    assert ik.diagnostics.rejections["unreachable"] == 1
    # a good target afterwards gives exactly one command
    pub.publish(quat_msg(matrix_from_rotvec([0.2, 0.1, 0.0])))
    assert h.spin_until(lambda: len(cmds) == 1, 3.0)
    h.spin_for(0.2)
    assert len(cmds) == 1 and status[-1].level == DiagnosticStatus.OK
    h.remove(ik)


def call_set(h, node_name: str, params: list[Parameter]):
    client = h.probe.create_client(SetParameters, f"/{node_name}/set_parameters")
    assert client.wait_for_service(timeout_sec=3.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert h.spin_until(fut.done, 3.0)
    h.probe.destroy_client(client)
    return fut.result().results


def test_invalid_rrr_parameters_refused_old_values_kept(h):
    design = RRRDesign(1.5, 0.1, 0.9553, 0.9553)  # the dyad closes only [1.4, 1.6] rad
    name = unique_name("ik_node")
    ik = h.add(IKNode(name, context=h.context, parameter_overrides=rrr_params(design)))
    before = ik.mechanism.rrr
    bad = [
        [Parameter("rrr.beta1", value=0.2)],  # each in range, but no coaxial pose closes the legs (Eq. 2)
        [Parameter("rrr.alpha1", value=3.5)],  # out of (0, pi)
        [Parameter("rrr.mode", value="+x+")],
        [Parameter("mechanism", value="sst")],  # read-only
    ]
    for params in bad:
        (res,) = call_set(h, name, params)
        assert not res.successful and res.reason, params
        assert ik.mechanism.rrr.design == before.design and list(ik.mechanism.rrr.mode) == [1, 1, 1]
    assert ik.get_parameter("rrr.beta1").value == pytest.approx(0.9553)
    assert ik.get_parameter("mechanism").value == "rrr"
    assert "Eq. 2" in call_set(h, name, bad[0])[0].reason
    # a valid change is taken
    (res,) = call_set(h, name, [Parameter("rrr.mode", value="-++")])
    assert res.successful and list(ik.mechanism.rrr.mode) == [-1, 1, 1]
    h.remove(ik)


def test_invalid_rrr_design_at_start_is_refused():
    from rclpy.exceptions import InvalidParameterValueException

    with RosHarness() as h2, pytest.raises(InvalidParameterValueException, match="rrr"):
        IKNode(unique_name("ik_node"), context=h2.context,
               parameter_overrides=rrr_params(AGILE) + [Parameter("rrr.mode", value="++")])


def test_driver_faults_name_the_rrr_joints_theta(h):
    """The 3-RRR's joints are theta_i in the drive's faults (the SST's are gamma_i); the names on the wire
    stay gamma_1..3 (docs/mechanism_interface.md). A fault present at activation fails it into ErrorProcessing."""
    diags = h.collect(DiagnosticArray, "/diagnostics")
    js = h.collect(JointState, "joint_states")
    drv = h.add(MotorDriverNode(unique_name("motor_driver_node"), context=h.context, parameter_overrides=rrr_params(
        AGILE, autostart=True, **{"fault.stall": [False, True, False]})))
    assert drv.lifecycle_state == "unconfigured"
    assert h.spin_until(lambda: (s := latest_status(diags, drv.get_name())) is not None
                        and s.level == DiagnosticStatus.ERROR, 5.0)
    status = latest_status(diags, drv.get_name())
    assert status.message.startswith("unconfigured: fault in activate: stall: theta_2 blocked at"), status.message
    assert status_values(status)["last_failure"].startswith("fault in activate: stall: theta_2")
    drv.set_parameters([Parameter("fault.stall", value=[False, False, False])])
    assert drv.bring_up()
    assert h.spin_until(lambda: len(js) > 0, 5.0)
    assert list(js[-1].name) == ["gamma_1", "gamma_2", "gamma_3"]
    h.remove(drv)


def test_closed_loop_settles_on_rrr_targets_across_the_angle_wrap(h):
    fast = {"limits.max_velocity": [6.0] * 3}
    ik = h.add(IKNode(unique_name("ik_node"), context=h.context, parameter_overrides=rrr_params(AGILE)))
    drv = h.add(MotorDriverNode(unique_name("motor_driver_node"), context=h.context,
                                parameter_overrides=rrr_params(AGILE, **fast, rate_hz=250.0, autostart=True)))
    fk = h.add(FKNode(unique_name("fk_node"), context=h.context, parameter_overrides=rrr_params(AGILE)))
    viz = h.add(VizNode(unique_name("viz_node"), context=h.context, parameter_overrides=rrr_params(AGILE)))
    js = h.collect(JointState, "joint_states")
    meas = h.collect(QuaternionStamped, "measured_orientation")
    markers = h.collect(MarkerArray, "markers")
    pub = h.publisher(Quaternion, "target_orientation")
    assert h.wait_for_subscribers(pub, 2)
    # the drive starts at the home pose R = I, where the Agile Eye's theta_i = 3 pi / 4
    assert h.spin_until(lambda: len(meas) > 0, 5.0)
    assert quat_angle(q_of(meas[-1]), [0, 0, 0, 1]) < 1e-5
    assert np.allclose(js[-1].position, 3 * math.pi / 4, atol=1e-5)
    # targets whose theta_i cross +-pi: the drive goes the short way (no jump of ~2 pi through the home angles)
    for rv in ([0.4, -0.3, 0.2], [0.3, 0.2, 1.0], [0.2, -0.2, 0.9], [0.0, 0.0, -0.6]):
        R = matrix_from_rotvec(rv)
        q_t = quaternion_from_matrix(R)
        n_js = len(js)
        pub.publish(quat_msg(R))
        ok = h.spin_until(lambda q_t=q_t: meas and quat_angle(q_of(meas[-1]), q_t) < 1e-4
                          and fk.diagnostics.counters["measurements_published"] > 0, 6.0)
        assert ok, f"{rv}: did not settle, error {quat_angle(q_of(meas[-1]), q_t)}"
        h.spin_for(0.1)
        assert quat_angle(q_of(meas[-1]), q_t) < 1e-4
        theta = inverse_kinematics(AGILE, R).theta
        wrapped = np.angle(np.exp(1j * (np.array(js[-1].position) - theta)))
        assert np.max(np.abs(wrapped)) < 1e-4
        assert all(-math.pi < p <= math.pi for m in js[n_js:] for p in m.position)
        speeds = np.abs([v for m in js[n_js:] for v in m.velocity])
        assert speeds.max() <= 6.0 + 1e-9
        # the short way round: about the wrapped distance travelled (the long way would be 2 pi minus it)
        path = np.array([m.position for m in js[n_js - 1:]])
        travelled = np.sum(np.abs(np.angle(np.exp(1j * np.diff(path, axis=0)))), axis=0)
        shortest = np.abs(np.angle(np.exp(1j * (path[-1] - path[0]))))
        assert np.all(travelled < shortest + 0.3), (travelled, shortest)  # servo overshoot allowed
    assert fk.diagnostics.rejections["no_convergence"] == 0
    assert drv.diagnostics.rejections.total() == 0 and ik.diagnostics.rejections.total() == 0
    # the markers draw the 3-RRR at the measured pose: distal links end on v_i = R v0_i
    assert h.spin_until(lambda: len(markers) > 0, 2.0)
    h.spin_for(0.1)
    by_ns = {}
    for m in markers[-1].markers:
        by_ns.setdefault(m.ns, []).append(m)
    assert {"sphere", "base_axes", "proximal_links", "distal_links", "platform", "tool_axis"} <= set(by_ns)
    R_meas = matrix_from_rotvec([0.0, 0.0, -0.6])
    for i, m in enumerate(sorted(by_ns["distal_links"], key=lambda m: m.id)):
        end = np.array([m.points[-1].x, m.points[-1].y, m.points[-1].z])
        assert np.allclose(end, R_meas @ AGILE.v0[i], atol=1e-3)
        start = np.array([m.points[0].x, m.points[0].y, m.points[0].z])
        assert math.degrees(math.acos(np.clip(start @ end, -1, 1))) == pytest.approx(90.0, abs=0.1)
    for m in by_ns["base_axes"]:
        tip = np.array([m.points[-1].x, m.points[-1].y, m.points[-1].z])
        assert math.degrees(math.acos(tip[2])) == pytest.approx(math.degrees(AGILE.beta1), abs=1e-6)
    for node in (viz, fk, drv, ik):
        h.remove(node)


def test_interpolated_step_move_follows_the_geodesic_from_home_under_the_limits(h):
    """The 3-RRR through the same step-move code: every command the IK of a point of the geodesic from home (the
    path parameter non-decreasing), each axis within its own velocity limit, the last the IK of the target."""
    rate, v_max = 200.0, np.array([0.6, 0.9, 0.4])
    ik = h.add(IKNode(unique_name("ik_node"), context=h.context,
                      parameter_overrides=rrr_params(MIXED, "+-+", interpolate=True, rate_hz=rate,
                                                     max_angular_velocity=100.0,
                                                     **{"limits.max_velocity": v_max.tolist()})))
    cmds = h.collect(JointState, "actuator_commands", DEEP)
    pub = h.publisher(Quaternion, "target_orientation")
    assert h.wait_for_subscribers(pub, 1)
    rv = np.array([0.25, -0.1, 0.2])  # from home R = I the geodesic is Exp(s rv), s in [0, 1]
    final = inverse_kinematics(MIXED, matrix_from_rotvec(rv), "+-+").theta
    pub.publish(quat_msg(matrix_from_rotvec(rv)))
    assert h.spin_until(lambda: ik._stream is None and cmds and np.max(np.abs(np.array(cmds[-1].position) - final))
                        < 1e-12, 5.0)
    h.spin_for(0.2)
    q = np.array([m.position for m in cmds])
    assert np.all(np.abs(np.diff(q, axis=0)).max(axis=0) * rate <= v_max * (1 + 1e-6))
    grid = np.linspace(0.0, 1.0, 4001)
    on_path = np.array([inverse_kinematics(MIXED, matrix_from_rotvec(s * rv), "+-+").theta for s in grid])
    s_of = []
    for k, p in enumerate(q):  # the nearest geodesic point: the command lies on the path (spline error only)
        d = np.max(np.abs(on_path - p), axis=1)
        s_of.append(grid[int(np.argmin(d))])
        assert d.min() < 1e-4, k
    assert np.all(np.diff(s_of) >= -1e-3) and s_of[0] == 0.0 and s_of[-1] == 1.0
    h.remove(ik)
