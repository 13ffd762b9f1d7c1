"""ik_node: target orientation -> actuator commands through the closed-form IK, with validation.

Subscribes ``target_orientation`` (Quaternion) and ``target_orientation_stamped``
(QuaternionStamped, frame must be ``base_frame``); publishes one
``actuator_commands`` JointState per accepted target (or, with ``interpolate``, a
rest-to-rest move along the geodesic toward it, planned as a two-point trajectory under the actuator
``limits.*``, its tool rate capped at ``max_angular_velocity``, streamed at ``rate_hz``:
:func:`~sst_kinematics.motion.stream.step_stream`), optionally
mirrored on ``forward_position_controller/commands``; one ``target_status`` per
received target; ``/diagnostics`` at 1 Hz. Trajectories (``target_trajectory``,
MultiDOFJointTrajectory) are checked whole by :func:`~sst_kinematics.motion.stream.trajectory_stream`, published
as ``planned_trajectory`` (JointTrajectory) and streamed at ``rate_hz``, with progress on ``target_status``
and a path tolerance against ``measured_orientation`` (docs/motion.md): :mod:`.trajectory_input`. Velocity
servoing (``target_twist``): :mod:`.twist_input`. This file keeps the parameters, publishers, subscriptions
and the step-target path. The device is the node's
:class:`~sst_kinematics.mechanism.Mechanism` (``mechanism``: the SST from ``design.*`` or the
3-RRR from ``rrr.*``): one code path, the model solves, checks and names the joints. See
docs/ros_interface.md.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion, QuaternionStamped, TwistStamped
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import (
    MessageError,
    joint_state,
    key_values,
    vector_to_multiarray,
)
from sst_msgs_py.node import OK, WARN, Diagnostics, ParameterSet, ParamSpec, level_byte, run_node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from sst_msgs_py import qos, topics

from ..drive.limits import LIMIT_SPECS, limits_from
from ..mechanism import Mechanism
from ..motion.servo import TwistServo
from ..motion.stream import SetpointStream, step_stream, stop_stream
from ..motion.waypoints import TrajectoryError
from ..ros_params import TARGET_SPECS, ModelParameters, solve_target
from .trajectory_input import Quat, TrajectoryInput, unit_quaternion
from .twist_input import TwistInput

IK_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("base_frame", topics.BASE_FRAME, "frame id of the fixed base; stamped targets must use it",
              nonempty=True),
    *TARGET_SPECS,
    ParamSpec("publish_forward_commands", False,
              "also publish Float64MultiArray on forward_position_controller/commands (ros2_control)"),
    ParamSpec("interpolate", False, "move to each step target along the geodesic, rest to rest under limits.*"
              " (a two-point trajectory, time-optimal) instead of jumping"),
    ParamSpec("max_angular_velocity", 1.0, "interpolate: cap on the tool's angular rate of a step move, rad/s"
              " (the actuator limits.* apply as well)", lo=0.0, hi=100.0, lo_open=True),
    ParamSpec("rate_hz", 100.0, "set-point stream rate in Hz (step moves, trajectories, velocity servoing)",
              lo=0.0, hi=5000.0, lo_open=True),
    ParamSpec("retime", False, "trajectories: replace the points' times by the time-optimal law under limits.*"
              " (TOPP-RA); otherwise a timing the actuators cannot follow is refused"),
    ParamSpec("path_tolerance", 0.1, "trajectories: stop when measured_orientation is farther than this (rad) from"
              " the planned orientation at the measurement's stamp (0 = no check)", lo=0.0, hi=3.2),
    *LIMIT_SPECS,
    ParamSpec("tool_frame", topics.TOOL_FRAME, "frame id of the platform / tool: a twist may be given in it",
              nonempty=True),
    ParamSpec("servo.soft_kci", 0.15, "velocity servoing slows down as the KCI ahead falls below this", lo=0.0, hi=1.0,
              lo_open=True),
    ParamSpec("servo.hard_kci", 0.05, "velocity servoing stops at this KCI (< servo.soft_kci)", lo=0.0, hi=1.0,
              hi_open=True),
    ParamSpec("servo.min_scale", 0.1, "velocity servoing's speed scale just above servo.hard_kci, where it brakes",
              lo=0.0, hi=1.0, lo_open=True),
    ParamSpec("servo.timeout", 0.2, "s without a twist after which the set-point is brought to rest", lo=0.0, hi=10.0,
              lo_open=True),
    ParamSpec("servo.max_angular_velocity", 5.0, "twists faster than this (rad/s) are refused as absurd", lo=0.0,
              hi=100.0, lo_open=True),
    ParamSpec("republish_on_match", True, "re-send the current command when a new subscriber (e.g. a restarted"
              " drive) matches actuator_commands, so the loop resumes without a new target"),
)


class IKNode(TrajectoryInput, TwistInput, Node):
    """The IK node. ``kwargs`` go to ``rclpy.node.Node`` (parameter_overrides, cli_args, context, ...)."""

    def __init__(self, node_name: str = "ik_node", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.diagnostics = Diagnostics(self, "inverse kinematics", self._diagnostic_state)
        self.params = ParameterSet(self, IK_SPECS, on_change=self._params_changed)
        self.models = ModelParameters(self, on_change=self._model_changed)
        self.design_params, self.mechanism = self.models.design_params, self.models.mechanism
        self.model: Mechanism = self.models.model
        self._commanded_q: Quat = unit_quaternion(self.model.home())  # the set-point, (x, y, z, w)
        self._status_name = f"{self.get_name()}: target"
        self._commanded_gamma: tuple[float, ...] | None = None
        self._commanded_kci = float("nan")
        self._last_rejection = ""

        self._cmd_msg = joint_state(topics.JOINT_NAMES, [0.0] * len(topics.JOINT_NAMES))
        self._status_msg = DiagnosticStatus(name=self._status_name, hardware_id="sst")
        self._status_kvs: dict[str, KeyValue] = {}
        self._cmd_pub = self.create_publisher(JointState, topics.ACTUATOR_COMMANDS.name,
                                              qos.profile(topics.ACTUATOR_COMMANDS),
                                              event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self._status_pub = self.create_publisher(DiagnosticStatus, topics.TARGET_STATUS.name,
                                                 qos.profile(topics.TARGET_STATUS))
        self._fwd_pub = None
        self._update_forward_publisher()
        self.create_subscription(Quaternion, topics.TARGET_ORIENTATION.name, self._on_target,
                                 qos.input_profile(topics.TARGET_ORIENTATION))
        self.create_subscription(QuaternionStamped, topics.TARGET_ORIENTATION_STAMPED.name, self._on_target_stamped,
                                 qos.input_profile(topics.TARGET_ORIENTATION_STAMPED))
        self._stream: SetpointStream | None = None
        self._stream_target = False  # the stream is a step target's move (not a trajectory)
        self._stream_t0_ns = 0  # node-clock time (ns) of the stream's sample 0
        self._stream_timer = None
        self._stream_status_t = -1.0
        self._pending_target: tuple[Quaternion, Any] | None = None
        self._servo: TwistServo | None = None
        self._servo_timer = None
        self._servo_held = ""
        self.create_subscription(TwistStamped, topics.TARGET_TWIST.name, self._on_twist,
                                 qos.input_profile(topics.TARGET_TWIST))
        self._plan_pub = self.create_publisher(JointTrajectory, topics.PLANNED_TRAJECTORY.name,
                                               qos.profile(topics.PLANNED_TRAJECTORY))
        self.create_subscription(MultiDOFJointTrajectory, topics.TARGET_TRAJECTORY.name, self._on_trajectory,
                                 qos.input_profile(topics.TARGET_TRAJECTORY))
        self.create_subscription(QuaternionStamped, topics.MEASURED_ORIENTATION.name, self._on_measured,
                                 qos.profile(topics.MEASURED_ORIENTATION))

    # ------------------------------------------------------------------ parameters
    def _params_changed(self, names: set[str]) -> None:
        if "publish_forward_commands" in names:
            self._update_forward_publisher()

    def _model_changed(self, model: Mechanism) -> None:
        self.model = model
        if self._commanded_gamma is None:
            self._commanded_q = unit_quaternion(model.home())

    def _update_forward_publisher(self) -> None:
        if self.params["publish_forward_commands"] and self._fwd_pub is None:
            self._fwd_pub = self.create_publisher(Float64MultiArray, topics.FORWARD_COMMANDS.name,
                                                  qos.profile(topics.FORWARD_COMMANDS))

    def _on_matched(self, info: Any) -> None:
        """A subscriber (re)connected to actuator_commands: give it the current set-point."""
        if (info.current_count_change > 0 and self.params["republish_on_match"]
                and self._commanded_gamma is not None and not self._stream_target):
            self._command(self._commanded_gamma, self._commanded_kci, None, self._commanded_q)
            self.diagnostics.counters["commands_republished"] += 1

    # ------------------------------------------------------------------ targets
    def _on_target(self, msg: Quaternion) -> None:
        self._handle(msg, None)

    def _on_target_stamped(self, msg: QuaternionStamped) -> None:
        base = self.params["base_frame"]
        if msg.header.frame_id != base:
            self.diagnostics.counters["targets_received"] += 1
            self._reject("wrong_frame", f"target frame_id {msg.header.frame_id!r} is not the base frame {base!r}")
            return
        self._handle(msg.quaternion, msg.header.stamp)

    def _handle(self, msg: Quaternion, stamp: Any) -> None:
        if self.params["interpolate"]:
            self._handle_move(msg, stamp)
            return
        if self._servo is not None:  # a target ends velocity servoing: stop it without a jump first
            state = self._servo_state()
            self._end_servo()
            if state is not None:
                self._start_stream(stop_stream(self.model, state, self._commanded_q, limits_from(self.params),
                                               self.params["rate_hz"]), self.get_clock().now().nanoseconds)
        if self._stream is not None:  # a target pre-empts a trajectory: stop without a jump, then take it
            self._stop_stream("preempted", "a new target pre-empts the trajectory")
            self._pending_target = (msg, stamp)
            return
        accepted = self._accept(msg)
        if accepted is None:
            return
        q, sol, values = accepted
        self._command(sol.joints, sol.kci, stamp, q)  # the command first: the drive need not wait for the status
        self._status("accepted", values, OK)

    def _accept(self, msg: Quaternion) -> tuple[Quat, Any, dict[str, object]] | None:
        """Count a received target and solve it: (q, the solution, its status values), or None when rejected
        (the rejection published)."""
        self.diagnostics.counters["targets_received"] += 1
        try:
            q, sol = solve_target(self.model, msg, self.params)  # the decision fk_node takes too
        except MessageError as exc:
            self._reject(exc.reason, str(exc))
            return None
        except ValueError as exc:  # not expected after validation; never let it kill the node
            self._reject("ik_error", str(exc))
            return None
        values = {"target": q, self.model.joint_symbol: sol.joints, "kci": sol.kci, "violation": sol.violation}
        values.update(sol.extra)
        if sol.reason:
            self._reject(sol.reason, sol.message, values)
            return None
        return q, sol, values

    def _handle_move(self, msg: Quaternion, stamp: Any) -> None:
        """``interpolate``: the target as a rest-to-rest move under the actuator limits (:func:`step_stream`),
        after a jerk-limited stop if the set-point moves (a step move, a trajectory, servoing); or its rejection,
        and nothing changes."""
        accepted = self._accept(msg)
        if accepted is None:
            return
        q, _, values = accepted
        state = self._stream.state() if self._stream is not None else self._servo_state()
        try:
            stream = step_stream(self.model, q, limits_from(self.params), rate_hz=self.params["rate_hz"],
                                 min_kci=self.params["min_kci"], commanded=self._commanded_q, state=state,
                                 max_angular_velocity=self.params["max_angular_velocity"])
        except TrajectoryError as exc:
            self._reject(exc.reason, str(exc), values)
            return
        except (ValueError, RuntimeError) as exc:  # not expected after validation; never let it kill the node
            self._reject("ik_error", str(exc), values)
            return
        self._pending_target = None
        self._end_servo()
        self._begin_stream(stream, target=True)
        values.update({"duration": stream.plan.duration, "preempted": state is not None})  # type: ignore[union-attr]
        self._status("accepted", values, OK)

    # ------------------------------------------------------------------ output
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _command(self, gamma: Any, kci_value: float, stamp: Any, q: Quat) -> None:
        """Publish one command; q (x, y, z, w) is the set-point's orientation."""
        msg = self._cmd_msg  # fields set here; publish() serialises synchronously
        msg.position = [float(g) for g in gamma]
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        self._cmd_pub.publish(msg)
        if self.params["publish_forward_commands"] and self._fwd_pub is not None:
            self._fwd_pub.publish(vector_to_multiarray(gamma, label=self.model.joint_symbol))
        self._commanded_q = q
        self._commanded_gamma = tuple(gamma)
        self._commanded_kci = kci_value
        self.diagnostics.counters["commands_published"] += 1

    def _reject(self, reason: str, message: str, values: dict[str, object] | None = None) -> None:
        self.diagnostics.reject(reason, message)
        self._last_rejection = f"{reason}: {message}"
        vals = {"reason": reason}
        vals.update(values or {})
        self._status(f"rejected: {reason}: {message}", vals, WARN)

    def _diagnostic_state(self) -> tuple[bytes, str, dict[str, object]]:
        state = ("interpolating" if self._stream_target else "trajectory") if self._stream is not None else (
            "servoing" if self._servo is not None else "holding" if self._commanded_gamma is not None else "idle")
        vals: dict[str, object] = {"state": state, "kci": self._commanded_kci,
                                   "interpolate": self.params["interpolate"], "mechanism": self.mechanism.name}
        if self._commanded_gamma is not None:
            vals[self.model.joint_symbol] = self._commanded_gamma
        if self._last_rejection:
            vals["last_rejection"] = self._last_rejection
        return OK, state, vals

    def _status(self, message: str, values: dict[str, object], level: bytes) -> None:
        """Publish the target_status of one received target."""
        status = self._status_msg  # reused, as its KeyValues: publish() serialises synchronously
        status.level = level_byte(level)
        status.message = message
        status.values = key_values(values, cache=self._status_kvs)
        self._status_pub.publish(status)


def main(args: list[str] | None = None) -> int:
    """Console script ``ik_node``."""
    return run_node(lambda: IKNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
