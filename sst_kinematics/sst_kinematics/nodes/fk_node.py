"""fk_node: measured joint positions -> measured orientation and tracking error.

Subscribes ``joint_states`` and the target topics (``target_orientation``,
``target_orientation_stamped``); for each valid JointState solves the forward
kinematics warm-started from the last pose and publishes ``measured_orientation``
(QuaternionStamped, base frame, the joint state's stamp) and, once a target is
known, ``tracking_error`` (Vector3Stamped: rotation vector Log(R_target R_measured^T)
in rad, base frame, from measured to target). Targets the device cannot reach (outside the
strokes or not assembled) are ignored: the previous target stays the reference. A joint state whose FK does not
converge publishes nothing and is counted; joint states older than
``stale_timeout`` make the diagnostics STALE. With ``mechanism: rrr`` the joint
states are the 3-RRR's actuated angles theta_i (``rrr.*`` design, Newton FK warm-started
the same way, with continuation along the joint path when a jump leaves its basin).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from geometry_msgs.msg import Quaternion, QuaternionStamped, Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import (
    MessageError,
    joint_state_floats,
    validated_quaternion_tuple,
)
from sst_msgs_py.node_support import OK, STALE, WARN, Diagnostics, ParameterSet, ParamSpec, run_node

from sst_msgs_py import qos, topics

from ..design import SSTDesign
from ..forward_kinematics import forward_kinematics, home_pose
from ..mechanism import RRRMechanism
from ..rotations import matrix_to_quaternion, quaternion_to_matrix
from ..scalar import ik_scalar, scalar_kinematics
from .design_params import DesignParameters
from .mechanism_params import MechanismParameters
from .quat_math import rotvec_between
from .rrr_scalar import ScalarRRR

RRR_CONTINUATION_STEPS = 8
"""Sub-steps of the joint path when the 3-RRR's warm-started FK does not converge in one go."""

FK_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("base_frame", topics.BASE_FRAME, "frame id of the fixed base (of the outputs; stamped targets must"
              " use it)"),
    ParamSpec("norm_tolerance", 1e-3, "largest abs(norm - 1) of a target quaternion that is accepted (normalised)",
              lo=0.0, hi=0.5),
    ParamSpec("stale_timeout", 0.5, "joint_states older than this (s) make the diagnostics STALE", lo=0.0,
              hi=3600.0, lo_open=True),
    ParamSpec("fk_tolerance", 1e-12, "FK convergence tolerance on the constraint residuals abs(r_i . t_i) (Eq. 13)",
              lo=0.0, hi=1e-3, lo_open=True),
    ParamSpec("max_iterations", 20, "FK iteration limit", lo=1, hi=1000),
)


