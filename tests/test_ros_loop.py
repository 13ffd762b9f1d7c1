"""The drive, the FK and the closed loop ik_node -> motor_driver_node -> fk_node over real DDS."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Quaternion, QuaternionStamped, Vector3Stamped
from lifecycle_msgs.msg import TransitionEvent
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sst_kinematics.drive.servo_model import ServoModel, ServoParams
from sst_kinematics.nodes.fk_node import FKNode
from sst_kinematics.nodes.ik_node import IKNode
from sst_kinematics.nodes.motor_driver_node import MotorDriverNode
from sst_kinematics.nodes.viz_node import VizNode
from sst_msgs_py.conversions import joint_state
from sst_msgs_py.testing.ros import RosHarness, latest_status, q_of, quat_angle, unique_name
from visualization_msgs.msg import Marker, MarkerArray

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_from_zyz, quaternion_from_matrix
from sst_msgs_py import qos

pytestmark = pytest.mark.ros

DESIGN = SSTDesign.isotropic()
NAMES = ["gamma_1", "gamma_2", "gamma_3"]


@pytest.fixture(scope="module")
def loop():
    with RosHarness() as h:
        ik = h.add(IKNode(unique_name("ik_node"), context=h.context))
        drv = h.add(MotorDriverNode(unique_name("motor_driver_node"), context=h.context,
                                    parameter_overrides=[Parameter("rate_hz", value=200.0),
                                                         Parameter("autostart", value=True)]))
        fk = h.add(FKNode(unique_name("fk_node"), context=h.context,
                          parameter_overrides=[Parameter("stale_timeout", value=0.3)]))
        viz = h.add(VizNode(unique_name("viz_node"), context=h.context))
        ns = type("Loop", (), {})()
        ns.h, ns.ik, ns.drv, ns.fk, ns.viz = h, ik, drv, fk, viz
        ns.js = h.collect(JointState, "joint_states")
        ns.meas = h.collect(QuaternionStamped, "measured_orientation")
        ns.err = h.collect(Vector3Stamped, "tracking_error")
        ns.markers = h.collect(MarkerArray, "markers")
        ns.diags = h.collect(DiagnosticArray, "/diagnostics")
        ns.target = h.publisher(Quaternion, "target_orientation")
        ns.cmd = h.publisher(JointState, "actuator_commands")
        assert h.wait_for_subscribers(ns.target, 2)  # ik_node and fk_node
        assert h.wait_for_subscribers(ns.cmd, 1)
        assert h.spin_until(lambda: len(ns.meas) > 0, 5.0)
        yield ns


def settle(loop, gamma, tol=1e-4, timeout=4.0) -> bool:
    return loop.h.spin_until(lambda: loop.js and np.max(np.abs(np.array(loop.js[-1].position) - gamma)) < tol,
                             timeout)


def test_driver_starts_at_home_and_fk_measures_the_home_pose(loop):
    home_q = quaternion_from_matrix(matrix_from_zyz(*DESIGN.home_orientation_zyz))
    assert quat_angle(q_of(loop.meas[-1]), home_q) < 1e-5
    assert loop.meas[-1].header.frame_id == "sst_base"
    js = loop.js[-1]
    assert list(js.name) == NAMES and len(js.velocity) == 3 and len(js.effort) == 3


def test_closed_loop_settles_on_the_target(loop):
    for R in (matrix_from_zyz(0.7, 0.9, 0.1), matrix_from_zyz(0.9, 1.0, -0.2)):
        q = quaternion_from_matrix(R)
        loop.target.publish(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
        ok = loop.h.spin_until(lambda q=q: loop.meas and quat_angle(q_of(loop.meas[-1]), q) < 1e-4
                               and loop.err and np.linalg.norm([loop.err[-1].vector.x, loop.err[-1].vector.y,
                                                                loop.err[-1].vector.z]) < 1e-4, 5.0)
        assert ok, f"did not settle: {quat_angle(q_of(loop.meas[-1]), q)}"
        # joint_states are at the IK of the target (within the encoder resolution)
        gamma = inverse_kinematics(DESIGN, R).gamma
        assert settle(loop, gamma, tol=1e-5)
        loop.h.spin_for(0.1)
        assert quat_angle(q_of(loop.meas[-1]), q) < 2e-5
        assert np.max(np.abs([v for m in loop.js[-400:] for v in m.velocity])) <= 3.0 + 1e-9
        assert loop.err[-1].header.frame_id == "sst_base"


def test_an_infeasible_target_does_not_become_the_tracking_reference(loop):
    R = matrix_from_zyz(0.8, 0.95, 0.0)
    q = quaternion_from_matrix(R)
    loop.target.publish(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
    assert settle(loop, inverse_kinematics(DESIGN, R).gamma, tol=1e-5)
    before = loop.fk.diagnostics.counters["targets_ignored.unreachable"]
    bad = quaternion_from_matrix(matrix_from_zyz(-0.5, 0.9, 0.0))  # outside the strokes: ik_node refuses it
    loop.target.publish(Quaternion(x=bad[0], y=bad[1], z=bad[2], w=bad[3]))
    assert loop.h.spin_until(lambda: loop.fk.diagnostics.counters["targets_ignored.unreachable"] == before + 1, 3.0)
    n = len(loop.err)
    assert loop.h.spin_until(lambda: len(loop.err) > n + 5, 3.0)
    e = loop.err[-1].vector
    assert np.linalg.norm([e.x, e.y, e.z]) < 1e-4


def test_tracking_error_is_the_rotation_from_measured_to_target(loop):
    R_t = matrix_from_zyz(0.6, 0.85, 0.0)
    q_t = quaternion_from_matrix(R_t)
    loop.target.publish(Quaternion(x=q_t[0], y=q_t[1], z=q_t[2], w=q_t[3]))
    # catch it mid-motion: error well above the settled level
    assert loop.h.spin_until(lambda: loop.err and np.linalg.norm([loop.err[-1].vector.x, loop.err[-1].vector.y,
                                                                  loop.err[-1].vector.z]) > 1e-3, 3.0)
    e = loop.err[-1]
    m = next(m for m in reversed(loop.meas) if m.header.stamp == e.header.stamp)
    phi = np.array([e.vector.x, e.vector.y, e.vector.z])
    # Exp(phi) R_m == R_t via the quaternion product (independent of the library's Log)
    ang = np.linalg.norm(phi)
    dq = np.r_[np.sin(ang / 2) * phi / ang, np.cos(ang / 2)]
    qm = q_of(m)
    x1, y1, z1, w1 = dq
    x2, y2, z2, w2 = qm
    prod = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    assert quat_angle(prod, q_t) < 1e-9
    assert settle(loop, inverse_kinematics(DESIGN, R_t).gamma)


def test_driver_follows_a_direct_command_and_rejects_bad_ones(loop):
    gamma = np.array([0.6, 0.9, 0.7])
    loop.cmd.publish(joint_state(NAMES, gamma))
    assert settle(loop, gamma)
    bad = [
        JointState(name=["gamma_1", "gamma_2"], position=[0.1, 0.2]),
        JointState(name=NAMES, position=[0.1, 0.2]),
        JointState(name=NAMES, position=[0.1, math.nan, 0.2]),
        JointState(name=NAMES, position=[]),
        JointState(name=NAMES, position=[0.1, 2.0, 0.2]),
    ]
    counts = loop.drv.diagnostics.rejections
    before = sum(counts.values())
    for msg in bad:
        loop.cmd.publish(msg)
    assert loop.h.spin_until(lambda: sum(counts.values()) >= before + len(bad), 5.0)
    loop.h.spin_for(0.2)
    assert np.max(np.abs(np.array(loop.js[-1].position) - gamma)) < 1e-4  # still where it was
    assert all(np.all(np.isfinite(m.position)) for m in loop.js)
    assert counts["wrong_names"] == 1 and counts["wrong_length"] == 1 and counts["nan"] == 1
    assert counts["missing_field"] == 1 and counts["out_of_stroke"] == 1
    # a good command right after is followed
    gamma2 = np.array([0.7, 0.8, 0.75])
    loop.cmd.publish(joint_state(list(reversed(NAMES)), gamma2[::-1]))
    assert settle(loop, gamma2)


def test_markers_show_the_device(loop):
    assert settle(loop, np.array(loop.drv.cycle.setpoint), tol=1e-5)
    loop.h.spin_for(0.3)  # at rest: the newest markers and joint state agree
    assert len(loop.markers) > 0
    arr = loop.markers[-1]
    by_ns = {}
    for m in arr.markers:
        by_ns.setdefault(m.ns, []).append(m)
    assert set(by_ns) == {"sphere", "base_arcs", "star_arcs", "actuator_links", "tool_axis"}
    assert by_ns["sphere"][0].scale.x == pytest.approx(2 * DESIGN.radius)
    for i, m in enumerate(by_ns["base_arcs"]):
        first, last = m.points[0], m.points[-1]
        assert np.allclose([first.x, first.y, first.z], DESIGN.radius * np.eye(3)[i])
        assert np.allclose([last.x, last.y, last.z], DESIGN.radius * np.eye(3)[(i + 1) % 3])
        assert all(abs(math.hypot(p.x, p.y, p.z) - DESIGN.radius) < 1e-12 for p in m.points)
    # the actuator link ends at the slider r_i = cos(g) v_i + sin(g) u_i of the measured gamma (at rest: viz_node,
    # whose 30 Hz timer a busy host runs late, draws the latest joint state it has taken, so wait for that one)

    def links_at_measured_gamma() -> bool:
        js = np.array(loop.js[-1].position)
        links = [m for m in loop.markers[-1].markers if m.ns == "actuator_links"]
        for i, m in enumerate(links):
            end = m.points[-1]
            v = np.eye(3)[i]
            u = np.cross(np.cross(v, np.eye(3)[(i + 1) % 3]), v)
            if not np.allclose([end.x, end.y, end.z], math.cos(js[i]) * v + math.sin(js[i]) * u, atol=1e-3):
                return False
        return len(links) == 3
    assert loop.h.spin_until(links_at_measured_gamma, 5.0)
    assert all(m.header.frame_id == "sst_base" for m in arr.markers)
    # line widths: links twice the base arcs (line_width 0.01 of the radius), the tool an arrow
    width = 0.01 * DESIGN.radius
    assert all(m.scale.x == pytest.approx(width) for m in by_ns["base_arcs"] + by_ns["star_arcs"])
    assert all(m.scale.x == pytest.approx(2 * width) for m in by_ns["actuator_links"])
    tool = by_ns["tool_axis"][0]
    assert tool.type == Marker.ARROW and (tool.scale.x, tool.scale.y) == pytest.approx((width, 2 * width))


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _recover(loop, **clear) -> None:
    """Clear the injected fault and bring the drive back by lifecycle transitions (the only way back)."""
    loop.drv.set_parameters([Parameter(k.replace("__", "."), value=v) for k, v in clear.items()])
    assert loop.drv.bring_up(), loop.drv.failure
    assert loop.drv.failure is None
    n = len(loop.js)
    assert loop.h.spin_until(lambda: len(loop.js) > n + 5, 3.0)


@pytest.mark.parametrize(("param", "reason", "axis"), [("fault.stall", "stall", 1),
                                                       ("fault.encoder_dropout", "encoder_lost", 0)])
def test_a_drive_fault_mid_move_stops_every_axis_and_ends_in_error_processing(loop, param, reason, axis):
    """A fault the sim backend raises (an injected stall / encoder loss) while every axis is moving: the drive
    e-stops every axis (the model is left at rest, its set-point where it stopped, not at the target), goes
    active -> deactivating -> errorprocessing -> unconfigured with the reason on /diagnostics, and publishes
    nothing stamped after the fault; fk_node sees no more data (STALE). Only configure + activate bring it back."""
    events = loop.h.collect(TransitionEvent, f"{loop.drv.get_fully_qualified_name()}/transition_event", qos.RELIABLE)
    loop.h.spin_for(0.2)
    loop.drv.set_parameters([Parameter("limits.max_velocity", value=[0.1] * 3)])  # >= 2 s of travel on every axis
    start = np.array(loop.js[-1].position)
    target = start + np.array([0.3, 0.25, 0.2])
    loop.cmd.publish(joint_state(NAMES, target))
    assert loop.h.spin_until(lambda: np.min(np.abs(np.array(loop.js[-1].position) - start)) > 0.01, 5.0)
    model = loop.drv.model  # the sim's servo model, kept to look at after the drive released it
    mask = [False] * 3
    mask[axis] = True
    try:
        loop.drv.set_parameters([Parameter(param, value=mask)])
        assert loop.h.spin_until(lambda: loop.drv.lifecycle_state == "unconfigured", 10.0)
        t_down = loop.drv.get_clock().now().nanoseconds * 1e-9
        labels = [e.goal_state.label for e in events]
        assert loop.h.spin_until(lambda: [e.goal_state.label for e in events][-3:]
                                 == ["deactivating", "errorprocessing", "unconfigured"], 10.0), labels
        assert loop.drv.failure.startswith(f"fault in cycle: {reason}: gamma_{axis + 1}")
        # every axis stopped dead where it was, its goal there: none driven on toward the target
        assert np.all(model.velocity == 0.0) and np.array_equal(model.command, model.position)
        assert np.any(np.abs(model.position - target) > 0.01)  # (stopped mid-move: the goal is not the target)
        assert loop.drv.model is None and loop.drv.backend is None  # the bus is closed
        n_diags = len(loop.diags)  # a status published from now on (an older one may still be the latest)
        assert loop.h.spin_until(lambda: (s := latest_status(loop.diags[n_diags:], loop.drv.get_name())) is not None
                                 and s.level == DiagnosticStatus.ERROR, 10.0)
        status = latest_status(loop.diags[n_diags:], loop.drv.get_name())
        assert status.message.startswith(f"unconfigured: fault in cycle: {reason}: gamma_{axis + 1}"), status.message
        assert loop.h.spin_until(lambda: (s := latest_status(loop.diags, loop.fk.get_name())) is not None
                                 and s.level == DiagnosticStatus.STALE, 10.0)
        loop.h.spin_for(0.3)
        # nothing published after the fault: by stamp (what was in flight at the fault is older than t_down)
        assert max(stamp_s(m) for m in loop.js) <= t_down
        assert np.any(np.abs(np.array(max(loop.js, key=stamp_s).position) - target) > 0.01)
        assert loop.cmd.get_subscription_count() == 0 or loop.h.spin_until(
            lambda: loop.cmd.get_subscription_count() == 0, 10.0)  # unconfigured: no command subscription
    finally:
        loop.drv.set_parameters([Parameter("limits.max_velocity", value=[3.0] * 3)])
        _recover(loop, **{param.replace(".", "__"): [False] * 3})
    assert loop.h.spin_until(lambda: latest_status(loop.diags, loop.fk.get_name()).level == DiagnosticStatus.OK,
                             3.0)
    gamma = np.array([0.7, 0.8, 0.75])
    loop.cmd.publish(joint_state(NAMES, gamma))
    assert settle(loop, gamma)


def test_watchdog_reports_a_stale_command_and_holds(loop):
    loop.drv.set_parameters([Parameter("command_timeout", value=1.0)])
    counters = loop.drv.diagnostics.counters
    accepted, trips = counters["commands_accepted"], counters["watchdog_trips"]
    gamma = np.array([0.75, 0.75, 0.8])
    # a streamed set-point (every 20 ms) is followed ...
    sent = 0
    for _ in range(200):
        loop.cmd.publish(joint_state(NAMES, gamma))
        sent += 1
        loop.h.spin_for(0.02)
        if np.max(np.abs(np.array(loop.js[-1].position) - gamma)) < 1e-4:
            break
    assert np.max(np.abs(np.array(loop.js[-1].position) - gamma)) < 1e-4
    # ... every command sent is taken (reliable, in order: none is still in flight to end a stale state) ...
    assert loop.h.spin_until(lambda: counters["commands_accepted"] == accepted + sent, 10.0)
    # ... and when the stream has stopped, the watchdog trips and says so on /diagnostics (a busy host may deliver
    # the stream with gaps > 1 s, each a trip too: test_drive_cycle pins one trip per stale command)
    assert loop.h.spin_until(lambda: loop.drv.cycle.stale, 10.0)
    assert counters["watchdog_trips"] > trips
    n = len(loop.diags)
    assert loop.h.spin_until(lambda: (s := latest_status(loop.diags[n:], loop.drv.get_name())) is not None
                             and "stale command" in s.message, 10.0)
    assert np.max(np.abs(np.array(loop.js[-1].position) - gamma)) < 1e-4  # holds where it is
    loop.drv.set_parameters([Parameter("command_timeout", value=0.0)])
    loop.cmd.publish(joint_state(NAMES, gamma))
    n = len(loop.diags)  # a new command ends the stale state (OK following, or WARN running late on a busy host)
    assert loop.h.spin_until(lambda: (s := latest_status(loop.diags[n:], loop.drv.get_name())) is not None
                             and s.level != DiagnosticStatus.ERROR and not s.message.startswith("stale"), 10.0)


def test_watchdog_stops_a_drive_that_is_still_moving(loop):
    """A set-point 0.4 rad away at 0.05 rad/s (8 s of travel), streamed until the drive is seen moving, then no
    more: when the last command goes stale (0.25 s) the drive must stop where it is, mid-move, not carry on to the
    stale set-point. Judged by stamps: over the joint_states stamped from 1.5 s after the trip on, spanning at least a
    second, it is at rest, no further than it was when the trip was seen (a drive that holds the stale goal goes on
    at 0.05 rad/s: 0.05 rad over that second)."""
    counters = loop.drv.diagnostics.counters
    start = np.array(loop.js[-1].position)
    target = start + 0.4
    loop.drv.set_parameters([Parameter("limits.max_velocity", value=[0.05] * 3), Parameter("command_timeout", value=0.25)])
    try:
        accepted, sent = counters["commands_accepted"], 0
        for _ in range(200):  # (a busy host may trip the watchdog between two of these: the next one resumes)
            loop.cmd.publish(joint_state(NAMES, target))
            sent += 1
            loop.h.spin_for(0.05)
            if np.min(np.array(loop.js[-1].position) - start) > 0.005:
                break
        assert np.min(np.array(loop.js[-1].position) - start) > 0.005  # moving toward the target ...
        assert loop.h.spin_until(lambda: counters["commands_accepted"] == accepted + sent, 10.0)  # (none in flight)
        assert loop.h.spin_until(lambda: loop.drv.cycle.stale, 10.0)  # ... when the last command goes stale
        t_trip, at_trip = loop.drv.get_clock().now().nanoseconds * 1e-9, np.array(loop.js[-1].position)
        assert np.max(np.abs(at_trip - target)) > 0.2  # (mid-move)
        def after() -> list[JointState]:  # stamped from 1.5 s after the trip on
            return [m for m in loop.js if stamp_s(m) >= t_trip + 1.5]

        # waited for by content: at least a second of them (a stalled host may leave gaps between joint states)
        assert loop.h.spin_until(lambda: len(w := after()) >= 2 and stamp_s(w[-1]) - stamp_s(w[0]) >= 1.0, 20.0)
        window = np.array([m.position for m in after()])
        assert np.max(np.ptp(window, axis=0)) < 2e-5, np.ptp(window, axis=0)  # at rest over that second and more
        assert np.max(np.array(loop.js[-1].position) - at_trip) < 0.05  # where it stopped, far short of the target
        assert "stale command" in loop.drv._diagnostic_state()[1]
    finally:
        loop.drv.set_parameters([Parameter("limits.max_velocity", value=[3.0] * 3), Parameter("command_timeout", value=0.0)])
    loop.cmd.publish(joint_state(NAMES, start))
    assert settle(loop, start)


def run_sim_time_driver(ticks: int, dt: float, command: np.ndarray) -> list[np.ndarray]:
    """Drive a sim-time driver with /clock ticks paced by its joint_states; return the positions."""
    with RosHarness() as h:
        drv = h.add(MotorDriverNode(unique_name("motor_driver_node"), namespace="simtime", context=h.context,
                                    parameter_overrides=[Parameter("use_sim_time", value=True),
                                                         Parameter("servo.noise_std", value=1e-4),
                                                         Parameter("servo.seed", value=3),
                                                         Parameter("autostart", value=True)]))
        clock = h.publisher(Clock, "/clock")
        cmd = h.publisher(JointState, "/simtime/actuator_commands")
        js = h.collect(JointState, "/simtime/joint_states")
        assert h.wait_for_subscribers(clock, 2) and h.wait_for_subscribers(cmd)
        cmd.publish(joint_state(NAMES, command))
        assert h.spin_until(lambda: drv.diagnostics.counters["commands_accepted"] == 1, 3.0)
        out = []
        for k in range(ticks + 1):
            ns = int(round(k * dt * 1e9))
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
            clock.publish(msg)
            assert h.spin_until(lambda k=k: len(js) > k, 2.0), f"no joint_states for tick {k}"
            stamp = js[k].header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == ns
            out.append(np.array(js[k].position))
        return out


def test_sim_time_driver_steps_in_lock_step_and_is_deterministic():
    command = np.array([0.9, 0.6, 0.8])
    a = run_sim_time_driver(60, 0.002, command)
    b = run_sim_time_driver(60, 0.002, command)
    assert len(a) == len(b) == 61
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert np.max(np.abs(a[-1] - a[0])) > 0.01  # it moved
    # the same model stepped offline, tick by tick, gives the same readings
    home = inverse_kinematics(DESIGN, matrix_from_zyz(*DESIGN.home_orientation_zyz)).gamma
    m = ServoModel(ServoParams(noise_std=1e-4), DESIGN.strokes[:, 0], DESIGN.strokes[:, 1], home, seed=3)
    m.set_command(command)
    for k, x in enumerate(a):
        m.step(0.002 if k else 0.0)
        assert np.array_equal(m.measure()[0], x)
