"""motor_driver_node: three simulated position-controlled servo drives.

Follows ``actuator_commands`` (JointState, gamma_1..gamma_3, rad) with
:class:`sst_kinematics.servo_model.ServoModel` and publishes ``joint_states``
(position rad, velocity rad/s, effort N m) at ``rate_hz``. It holds the last
command indefinitely; with ``command_timeout`` > 0 a command older than that is
reported stale and the drives stop where they are. Faults are injected with the
``fault.stall`` and ``fault.encoder_dropout`` parameters (3 bools each); while an
encoder is out, no ``joint_states`` are published (no value is better than a
wrong one) and diagnostics say so. With ``use_sim_time`` the model is stepped on
each /clock message, in lock-step with simulated time, so a run is deterministic.

With ``mechanism: rrr`` the axes are the 3-RRR's actuated joints, which have no
strokes (``Mechanism.limits()`` spans a full turn): they are continuous revolute
joints. A command (an angle in (-pi, pi]) is then reached the shortest way round, there
are no hard stops, no ``out_of_stroke`` rejections, and ``joint_states`` report the
angle wrapped into (-pi, pi]. The start pose is the mechanism's home (R = I).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import MessageError, joint_state, joint_state_floats
from sst_msgs_py.node_support import ERROR, OK, WARN, Diagnostics, ParameterSet, ParamSpec, run_node

from sst_msgs_py import qos, topics

from ..design import SSTDesign
from ..forward_kinematics import home_pose
from ..inverse_kinematics import inverse_kinematics
from ..mechanism import continuous_joints
from ..servo_model import ServoModel, ServoParams
from .design_params import DesignParameters
from .mechanism_params import MechanismParameters

CONTINUOUS_STOP = 1.0e6
"""|hard stop| in rad of the servo model on a continuous joint: far enough never to be reached."""
_TWO_PI = 2.0 * np.pi

_DEFAULT_SERVO = ServoParams()

DRIVER_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("rate_hz", 500.0, "joint_states publish and model update rate in Hz", lo=0.0, hi=10000.0,
              lo_open=True),
    ParamSpec("command_timeout", 0.0, "watchdog in s: a command older than this is stale and the drives stop"
              " where they are; 0 = off (hold the last command indefinitely)", lo=0.0, hi=3600.0),
    ParamSpec("start_at_home", True, "start at the IK of the design's home pose (else at initial_position);"
              " with mechanism rrr the 3-RRR's home R = I"),
    ParamSpec("initial_position", [float(np.pi / 4)] * 3, "start positions gamma_1..gamma_3 in rad", length=3,
              lo=-float(np.pi), hi=float(np.pi)),
    ParamSpec("servo.natural_frequency", _DEFAULT_SERVO.natural_frequency, "position-loop natural frequency, rad/s",
              lo=0.0, hi=10000.0, lo_open=True),
    ParamSpec("servo.damping", _DEFAULT_SERVO.damping, "position-loop damping ratio", lo=0.0, hi=100.0, lo_open=True),
    ParamSpec("servo.max_velocity", _DEFAULT_SERVO.max_velocity, "velocity limit, rad/s", lo=0.0, hi=1000.0,
              lo_open=True),
    ParamSpec("servo.max_acceleration", _DEFAULT_SERVO.max_acceleration, "acceleration limit, rad/s^2", lo=0.0,
              hi=1e6, lo_open=True),
    ParamSpec("servo.inertia", _DEFAULT_SERVO.inertia, "reflected inertia per axis, kg m^2", lo=0.0, hi=1000.0),
    ParamSpec("servo.max_effort", _DEFAULT_SERVO.max_effort, "torque limit per axis, N m", lo=0.0, hi=1e6,
              lo_open=True),
    ParamSpec("servo.encoder_resolution", _DEFAULT_SERVO.encoder_resolution, "encoder resolution, rad per count"
              " (0 = none)", lo=0.0, hi=0.1),
    ParamSpec("servo.noise_std", _DEFAULT_SERVO.noise_std, "encoder noise standard deviation, rad", lo=0.0, hi=0.1),
    ParamSpec("servo.seed", 0, "seed of the encoder noise", lo=0, hi=2**31 - 1),
    ParamSpec("fault.stall", [False, False, False], "inject a stall (axis blocked) per axis", length=3),
    ParamSpec("fault.encoder_dropout", [False, False, False], "inject an encoder drop-out per axis", length=3),
)

_SERVO_KEYS = ("natural_frequency", "damping", "max_velocity", "max_acceleration", "inertia", "max_effort",
               "encoder_resolution", "noise_std")


def servo_params_from(values: dict[str, Any]) -> ServoParams:
    """ServoParams from the ``servo.*`` parameter values."""
    return ServoParams(**{k: float(values[f"servo.{k}"]) for k in _SERVO_KEYS})


def _check_servo(values: Any) -> str | None:
    try:
        servo_params_from(values)
    except ValueError as exc:
        return str(exc)
    return None


LATE_FRACTION = 0.5
"""On wall time, diagnostics WARN when the model updates at less than this fraction of ``rate_hz`` (an executor
saturated by messages runs its timers late: docs/reliability.md); on simulated time the clock's step sets it."""


