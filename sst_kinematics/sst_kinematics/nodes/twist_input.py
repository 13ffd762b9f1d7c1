"""ik_node's velocity input: ``target_twist`` (TwistStamped) validated and servoed by :class:`~sst_kinematics.motion.servo.TwistServo`.

A mixin of :class:`~sst_kinematics.nodes.ik_node.IKNode` (its state, parameters, publishers and
``_command`` / ``_status`` / ``_reject``): a twist in ``base_frame`` or ``tool_frame`` is checked
(:func:`~sst_kinematics.motion.servo.check_twist`), rotated into the base frame and handed to the servo,
which ticks at ``rate_hz``, slows and holds as the KCI ahead falls, and comes to rest after ``servo.timeout``
(docs/motion.md).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TwistStamped
from sst_msgs_py.node import OK, WARN

from ..drive.limits import limits_from
from ..motion.servo import ServoSettings, TwistServo, check_twist
from ..so3.quaternions import matrix_from_quaternion


class TwistInput:
    """Velocity servoing for :class:`~sst_kinematics.nodes.ik_node.IKNode` (which owns the state this uses)."""

    # ------------------------------------------------------------------ velocity servoing
    def _servo_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The servo's (q, qd, qdd) if it moves, else None."""
        s = self._servo
        return None if s is None or s.at_rest else (s.q.copy(), s.qd.copy(), s.qdd.copy())

    def _on_twist(self, msg: TwistStamped) -> None:
        """A twist: validated, turned into the base frame and handed to the servo (started at the set-point)."""
        self.diagnostics.counters["twists_received"] += 1
        omega = np.array([msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z], dtype=float)
        frame = msg.header.frame_id
        if frame not in (self.params["base_frame"], self.params["tool_frame"]):
            self._reject("wrong_frame", f"twist frame_id {frame!r} is neither the base frame"
                         f" {self.params['base_frame']!r} nor the tool frame {self.params['tool_frame']!r}")
            return
        try:
            settings = self._servo_settings()
        except ValueError as exc:
            self._reject("bad_parameters", str(exc))
            return
        bad = check_twist(omega, settings)
        if bad is not None:
            self._reject(*bad)
            return
        if self._stream is not None:  # a twist pre-empts a trajectory: the stop first, the next twists then
            if self._stream.plan is not None:
                self._stop_stream("preempted", "a twist pre-empts the trajectory")
            return
        if frame == self.params["tool_frame"]:  # omega_base = R omega_tool
            omega = matrix_from_quaternion(np.array(self._commanded_q)) @ omega
        if self._servo is None:
            gamma = self._commanded_gamma
            joints = np.array(gamma) if gamma is not None else self.model.ik(
                matrix_from_quaternion(np.array(self._commanded_q))).q
            self._servo = TwistServo(self.model, limits_from(self.params), settings,
                                     self.params["rate_hz"], joints, self._commanded_q)
            self._servo_held = ""
            self._servo_timer = self.create_timer(1.0 / self.params["rate_hz"], self._servo_step)
            self._status("servoing", {"frame": frame}, OK)
        self._servo.command(omega, self._now())

    def _servo_settings(self) -> ServoSettings:
        p = self.params
        return ServoSettings(soft_kci=p["servo.soft_kci"], hard_kci=p["servo.hard_kci"], timeout=p["servo.timeout"],
                             max_angular_velocity=p["servo.max_angular_velocity"], min_scale=p["servo.min_scale"])

    def _servo_step(self) -> None:
        s = self._servo
        if s is None:
            return
        now = self._now()
        try:
            s.tick(now)
        except RuntimeError as exc:  # not expected; never let it kill the node
            self._reject("servo_error", str(exc))
            self._end_servo()
            return
        self._command(s.q.tolist(), s.kci, None, s.quaternion)
        if s.held != self._servo_held:
            self._servo_held = s.held
            if s.held:
                self.diagnostics.counters[f"servo_held_{s.held}"] += 1
                self._status(f"servo held: {s.held}", {"kci": s.kci, "scale": s.scale},
                             OK if s.held == "timeout" else WARN)
        if s.held == "timeout" and s.at_rest:
            self._status("servo stopped: at rest after servo.timeout", {"kci": s.kci}, OK)
            self._end_servo()

    def _end_servo(self) -> None:
        if self._servo_timer is not None:
            self.destroy_timer(self._servo_timer)
            self._servo_timer = None
        self._servo = None
