"""ik_node's trajectory input: ``target_trajectory`` checked whole, ``planned_trajectory``, the streamed set-points.

A mixin of :class:`~sst_kinematics.nodes.ik_node.IKNode` (its state, parameters, publishers and
``_command`` / ``_status`` / ``_reject``): a MultiDOFJointTrajectory is checked whole by
:func:`~sst_kinematics.motion.stream.trajectory_stream`, published as ``planned_trajectory`` (JointTrajectory)
and streamed at ``rate_hz`` on the schedule of its stamps, with progress on ``target_status``, a jerk-limited
stop on pre-emption, and the path tolerance against ``measured_orientation`` (docs/motion.md). A step target with
``interpolate`` (:meth:`~sst_kinematics.nodes.ik_node.IKNode._handle_move`) is streamed the same way
(:meth:`TrajectoryInput._begin_stream`), reporting only "accepted" and "done".
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import QuaternionStamped
from rclpy.time import Time
from sst_msgs_py.conversions import MessageError, joint_trajectory, orientation_trajectory_arrays
from sst_msgs_py.node import OK, WARN
from trajectory_msgs.msg import MultiDOFJointTrajectory

from sst_msgs_py import topics

from ..drive.limits import limits_from
from ..motion.stream import SetpointStream, stop_stream, trajectory_stream
from ..motion.waypoints import TrajectoryError, waypoints
from ..so3.quaternions import matrix_from_quaternion, quaternion_from_matrix
from ..so3.rotvec import relative_rotvec_from_matrices

Quat = tuple[float, float, float, float]


def unit_quaternion(R: np.ndarray) -> Quat:
    """(x, y, z, w) floats of the rotation R (3, 3)."""
    return tuple(float(x) for x in quaternion_from_matrix(R))  # type: ignore[return-value]


class TrajectoryInput:
    """Trajectories for :class:`~sst_kinematics.nodes.ik_node.IKNode` (which owns the state this uses)."""

    # ------------------------------------------------------------------ trajectories
    def _stream_stamp(self, k: int) -> Any:
        """The stamp of stream sample k: its place in the schedule, to the nanosecond."""
        return Time(nanoseconds=self._stream_t0_ns + round(k * 1e9 / self.params["rate_hz"])).to_msg()

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        """Check a trajectory whole; stream it (after stopping a running one) or refuse it: nothing moves then."""
        self.diagnostics.counters["trajectories_received"] += 1
        state = self._stream.state() if self._stream is not None else self._servo_state()
        try:
            quats, times = orientation_trajectory_arrays(msg, self.params["base_frame"])
            wp = waypoints(quats, times, self.params["norm_tolerance"])
            stream = trajectory_stream(self.model, wp, limits_from(self.params), rate_hz=self.params["rate_hz"],
                                       min_kci=self.params["min_kci"], retime=self.params["retime"],
                                       commanded=self._commanded_q, state=state)
        except (MessageError, TrajectoryError) as exc:
            values = {k: v for k, v in (("point", getattr(exc, "point", None)),
                                        ("segment", getattr(exc, "segment", None))) if v is not None}
            self._reject(exc.reason, str(exc), values)
            return
        except (ValueError, RuntimeError) as exc:  # not expected after validation; never let it kill the node
            self._reject("trajectory_error", str(exc))
            return
        self._pending_target = None
        self._end_servo()
        self._begin_stream(stream, target=False)
        plan = stream.plan
        assert plan is not None
        self.diagnostics.counters["trajectories_accepted"] += 1
        self._status(f"accepted: trajectory of {len(wp)} points, {plan.duration:.3f} s"
                     f"{' (retimed)' if self.params['retime'] else ''}",
                     {"points": len(wp), "duration": plan.duration, "preempted": state is not None,
                      "retime": self.params["retime"], "max_velocity": list(self.params["limits.max_velocity"]),
                      "max_acceleration": list(self.params["limits.max_acceleration"])}, OK)

    def _begin_stream(self, stream: SetpointStream, target: bool) -> None:
        """Stream a planned ``stream`` (a trajectory, or with ``target`` a step target's move) on the running
        schedule (its next slot) or one slot from now, and publish its plan on ``planned_trajectory``."""
        plan = stream.plan
        assert plan is not None
        running = self._stream
        t0 = (self._stream_t0_ns + round(running.k * 1e9 / self.params["rate_hz"]) if running is not None
              else self.get_clock().now().nanoseconds + round(1e9 / self.params["rate_hz"]))  # one schedule
        self._start_stream(stream, t0)
        self._stream_target = target
        self._plan_pub.publish(joint_trajectory(topics.JOINT_NAMES, plan.t, stream.q[stream.first:],
                                                plan.qd, plan.qdd, self._stream_stamp(stream.first)))

    def _start_stream(self, stream: SetpointStream, t0_ns: int) -> None:
        """Stream ``stream`` with its sample 0 at node-clock time ``t0_ns`` (ns)."""
        self._stream, self._stream_t0_ns, self._stream_status_t = stream, t0_ns, -1.0
        if self._stream_timer is None:
            self._stream_timer = self.create_timer(1.0 / self.params["rate_hz"], self._stream_step)

    def _stop_stream(self, reason: str, message: str) -> None:
        """Replace the running stream by its jerk-limited stop (a stop alone if it is not moving yet)."""
        stream = self._stream
        state = stream.state() if stream is not None else None
        if stream is None:
            return
        self.diagnostics.counters[f"{'targets' if self._stream_target else 'trajectories'}_{reason}"] += 1
        self._status(f"stopped: {reason}: {message}", {"reason": reason}, WARN if reason != "preempted" else OK)
        if state is None:
            self._end_stream()
            return
        t_next = self._stream_t0_ns + round(stream.k * 1e9 / self.params["rate_hz"])
        self._start_stream(stop_stream(self.model, state, self._commanded_q, limits_from(self.params),
                                       self.params["rate_hz"]), t_next)

    def _end_stream(self) -> None:
        if self._stream_timer is not None:
            self.destroy_timer(self._stream_timer)
            self._stream_timer = None
        self._stream, self._stream_target = None, False
        pending, self._pending_target = self._pending_target, None
        if pending is not None:
            self._handle(*pending)

    def _stream_step(self) -> None:
        """Send every set-point of the stream whose place in the schedule has come (one per tick on time; a late
        tick catches up, so the motion keeps to its stamps), progress at most 10 times a second."""
        now = self.get_clock().now().nanoseconds
        half = round(0.5e9 / self.params["rate_hz"])
        while self._stream is not None and self._stream_t0_ns + round(self._stream.k * 1e9 / self.params["rate_hz"]) \
                <= now + half:
            self._send_sample(self._stream)

    def _send_sample(self, stream: SetpointStream) -> None:
        k = stream.k
        j = stream.plan_index(k)
        gamma = stream.q[k].tolist()
        q = self._commanded_q
        if j is not None:
            q = unit_quaternion(stream.plan.path.orientation(stream.plan.s[j : j + 1])[0])  # type: ignore[union-attr]
        elif k == len(stream.q) - 1 and stream.rest is not None:
            q = stream.rest
        self._command(gamma, self._commanded_kci, self._stream_stamp(k), q)
        stream.k += 1
        if j is not None and self._stream_target:  # a step move reports its end only
            if stream.done:
                self.diagnostics.counters["targets_done"] += 1
                self._status("done", {"kci": float(stream.plan.path.kci_at(stream.plan.s[j]))}, OK)  # type: ignore[union-attr]
        elif j is not None:
            point, frac, left = stream.plan.progress(j)  # type: ignore[union-attr]
            t = self._now()
            if stream.done or t - self._stream_status_t >= 0.1:
                self._stream_status_t = t
                self._status("done" if stream.done else "executing",
                             {"point": point - stream.plan.path.offset, "fraction": frac, "time_left": left,  # type: ignore[union-attr]
                              "kci": float(stream.plan.path.kci_at(stream.plan.s[j]))}, OK)  # type: ignore[union-attr]
        if stream.done:
            if j is not None:
                self.diagnostics.counters["trajectories_done"] += 1
            self._end_stream()

    def _on_measured(self, msg: QuaternionStamped) -> None:
        """Path tolerance: the measured orientation against the planned one at the measurement's stamp."""
        stream, tol = self._stream, self.params["path_tolerance"]
        if stream is None or stream.plan is None or tol <= 0.0 or stream.plan_index(stream.k - 1) is None:
            return
        rate = self.params["rate_hz"]
        t = (Time.from_msg(msg.header.stamp).nanoseconds - self._stream_t0_ns) * 1e-9
        j = int(round(t * rate)) - stream.first
        if j < 0 or j >= len(stream.plan.t):
            return
        planned = stream.plan.path.orientation(stream.plan.s[j : j + 1])[0]
        measured = np.array([msg.quaternion.x, msg.quaternion.y, msg.quaternion.z, msg.quaternion.w])
        if not np.all(np.isfinite(measured)) or np.linalg.norm(measured) < 1e-9:
            return
        err = float(np.linalg.norm(relative_rotvec_from_matrices(planned, matrix_from_quaternion(
            measured / np.linalg.norm(measured)))))
        if err > tol:
            self._stop_stream("path_tolerance", f"measured orientation {err:.4g} rad from the planned one at"
                              f" t = {t:.3f} s (path_tolerance {tol:g} rad)")