class MotorDriverNode(Node):
    """The simulated drives. ``kwargs`` go to ``rclpy.node.Node`` (parameter_overrides, cli_args, context, ...)."""

    def __init__(self, node_name: str = "motor_driver_node", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.diagnostics = Diagnostics(self, "servo drives", self._diagnostic_state)
        self.params = ParameterSet(self, DRIVER_SPECS, checks=[_check_servo], on_change=self._params_changed)
        self.design_params = DesignParameters(self, on_change=self._design_changed)
        self.mechanism = MechanismParameters(self)
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        design = self.design_params.design
        if self.mechanism.is_rrr:
            rrr = self.mechanism.rrr
            self._continuous = continuous_joints(rrr.limits())
            lower = np.where(self._continuous, -CONTINUOUS_STOP, rrr.limits()[:, 0])
            upper = np.where(self._continuous, CONTINUOUS_STOP, rrr.limits()[:, 1])
            home = rrr.ik(rrr.home()).q
        else:
            self._continuous = np.zeros(3, dtype=bool)
            lower, upper = design.strokes[:, 0], design.strokes[:, 1]
            home = None
        self._wrap = bool(self._continuous.any())
        if self.params["start_at_home"]:
            initial = home if home is not None else design.joint_from_model(inverse_kinematics(
                design, home_pose(design)).gamma)
        else:
            initial = np.asarray(self.params["initial_position"], dtype=float)
        self.model = ServoModel(servo_params_from(self.params.values), lower, upper,
                                initial, seed=int(self.params["servo.seed"]))
        self._apply_faults()
        self._last_command_time: Any = None
        self._stale = False
        self._last_step: Any = None
        self._next_publish: int | None = None  # node-clock ns of the next joint_states on the rate_hz grid
        self._ticks = 0  # model updates since the last diagnostics: the achieved update rate
        self._rate_window: tuple[int, int] | None = None  # (node-clock ns, ticks) at the last diagnostics
        self._limits = self._float_limits()  # for the per-command check
        self._js_msg = joint_state(topics.JOINT_NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3)  # reused per publication

        self._pub = self.create_publisher(JointState, topics.JOINT_STATES.name, qos.profile(topics.JOINT_STATES))
        self.create_subscription(JointState, topics.ACTUATOR_COMMANDS.name, self._on_command,
                                 qos.input_profile(topics.ACTUATOR_COMMANDS))
        self._timer = None
        if self._sim_time:
            self.create_subscription(Clock, topics.CLOCK.name, self._on_clock, qos.profile(topics.CLOCK))
        else:
            self._timer = self.create_timer(1.0 / self.params["rate_hz"], self._tick)

    # ------------------------------------------------------------------ parameters
    def _params_changed(self, names: set[str]) -> None:
        if any(n.startswith("servo.") and n != "servo.seed" for n in names):
            self.model.params = servo_params_from(self.params.values)
        if names & {"fault.stall", "fault.encoder_dropout"}:
            self._apply_faults()
        if "rate_hz" in names and self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / self.params["rate_hz"], self._tick)

    def _design_changed(self, design: SSTDesign) -> None:
        if self.mechanism.is_rrr:
            return
        self.model.lower = design.strokes[:, 0].copy()
        self.model.upper = design.strokes[:, 1].copy()
        self._limits = self._float_limits()

    def _apply_faults(self) -> None:
        self.model.set_faults(stalled=self.params["fault.stall"], dropout=self.params["fault.encoder_dropout"])

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: JointState) -> None:
        try:
            position, _, _ = joint_state_floats(msg, topics.JOINT_NAMES)
        except MessageError as exc:
            self.diagnostics.reject(exc.reason, str(exc))
            return
        if self._wrap:
            position = tuple(self._unwrap_command(np.array(position)).tolist())
        outside = [i for i, (x, (lo, hi)) in enumerate(zip(position, self._limits)) if x < lo - 1e-9 or x > hi + 1e-9]
        if outside:
            axes = ", ".join(f"{topics.JOINT_NAMES[i]} = {position[i]:.6g} rad" for i in outside)
            self.diagnostics.reject("out_of_stroke", f"command outside the strokes: {axes}")
            return
        self.model.set_command(position)
        self._last_command_time = self.get_clock().now()
        self._stale = False
        self.diagnostics.counters["commands_accepted"] += 1

    def _float_limits(self) -> tuple[tuple[float, float], ...]:
        """(lo, hi) in rad per axis that commands must respect: the model's stops, i.e. the strokes (SST, kept
        equal to the design's in :meth:`_design_changed`) or the far stops (3-RRR)."""
        return tuple(zip(self.model.lower.tolist(), self.model.upper.tolist()))

    def _unwrap_command(self, position: np.ndarray) -> np.ndarray:
        """Continuous joints: the representative of each commanded angle nearest the current set-point."""
        cmd = self.model.command
        near = cmd + np.remainder(position - cmd + np.pi, _TWO_PI) - np.pi
        return np.where(self._continuous, near, position)

    def _wrapped(self, q: np.ndarray) -> np.ndarray:
        """Angles of continuous joints wrapped into (-pi, pi] (others unchanged)."""
        w = np.pi - np.remainder(np.pi - q, _TWO_PI)
        return np.where(self._continuous, w, q)

    # ------------------------------------------------------------------ stepping
    def _on_clock(self, msg: Clock) -> None:
        from rclpy.time import Time
        self._advance(Time.from_msg(msg.clock, clock_type=self.get_clock().clock_type))

    def _tick(self) -> None:
        self._advance(self.get_clock().now())

    def _advance(self, now: Any) -> None:
        t = now.nanoseconds
        if self._last_step is None or t < self._last_step:
            # first tick, or time went backwards (sim restart, bag loop): resynchronise, do not integrate
            self._last_step = t
            self._next_publish = None
        dt = min((t - self._last_step) * 1e-9, 1.0)
        self._ticks += 1
        self._check_watchdog(now)
        self.model.step(dt)
        self._last_step = t
        period_ns = int(1e9 / self.params["rate_hz"])
        due = self._next_publish
        if due is not None and t < due - period_ns // 10:  # (a tick up to a tenth of a period early counts)
            return
        # the next one a period after this one's slot on a fixed grid: a late tick followed by an on-time one
        # publishes both (the rate stays rate_hz), and a drive more than a period behind resynchronises
        self._next_publish = due + period_ns if due is not None and t - due < period_ns else t + period_ns
        position = self.model.reading()
        if position is None:  # an encoder is out: publish nothing rather than a stale or NaN position
            self.diagnostics.counters["joint_states_withheld"] += 1
            return
        m = self.model
        if self._wrap:
            position = self._wrapped(np.array(position)).tolist()
        js = self._js_msg  # fields set here; publish() serialises synchronously
        js.position = position
        js.velocity, js.effort = m.velocity_effort()
        js.header.stamp = now.to_msg()
        self._pub.publish(js)
        self.diagnostics.counters["joint_states_published"] += 1

    def _check_watchdog(self, now: Any) -> None:
        timeout = self.params["command_timeout"]
        if timeout <= 0.0 or self._last_command_time is None or self._stale:
            return
        if (now - self._last_command_time).nanoseconds * 1e-9 > timeout:
            self._stale = True
            self.model.set_command(self.model.position)
            self.diagnostics.counters["watchdog_trips"] += 1
            self.diagnostics.throttle.warn("watchdog", f"no command for {timeout:g} s: stopping where the drives are")

    # ------------------------------------------------------------------ diagnostics
    def _diagnostic_state(self) -> tuple[bytes, str, dict[str, object]]:
        m = self.model
        faults = [f"stall {topics.JOINT_NAMES[i]}" for i in np.flatnonzero(m.stalled)]
        faults += [f"encoder drop-out {topics.JOINT_NAMES[i]}" for i in np.flatnonzero(m.dropout)]
        position, command = (self._wrapped(m.position), self._wrapped(m.command)) if self._wrap else (
            m.position, m.command)
        values: dict[str, object] = {
            "position": position, "velocity": m.velocity, "effort": m.effort, "command": command,
            "following_error": m.following_error, "at_hard_stop": m.at_stop.astype(int),
            "faults": ", ".join(faults) or "none", "sim_time": self._sim_time,
        }
        if self._last_command_time is not None:
            values["command_age_s"] = (self.get_clock().now() - self._last_command_time).nanoseconds * 1e-9
        rate = self._achieved_rate()
        if rate is not None:
            values["update_rate_hz"] = rate
        if faults:
            return ERROR, "fault: " + ", ".join(faults), values
        if self._stale:
            return WARN, f"stale command (no command for > {self.params['command_timeout']:g} s): holding", values
        wanted = self.params["rate_hz"]
        if rate is not None and not self._sim_time and rate < LATE_FRACTION * wanted:  # (sim: the clock's step)
            return WARN, (f"running late: {rate:.0f} Hz of rate_hz {wanted:g} Hz (the executor is saturated;"
                          " joint_states come at that rate)"), values
        if self._last_command_time is None:
            return OK, "holding start position (no command yet)", values
        return OK, "following", values

    def _achieved_rate(self) -> float | None:
        """Model updates per s (node clock) since the previous call, or None over less than 0.5 s."""
        now, ticks = self.get_clock().now().nanoseconds, self._ticks
        last = self._rate_window
        if last is None or now < last[0]:
            self._rate_window = (now, ticks)
            return None
        span = (now - last[0]) * 1e-9
        if span < 0.5:
            return None
        self._rate_window = (now, ticks)
        return (ticks - last[1]) / span


def main(args: list[str] | None = None) -> int:
    """Console script ``motor_driver_node``."""
    return run_node(lambda: MotorDriverNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
