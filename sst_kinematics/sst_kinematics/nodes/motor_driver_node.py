"""motor_driver_node: three position-controlled drives behind the drive interface, as a managed (lifecycle) node.

Follows ``actuator_commands`` (JointState, gamma_1..gamma_3, rad) with ONE drive backend, picked by the
``drive`` parameter from :data:`sst_kinematics.drive.backends.BACKENDS` (``sim``, the default: the
simulated servos), and publishes ``joint_states`` (position rad, velocity rad/s, effort N m) at ``rate_hz``.
Every registered backend's parameters are declared (``servo.*``/``fault.*`` for sim, ``dynamixel.*``,
``canopen.*``), and the per-actuator ``limits.*`` (:data:`~sst_kinematics.drive.limits.LIMIT_SPECS`, the list
ik_node plans under: one definition, set once under ``/**`` in the params files) that the backend enforces: the
simulated servos move under them (live), the Dynamixel profile and the CANopen profile objects are written from
them (read at configure). A removed parameter that duplicated a limit (``servo.max_velocity``, ...,
:data:`~sst_kinematics.drive.limits.REMOVED_DRIVE_PARAMS`) refuses the start with the one to use. The cycle (commands, watchdog, timing, faults, status text) is
:class:`sst_kinematics.drive.cycle.DriveCycle`. The lifecycle (docs/ros_interface.md, "The managed drive";
docs/hardware.md, what each transition does to the bus):

* **unconfigured**: parameters declared and validated on set; no backend, no topics.
* **configure**: the mechanism's joint space (``DriveAxes``: its strokes, the start position for a simulated
  drive), the backend made and configured (the bus opened and verified), the topics created. A start position
  that cannot be, or a backend that refuses (a DriveFault), fails it: unconfigured with the reason.
* **activate**: the backend enabled at its present position (nothing queued is replayed); following and
  publishing. **deactivate**: stop dead, hold or release torque (``torque_on_deactivate``), stop following.
* **cleanup** / **shutdown**: the bus closed, the topics released. SIGINT/SIGTERM run shutdown.
* **A DriveFault while active** (e.g. the sim's injected ``stall``/``encoder_lost``, a bus that stops
  answering): every axis emergency-stopped, diagnostics ERROR with the reason, and the lifecycle through
  ErrorProcessing (a deactivate that fails with ``"<reason>: <detail>"``) to unconfigured, the bus closed.
  Only lifecycle transitions (configure, activate) bring it back.

With ``use_sim_time`` the drive cycles on each /clock message (lock-step, a run is deterministic), else on a
``rate_hz`` timer. One code path for both mechanisms (continuous 3-RRR joints: shortest way, reported wrapped).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import MessageError, joint_state, joint_state_floats
from sst_msgs_py.node import ERROR, WARN, Diagnostics, ManagedNode, ParameterSet, ParamSpec, level_byte, run_node
from sst_msgs_py.node.lifecycle import SUCCESS, TRANSITION_ERROR

from sst_msgs_py import qos, topics

from ..drive.axes import DriveAxes
from ..drive.backends import BACKENDS, DEFAULT_BACKEND, BackendSpec
from ..drive.cycle import LATE_FRACTION, DriveCycle
from ..drive.interface import DriveBackend, DriveFault
from ..drive.limits import LIMIT_SPECS, REMOVED_DRIVE_PARAMS
from ..ros_params import ModelParameters

__all__ = ["DRIVER_SPECS", "LATE_FRACTION", "MotorDriverNode", "main"]

DRIVER_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("autostart", False, "configure and activate at start-up, for running without a lifecycle manager"
              " (pip installs have no ros2 lifecycle); false: come up unconfigured", read_only=True),
    ParamSpec("drive", DEFAULT_BACKEND, "the drive backend: sim (simulated servos), or a bus (docs/hardware.md);"
              " changes only while unconfigured", choices=tuple(BACKENDS)),
    ParamSpec("rate_hz", 500.0, "joint_states publish and drive cycle rate in Hz", lo=0.0, hi=10000.0,
              lo_open=True),
    ParamSpec("command_timeout", 0.0, "watchdog in s: a command older than this is stale and the drives stop"
              " where they are (also mid-move); 0 = off (hold the last command indefinitely)", lo=0.0, hi=3600.0),
    ParamSpec("torque_on_deactivate", "hold", "deactivate stops the axes, then hold: torque stays on at the"
              " stopped position (the wrist keeps its pose under load; it resists a hand) or release: torque off"
              " (a loaded or unbalanced wrist sags or falls unless braked; safe to move by hand)",
              choices=("hold", "release")),
    ParamSpec("start_at_home", True, "simulated drive: start at the IK of the design's home pose (else at"
              " initial_position); with mechanism rrr the 3-RRR's home R = I"),
    ParamSpec("initial_position", [float(np.pi / 4)] * 3, "simulated drive: start positions gamma_1..gamma_3"
              " in rad", length=3, lo=-float(np.pi), hi=float(np.pi)),
)
_CONFIGURED_ONLY = {"drive", "start_at_home", "initial_position", "torque_on_deactivate"}
"""Node parameters a configured drive was built from: refused while configured (cleanup first)."""


class MotorDriverNode(ManagedNode):
    """The drives, a lifecycle node. ``kwargs`` go to ``rclpy.node.Node`` (parameter_overrides, cli_args, ...).

    Attributes:
        backend: the configured :class:`~sst_kinematics.drive.interface.DriveBackend`, else None.
        cycle: its :class:`~sst_kinematics.drive.cycle.DriveCycle` while configured, else None.
        axes: the :class:`DriveAxes` (stops, continuous joints) while configured, else None.
        model: the sim backend's :class:`~sst_kinematics.drive.servo_model.ServoModel` (None otherwise).
    """

    def __init__(self, node_name: str = "motor_driver_node", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.backend: DriveBackend | None = None
        self.cycle: DriveCycle | None = None
        self.axes: DriveAxes | None = None
        self._pub = self._sub = self._timer = self._clock_sub = None
        removed = sorted(set(self._parameter_overrides) & set(REMOVED_DRIVE_PARAMS))
        if removed:
            raise ValueError("; ".join(f"{name} was removed: set {REMOVED_DRIVE_PARAMS[name]} (per actuator, under"
                                       " /** so that ik_node plans under the same limits)" for name in removed))
        self.add_on_set_parameters_callback(self._refuse_while_configured)
        self.params = ParameterSet(self, DRIVER_SPECS, on_change=self._params_changed)
        self.limits = ParameterSet(self, LIMIT_SPECS, on_change=self._limits_changed)
        self.backend_params = {name: ParameterSet(self, spec.params, checks=[spec.check] if spec.check else [],
                                                  on_change=lambda names, spec=spec: self._backend_changed(spec, names))
                               for name, spec in BACKENDS.items()}
        # design.*, mechanism, rrr.*: the group every kinematics node shares; read at configure
        self.models = ModelParameters(self, on_change=lambda _: self._design_changed())
        self.design_params, self.mechanism_params = self.models.design_params, self.models.mechanism
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._js_msg = joint_state(topics.JOINT_NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3)  # reused per publication
        self.diagnostics = Diagnostics(self, "drives", self._diagnostic_state)
        if self.params["autostart"]:
            self.bring_up()

    @property
    def spec(self) -> BackendSpec:
        """The :class:`BackendSpec` the ``drive`` parameter names."""
        return BACKENDS[self.params["drive"]]

    @property
    def model(self) -> Any:
        """The sim backend's servo model while configured (what tests look at), else None."""
        return getattr(self.backend, "model", None)

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Make and configure the backend over the mechanism's joint space; create the topics."""
        return self.guarded("configure", self._configure)

    def _configure(self) -> TransitionCallbackReturn:
        spec = self.spec
        try:
            mechanism = self.models.model
            axes = DriveAxes.of(mechanism)
            if spec.simulated:
                axes = axes.starting_at(axes.start_position(mechanism, bool(self.params["start_at_home"]),
                                                            self.params["initial_position"]))
            values = {**self.backend_params[spec.name].values, **self.limits.values, "torque_on_deactivate":
                      self.params["torque_on_deactivate"]}
            backend = spec.make(values, axes.names)
        except ValueError as exc:
            return self.fail("configure", str(exc))
        try:
            backend.configure(axes)
        except DriveFault as fault:
            backend.cleanup()
            return self.fail("configure", fault.text)
        self.backend, self.axes = backend, axes
        self.cycle = DriveCycle(backend, axes, self.diagnostics.counters, rate_hz=self.params["rate_hz"],
                                command_timeout=self.params["command_timeout"])
        self._pub = self.create_lifecycle_publisher(JointState, topics.JOINT_STATES.name,
                                                    qos.profile(topics.JOINT_STATES))
        self._sub = self.create_subscription(JointState, topics.ACTUATOR_COMMANDS.name, self._on_command,
                                             qos.input_profile(topics.ACTUATOR_COMMANDS))
        self.get_logger().debug(f"configured: {spec.name} drive, {mechanism.name}")
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable the drive at its present position; follow commands and publish joint_states."""
        return self.guarded("activate", self._activate)

    def _activate(self) -> TransitionCallbackReturn:
        result = super().on_activate(None)  # enables the lifecycle publisher
        if result != SUCCESS:
            return result
        try:
            self.cycle.activate(self.get_clock().now().nanoseconds)
        except DriveFault as fault:
            return self._error("activate", fault)
        if self._sim_time:
            self._clock_sub = self.create_subscription(Clock, topics.CLOCK.name, self._on_clock,
                                                       qos.profile(topics.CLOCK))
        else:
            self._timer = self.create_timer(1.0 / self.params["rate_hz"], self._tick)
        self.get_logger().debug("active: following actuator_commands")
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop dead, hold or release torque, stop following and publishing (a faulted drive: ErrorProcessing)."""
        return self.guarded("deactivate", self._deactivate)

    def _deactivate(self) -> TransitionCallbackReturn:
        self._stop_cycling()
        if self.cycle.fault is not None:
            return self._error("cycle", self.cycle.fault)
        self.cycle.deactivate(release=self.params["torque_on_deactivate"] == "release")
        self.get_logger().info(f"inactive: {self.params['torque_on_deactivate']} at"
                               f" {np.round(self.cycle.setpoint, 6).tolist()} rad")
        return super().on_deactivate(None)

    def _error(self, where: str, fault: DriveFault) -> TransitionCallbackReturn:
        """A DriveFault (already emergency-stopped by the cycle): ErrorProcessing with ``"<reason>: <detail>"``."""
        self.failure = f"fault in {where}: {fault.text}"
        self.get_logger().error(self.failure)
        return TRANSITION_ERROR

    def guarded(self, transition: str, body: Any) -> TransitionCallbackReturn:
        result = super().guarded(transition, body)
        if result == TRANSITION_ERROR and self.backend is not None:
            self.backend.emergency_stop(self.failure)  # (never raises) every error stops the axes first
        return result

    def release(self) -> None:
        """Close the bus and release the topics."""
        self._stop_cycling()
        if self._pub is not None:
            self.destroy_lifecycle_publisher(self._pub)
        if self._sub is not None:
            self.destroy_subscription(self._sub)
        if self.backend is not None:
            self.backend.cleanup()
        self._pub = self._sub = self.backend = self.cycle = self.axes = None

    def _stop_cycling(self) -> None:
        if self.cycle is not None:
            self.cycle.following = False
        if self._timer is not None:
            self.destroy_timer(self._timer)
        if self._clock_sub is not None:
            self.destroy_subscription(self._clock_sub)
        self._timer = self._clock_sub = None

    # ------------------------------------------------------------------ parameters
    def _refuse_while_configured(self, params: list) -> SetParametersResult:
        """A configured drive was built from ``drive``, the start and the backends' parameters: only the backend's
        ``live`` ones may change until cleanup."""
        if self.backend is not None:
            live = self.spec.live
            fixed = _CONFIGURED_ONLY.union({s.name for s in LIMIT_SPECS},
                                           *({s.name for s in b.params} for b in BACKENDS.values()))
            for p in params:
                if p.name in fixed and p.name not in live:
                    return SetParametersResult(successful=False, reason=f"{p.name} cannot change while the drive is"
                                               f" {self.lifecycle_state}: deactivate and cleanup first")
        return SetParametersResult(successful=True)

    def _params_changed(self, names: set[str]) -> None:
        if self.cycle is None:
            return  # read at configure
        self.cycle.rate_hz, self.cycle.command_timeout = self.params["rate_hz"], self.params["command_timeout"]
        if "rate_hz" in names and self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / self.params["rate_hz"], self._tick)

    def _backend_changed(self, spec: BackendSpec, names: set[str]) -> None:
        if self.backend is not None and spec is self.spec:
            self.backend.update({n: self.backend_params[spec.name][n] for n in names})

    def _limits_changed(self, names: set[str]) -> None:
        live = {n for n in names if n in self.spec.live}
        if self.backend is not None and live:
            self.backend.update({n: self.limits[n] for n in live})

    def _design_changed(self) -> None:
        if self.backend is not None:
            self.get_logger().warning("the design changed while configured: the drive keeps the strokes it was"
                                      " configured with until the next configure")

    # ------------------------------------------------------------------ commands and the cycle
    def _on_command(self, msg: JointState) -> None:
        cycle = self.cycle
        if cycle is None or not cycle.following:
            self.diagnostics.reject("inactive", f"the drive is {self.lifecycle_state}: command ignored (activate it)")
            return
        try:
            position, _, _ = joint_state_floats(msg, topics.JOINT_NAMES)
        except MessageError as exc:
            self.diagnostics.reject(exc.reason, str(exc))
            return
        rejection = cycle.command(position, self.get_clock().now().nanoseconds)
        if rejection is not None:
            self.diagnostics.reject(rejection.reason, rejection.message)

    def _on_clock(self, msg: Clock) -> None:
        self._cycle_at(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _tick(self) -> None:
        # each call of the rate_hz timer is a slot of its own: rcl_timer_call moves the timer's next call past now
        # (skipping the slots a late executor missed, never a burst), so every tick publishes (docs/reliability.md)
        self._cycle_at(self.get_clock().now().nanoseconds, own_slot=True)

    def _cycle_at(self, t: int, own_slot: bool = False) -> None:
        cycle = self.cycle
        if cycle is None:
            return
        try:
            reading = cycle.step(t, own_slot)
        except DriveFault:  # the cycle stopped every axis; the lifecycle goes to ErrorProcessing
            self.get_logger().error(f"drive fault: {cycle.fault.text}: stopping every axis")
            if self.lifecycle_state == "active":
                self.trigger_deactivate()
            return
        if reading is None:
            return
        js = self._js_msg  # fields set here; publish() serialises synchronously
        js.position, js.velocity, js.effort = reading.position, reading.velocity, reading.effort
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(t, 1_000_000_000)
        self._pub.publish(js)

    # ------------------------------------------------------------------ diagnostics
    def _diagnostic_state(self) -> tuple[bytes, str, dict[str, object]]:
        state = self.lifecycle_state
        values: dict[str, object] = {"lifecycle_state": state, "drive": self.params["drive"],
                                     "sim_time": self._sim_time}
        if self.failure is not None:
            values["last_failure"] = self.failure
        if self.cycle is None:  # unconfigured or finalized: nothing is driven
            if state == "finalized":
                return level_byte(WARN), "finalized: shut down (start the node again to drive)", values
            if self.failure is not None:
                return level_byte(ERROR), f"{state}: {self.failure}", values
            return level_byte(WARN), f"{state}: not driving (configure and activate it)", values
        level, message, more = self.cycle.status(self.get_clock().now().nanoseconds, self._sim_time)
        values.update(more)
        if state != "active":
            why = f" ({self.failure})" if self.failure is not None and level != ERROR else ""
            message = f"{state}: {message}{why}"
        return level_byte(level), message, values


def main(args: list[str] | None = None) -> int:
    """Console script ``motor_driver_node``."""
    return run_node(lambda: MotorDriverNode(), args)


if __name__ == "__main__":
    raise SystemExit(main())