class FKNode(Node):
    """The FK node. ``kwargs`` go to ``rclpy.node.Node`` (parameter_overrides, cli_args, context, ...)."""

    def __init__(self, node_name: str = "fk_node", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.diagnostics = Diagnostics(self, "forward kinematics", self._diagnostic_state)
        self.params = ParameterSet(self, FK_SPECS)
        self.design_params = DesignParameters(self, on_change=self._design_changed)
        self.mechanism = MechanismParameters(self, on_change=self._rrr_changed)
        self._design: SSTDesign = self.design_params.design
        self._rrr: RRRMechanism | None = self.mechanism.rrr if self.mechanism.is_rrr else None
        self._rrr_kin = ScalarRRR(self._rrr) if self._rrr is not None else None
        self._theta: np.ndarray | None = None  # 3-RRR: joint angles of the last measured pose
        self._home = self._rrr.home() if self._rrr is not None else home_pose(self._design)
        self._home_q = tuple(float(x) for x in matrix_to_quaternion(self._home))
        self._q = self._home_q  # warm start: last measured orientation (x, y, z, w)
        self._have_pose = False
        self._target_q: tuple[float, float, float, float] | None = None
        self._last_js_time: Any = None
        self._last_error = float("nan")
        self._converging = True

        self._meas_msg = QuaternionStamped()
        self._err_msg = Vector3Stamped()
        self._meas_pub = self.create_publisher(QuaternionStamped, topics.MEASURED_ORIENTATION.name,
                                               qos.profile(topics.MEASURED_ORIENTATION))
        self._err_pub = self.create_publisher(Vector3Stamped, topics.TRACKING_ERROR.name,
                                              qos.profile(topics.TRACKING_ERROR))
        self.create_subscription(JointState, topics.JOINT_STATES.name, self._on_joint_states,
                                 qos.profile(topics.JOINT_STATES))
        self.create_subscription(Quaternion, topics.TARGET_ORIENTATION.name, self._on_target,
                                 qos.profile(topics.TARGET_ORIENTATION))
        self.create_subscription(QuaternionStamped, topics.TARGET_ORIENTATION_STAMPED.name, self._on_target_stamped,
                                 qos.profile(topics.TARGET_ORIENTATION_STAMPED))

    def _design_changed(self, design: SSTDesign) -> None:
        self._design = design
        if self._rrr is None:
            self._reset_home(home_pose(design))

    def _rrr_changed(self, rrr: RRRMechanism) -> None:
        if self._rrr is not None:
            self._rrr = rrr
            self._rrr_kin = ScalarRRR(rrr)
            self._reset_home(rrr.home())

    def _reset_home(self, home: np.ndarray) -> None:
        self._home = home
        self._home_q = tuple(float(x) for x in matrix_to_quaternion(self._home))
        self._q = self._home_q
        self._theta = None
        self._have_pose = False

    @property
    def measured_rotation(self) -> np.ndarray | None:
        """The last measured orientation R (3, 3), or None before the first."""
        return quaternion_to_matrix(np.array(self._q)) if self._have_pose else None

    # ------------------------------------------------------------------ targets
    def _on_target(self, msg: Quaternion) -> None:
        try:
            q = validated_quaternion_tuple(msg, self.params["norm_tolerance"])
        except MessageError as exc:
            self.diagnostics.counters[f"targets_ignored.{exc.reason}"] += 1
            return
        if self._rrr is not None:
            feasible = self._rrr_kin.solve_quaternion(q).reachable
        else:
            feasible = ik_scalar(self._design, q).feasible
        if not feasible:
            # the device cannot go there (ik_node refuses it): the previous target stays the reference
            self.diagnostics.counters["targets_ignored.infeasible"] += 1
            return
        self._target_q = q

    def _on_target_stamped(self, msg: QuaternionStamped) -> None:
        if msg.header.frame_id != self.params["base_frame"]:
            self.diagnostics.counters["targets_ignored.wrong_frame"] += 1
            return
        self._on_target(msg.quaternion)

    # ------------------------------------------------------------------ joint states
    def _on_joint_states(self, msg: JointState) -> None:
        try:
            gamma, _, _ = joint_state_floats(msg, topics.JOINT_NAMES)
        except MessageError as exc:
            self.diagnostics.reject(exc.reason, str(exc))
            return
        self._last_js_time = self.get_clock().now()
        tol, max_iter = self.params["fk_tolerance"], self.params["max_iterations"]
        if self._rrr is not None:
            try:
                q, converged = self._fk_rrr(np.array(gamma), tol, max_iter)
            except ValueError as exc:  # not expected after validation; never let it kill the node
                self.diagnostics.reject("fk_error", str(exc))
                return
            self._publish_measurement(msg, gamma, q, converged)
            return
        if self._design.joint_offset.any():  # joint (encoder) -> model angles (SSTDesign.model_from_joint)
            gamma = tuple(self._design.model_from_joint(np.array(gamma)).tolist())
        try:
            sol = scalar_kinematics(self._design).fk(gamma, self._q, tol=tol, max_iter=max_iter)
            q, converged = sol.quaternion, sol.converged
            if not converged:
                # a jump beyond the warm start's basin: the batched solver continues along the actuator path
                R, ok = forward_kinematics(self._design, np.array(gamma), quaternion_to_matrix(np.array(self._q)),
                                           return_status=True, tol=tol, max_iter=max_iter)
                converged = bool(ok)
                q = tuple(float(x) for x in matrix_to_quaternion(R)) if converged else q
                self.diagnostics.counters["fk_continuation_fallbacks"] += 1
        except ValueError as exc:  # not expected after validation; never let it kill the node
            self.diagnostics.reject("fk_error", str(exc))
            return
        self._publish_measurement(msg, gamma, q, converged)

    def _fk_rrr(self, theta: np.ndarray, tol: float, max_iter: int) -> tuple[tuple[float, ...], bool]:
        """3-RRR FK warm-started from the last pose (scalar Newton); if that fails, continuation along the
        joint path from the last measured theta, each joint the short way round (batched library FK)."""
        fast = self._rrr_kin.fk(theta, self._q, tol=tol, max_iter=max_iter)
        if fast.converged:
            self._theta = theta
            return fast.quaternion, True
        self.diagnostics.counters["fk_continuation_fallbacks"] += 1
        R = quaternion_to_matrix(np.array(self._q))
        start = self._theta if self._theta is not None else self._rrr.ik(R).q
        if not np.all(np.isfinite(start)):
            return self._q, False
        step = np.angle(np.exp(1j * (theta - start)))
        converged = False
        for s in np.linspace(0.0, 1.0, RRR_CONTINUATION_STEPS + 1)[1:]:
            sol = self._rrr.fk(start + s * step, R, tol=tol, max_iter=max_iter)
            R, converged = sol.R, bool(sol.converged)
        if not converged:
            return self._q, False
        self._theta = theta
        return tuple(float(x) for x in matrix_to_quaternion(R)), True

    def _publish_measurement(self, msg: JointState, gamma: np.ndarray, q: Any, converged: bool) -> None:
        self._converging = converged
        if not converged:
            self.diagnostics.reject("no_convergence", f"FK did not converge for gamma = {list(gamma)} rad")
            return
        self._q = q
        self._have_pose = True
        frame = self.params["base_frame"]
        stamp = msg.header.stamp
        meas = self._meas_msg  # built once, fields set here (publish serialises synchronously)
        meas.header.frame_id, meas.header.stamp = frame, stamp
        mq = meas.quaternion
        mq.x, mq.y, mq.z, mq.w = (float(x) for x in q)
        self._meas_pub.publish(meas)
        self.diagnostics.counters["measurements_published"] += 1
        if self._target_q is not None:
            err = rotvec_between(q, self._target_q)
            self._last_error = math.sqrt(err[0] * err[0] + err[1] * err[1] + err[2] * err[2])
            out = self._err_msg
            out.header.frame_id, out.header.stamp = frame, stamp
            v = out.vector
            v.x, v.y, v.z = (float(x) for x in err)
            self._err_pub.publish(out)

    # ------------------------------------------------------------------ diagnostics
    def _diagnostic_state(self) -> tuple[bytes, str, dict[str, object]]:
        values: dict[str, object] = {"tracking_error_rad": self._last_error}
        if self._have_pose:
            values["measured_orientation"] = self._q
        if self._last_js_time is None:
            return STALE, "no joint_states received yet", values
        age = (self.get_clock().now() - self._last_js_time).nanoseconds * 1e-9
        values["joint_states_age_s"] = age
        if age > self.params["stale_timeout"]:
            return STALE, f"joint_states stale: last one {age:.3g} s ago", values
        if not self._converging:
            return WARN, "FK not converging on the latest joint_states", values
        return OK, "measuring", values


def main(args: list[str] | None = None) -> int:
    """Console script ``fk_node``."""
    return run_node(lambda: FKNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
