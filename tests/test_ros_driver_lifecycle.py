"""The managed drive over real DDS: motor_driver_node's lifecycle driven through its standard services.

The drive runs as its own process (its console script, no ``autostart``); the test is a plain rclpy
client that calls ``<node>/get_state``, ``<node>/get_available_transitions`` and ``<node>/change_state``
the way ``ros2 lifecycle get`` / ``ros2 lifecycle set`` do (set: look the label up among the available
transitions, then send that transition), and watches ``joint_states``, ``<node>/transition_event`` and
/diagnostics. Expected positions come from the test's own IK and the encoder resolution of the params file.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State, Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from rcl_interfaces.srv import SetParameters
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import joint_state
from sst_msgs_py.testing.ros import RosHarness, latest_status, start_node, status_values

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_from_zyz
from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "sst_bringup" / "config" / "isotropic.yaml"
DESIGN = SSTDesign.isotropic()
HOME = inverse_kinematics(DESIGN, matrix_from_zyz(*DESIGN.home_orientation_zyz)).gamma
RESOLUTION = 2.0 * np.pi / 2**20  # isotropic.yaml: servo.encoder_resolution (20-bit)
NAMES = list(topics.JOINT_NAMES)


def following(status: DiagnosticStatus) -> bool:
    """An active drive following its command: OK ``following``, or (a busy host) WARN ``running late: ...``,
    the honest report of a drive whose timer the host runs late; never stale, faulted or inactive."""
    return (status.message == "following" and status.level == DiagnosticStatus.OK) or (
        status.message.startswith("running late") and status.level == DiagnosticStatus.WARN)


def healthy(status: DiagnosticStatus) -> bool:
    """An active drive with nothing wrong: OK, or (a busy host) WARN ``running late: ...``."""
    return status.level == DiagnosticStatus.OK or (
        status.message.startswith("running late") and status.level == DiagnosticStatus.WARN)


def stamp_s(msg) -> float:
    """A message's header stamp in s (the drive stamps with its node clock: system time, or /clock)."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class LifecycleClient:
    """A plain rclpy client of one drive's lifecycle and parameter services (what ``ros2 lifecycle`` uses)."""

    def __init__(self, h: RosHarness, ns: str) -> None:
        self.h, self.ns = h, ns
        self.node = f"/{ns}/motor_driver_node"
        p = h.probe
        self.get_state_client = p.create_client(GetState, f"{self.node}/get_state")
        self.transitions_client = p.create_client(GetAvailableTransitions, f"{self.node}/get_available_transitions")
        self.states_client = p.create_client(GetAvailableStates, f"{self.node}/get_available_states")
        self.change_client = p.create_client(ChangeState, f"{self.node}/change_state")
        self.params_client = p.create_client(SetParameters, f"{self.node}/set_parameters")
        self.js = h.collect(JointState, f"/{ns}/joint_states")
        self.events = h.collect(TransitionEvent, f"{self.node}/transition_event", qos.RELIABLE)
        self.diags = h.collect(DiagnosticArray, "/diagnostics")
        self.command = h.publisher(JointState, f"/{ns}/actuator_commands")

    def wait_ready(self) -> None:
        """Every service ready AND answering: ``service_is_ready`` says the server's request reader matched,
        not that the server has matched this client's response reader yet, so a first request can be answered
        into the void. Handshake with requests that change nothing (an unknown transition id is refused,
        an empty parameter list sets nothing), resent until one is answered."""
        harmless = ((self.get_state_client, GetState.Request()),
                    (self.transitions_client, GetAvailableTransitions.Request()),
                    (self.change_client, ChangeState.Request(transition=Transition(id=255))),
                    (self.params_client, SetParameters.Request()))
        for client, request in harmless:
            assert self.h.spin_until(client.service_is_ready, 20.0) or self._died(), f"{client.srv_name} never came up"
            deadline = time.monotonic() + 20.0
            while True:
                future = client.call_async(request)
                if self.h.spin_until(future.done, 0.5) or self._died():
                    break
                client.remove_pending_request(future)
                assert time.monotonic() < deadline, f"{client.srv_name} never answered"

    def _died(self) -> bool:
        """Fails with the node's output if it is gone (a process); False otherwise."""
        return False

    def call(self, client, request, timeout: float = 10.0):
        future = client.call_async(request)
        assert self.h.spin_until(future.done, timeout) or self._died(), f"no answer from {client.srv_name}"
        return future.result()

    def state(self) -> tuple[int, str]:
        """``ros2 lifecycle get``."""
        s = self.call(self.get_state_client, GetState.Request()).current_state
        return s.id, s.label

    def available(self) -> list[str]:
        return [t.transition.label for t in
                self.call(self.transitions_client, GetAvailableTransitions.Request()).available_transitions]

    def set(self, label: str) -> bool:
        """``ros2 lifecycle set <node> <label>``: the transition as listed by get_available_transitions."""
        found = [t.transition for t in
                 self.call(self.transitions_client, GetAvailableTransitions.Request()).available_transitions
                 if t.transition.label == label]
        assert found, f"{label} not available in {self.state()}: {self.available()}"
        return self.call(self.change_client, ChangeState.Request(transition=found[0])).success

    def change(self, transition_id: int = 0, label: str = "") -> bool:
        """A raw change_state request (what any client may send, available or not)."""
        return self.call(self.change_client, ChangeState.Request(transition=Transition(id=transition_id,
                                                                                        label=label))).success

    def set_params(self, **values) -> None:
        req = SetParameters.Request(parameters=[Parameter(k.replace("__", "."), value=v).to_parameter_msg()
                                                for k, v in values.items()])
        results = self.call(self.params_client, req).results
        assert all(r.successful for r in results), [r.reason for r in results]

    def status(self) -> DiagnosticStatus | None:
        return latest_status(self.diags, "motor_driver_node")

    def wait_status(self, predicate, timeout: float = 5.0) -> DiagnosticStatus:
        """Wait for a /diagnostics status of the drive published after now that satisfies ``predicate``."""
        n = len(self.diags)

        def fresh():
            found = [s for a in self.diags[n:] for s in a.status if s.name.startswith("motor_driver_node:")]
            return found[-1] if found and predicate(found[-1]) else None
        assert self.h.spin_until(lambda: fresh() is not None, timeout) or self._died(), \
            f"no matching diagnostics; last: {self.status()}"
        return fresh()

    def position(self) -> np.ndarray:
        return np.array(self.js[-1].position)

    def settled_on(self, gamma: np.ndarray, tol: float = 2 * RESOLUTION) -> bool:
        return bool(self.js) and float(np.max(np.abs(self.position() - gamma))) < tol



CONTROL = ("import sys; from rclpy.node import Node; from sst_msgs_py.node import run_node;"
           " sys.exit(run_node(lambda: Node('control_node'), sys.argv[1:]))")
"""A bare node on the same runner (rclpy, DDS, the signal handling; nothing to release): the control a drive's
exit time is measured against, side by side, so a busy host slows both alike."""
STOP_MARGIN_S = 0.5


def stops_promptly(drive_s: float, control_s: float) -> bool:
    """The drive exited within twice the control's time plus STOP_MARGIN_S: its shutdown transition (release the
    bus and the topics, announce it, tear down a lifecycle node's services) is CPU work the host slows alike; a
    shutdown that waits on anything (a timeout, a join) exceeds it. Measured here: 0.64-0.83 s against 0.62-0.78 s
    (a 2 s sleep in the release fails it)."""
    return drive_s <= 2.0 * control_s + STOP_MARGIN_S


class Drive(LifecycleClient):
    """The driver as its own process (its console script) and a lifecycle client for it, beside a control process."""

    def __init__(self, h: RosHarness, ns: str, *extra: str) -> None:
        super().__init__(h, ns)
        self.proc = start_node("motor_driver_node", ns, PARAMS, *extra)
        self.control = subprocess.Popen([sys.executable, "-c", CONTROL, "--ros-args", "-r", f"__ns:=/{ns}"],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.wait_ready()
        assert h.spin_until(lambda: ("control_node", f"/{ns}") in h.probe.get_node_names_and_namespaces(), 20.0), \
            self.control.poll()

    def _died(self) -> bool:
        assert self.proc.poll() is None, self.proc.communicate()
        return False

    def stop(self, sig: int = signal.SIGINT) -> tuple[float, float, str]:
        """Signal the drive and the control at once; (the drive's exit time, the control's, s; its stderr)."""
        t0 = time.monotonic()
        exited: dict[str, float] = {}
        self.control.send_signal(sig)
        self.proc.send_signal(sig)
        while len(exited) < 2 and time.monotonic() < t0 + 30.0:
            for name, proc in (("drive", self.proc), ("control", self.control)):
                if name not in exited and proc.poll() is not None:
                    exited[name] = time.monotonic() - t0
            time.sleep(0.005)
        for proc in (self.proc, self.control):
            if proc.poll() is None:
                proc.kill()
        _, err = self.proc.communicate()
        self.control.communicate()
        assert len(exited) == 2, f"ignored signal {sig}: {exited}"
        assert self.control.returncode == 0, "the control node did not exit cleanly"
        return exited["drive"], exited["control"], err


@pytest.fixture
def h():
    with RosHarness() as harness:
        yield harness


def test_every_transition_over_the_lifecycle_services(h):
    ns = f"lc_{os.getpid()}"
    d = Drive(h, ns)
    try:
        # the standard interface, as ros2 lifecycle finds it
        services = dict(h.probe.get_service_names_and_types())
        for name, srv in (("get_state", "GetState"), ("change_state", "ChangeState"),
                          ("get_available_states", "GetAvailableStates"),
                          ("get_available_transitions", "GetAvailableTransitions")):
            assert services.get(f"{d.node}/{name}") == [f"lifecycle_msgs/srv/{srv}"], name
        assert h.spin_until(lambda: dict(h.probe.get_topic_names_and_types()).get(f"{d.node}/transition_event")
                            == ["lifecycle_msgs/msg/TransitionEvent"], 5.0)
        states = {s.label for s in d.call(d.states_client, GetAvailableStates.Request()).available_states}
        assert {"unconfigured", "inactive", "active", "finalized", "configuring", "errorprocessing"} <= states

        # unconfigured at start: no model, no joint_states publisher, no command subscriber
        assert d.state() == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
        assert sorted(d.available()) == ["configure", "shutdown"]
        assert h.probe.count_publishers(f"/{ns}/joint_states") == 0
        assert d.command.get_subscription_count() == 0
        status = d.wait_status(lambda s: True)
        assert status_values(status)["lifecycle_state"] == "unconfigured" and "unconfigured" in status.message

        # invalid transitions are refused and the node lives on (by label and by a raw id)
        assert d.change(label="activate") is False
        assert d.change(Transition.TRANSITION_ACTIVATE) is False
        assert d.change(Transition.TRANSITION_DEACTIVATE) is False
        assert d.change(Transition.TRANSITION_ACTIVE_SHUTDOWN) is False
        assert d.state()[1] == "unconfigured" and d.proc.poll() is None

        # configure -> inactive: the command subscription exists, a command is refused and nothing is published
        assert d.set("configure") and d.state() == (State.PRIMARY_STATE_INACTIVE, "inactive")
        assert sorted(d.available()) == ["activate", "cleanup", "shutdown"]
        assert h.wait_for_subscribers(d.command, timeout=10.0)
        A = inverse_kinematics(DESIGN, matrix_from_zyz(0.6, 0.8, 0.05)).gamma
        d.command.publish(joint_state(NAMES, A))
        status = d.wait_status(lambda s: int(status_values(s).get("rejected.inactive", 0)) >= 1)
        assert status.level == DiagnosticStatus.WARN and status.message.startswith("inactive")
        assert status_values(status)["lifecycle_state"] == "inactive"
        assert d.js == []  # an inactive drive publishes no joint_states (and never moved: activation starts at HOME)

        # activate: joint_states from the start position; the command sent while inactive is not replayed
        assert d.set("activate") and d.state() == (State.PRIMARY_STATE_ACTIVE, "active")
        assert sorted(d.available()) == ["deactivate", "shutdown"]
        assert h.spin_until(lambda: len(d.js) >= 100, 10.0)  # 0.2 s at rate_hz 500
        assert np.max(np.abs(np.array([m.position for m in d.js]) - HOME)) < 2 * RESOLUTION
        d.command.publish(joint_state(NAMES, A))
        assert h.spin_until(lambda: d.settled_on(A), 5.0), d.position()

        # deactivate mid-move (a slow move, so it is surely mid-way): the drive stops dead where it is and holds;
        # no joint_states while inactive
        d.set_params(limits__max_velocity=[0.2] * 3)
        B = inverse_kinematics(DESIGN, matrix_from_zyz(0.9, 0.95, -0.1)).gamma
        d.command.publish(joint_state(NAMES, B))
        assert h.spin_until(lambda: np.max(np.abs(d.position() - A)) > 0.05, 5.0)
        assert d.set("deactivate") and d.state()[1] == "inactive"
        t_deactivated = time.time()  # the service answered: the transition is over (the drive's clock is this one)
        s1 = d.wait_status(lambda s: s.message.startswith("inactive"))
        last = max(d.js, key=stamp_s).position  # (by stamp: what was in flight at the transition may come late)
        assert np.max(np.abs(last - B)) > 0.05  # stopped short of B
        s2 = d.wait_status(lambda s: True)
        p1, p2 = (np.array([float(x) for x in status_values(s)["position"].split(",")]) for s in (s1, s2))
        assert np.array_equal(p1, p2)  # held exactly, a diagnostics period apart ...
        values = status_values(s1)
        assert np.array_equal(np.array([float(x) for x in values["command"].split(",")]), p1)  # ... set-point there
        assert "velocity" not in values and "effort" not in values  # a stopped drive reports no motion
        assert np.max(np.abs(p1 - last)) < 0.01  # where the last joint_states put it (a few ms of travel at most)
        assert max(stamp_s(m) for m in d.js) <= t_deactivated  # nothing published while inactive
        d.set_params(limits__max_velocity=[3.0] * 3)

        # reactivation resumes from the held position (not towards B); a new command is followed
        t_activate = time.time()
        assert d.set("activate")
        assert h.spin_until(lambda: sum(stamp_s(m) > t_activate for m in d.js) >= 50, 10.0)
        after = np.array([m.position for m in d.js if stamp_s(m) > t_activate])
        assert np.max(np.abs(after - p1)) < 2 * RESOLUTION
        C = inverse_kinematics(DESIGN, matrix_from_zyz(0.5, 0.7, 0.0)).gamma
        d.command.publish(joint_state(NAMES, C))
        assert h.spin_until(lambda: d.settled_on(C), 5.0), d.position()
        assert d.wait_status(following).level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)

        # cleanup is not a transition of active; deactivate + cleanup release the topics
        assert d.change(Transition.TRANSITION_CLEANUP) is False and d.state()[1] == "active"
        assert d.set("deactivate") and d.set("cleanup") and d.state()[1] == "unconfigured"
        assert h.spin_until(lambda: h.probe.count_publishers(f"/{ns}/joint_states") == 0
                            and d.command.get_subscription_count() == 0, 5.0)

        # a configure that cannot succeed leaves it unconfigured with the reason
        d.set_params(start_at_home=False, initial_position=[-0.5, 0.7, 0.7])
        assert d.set("configure") is False and d.state()[1] == "unconfigured"
        status = d.wait_status(lambda s: s.level == DiagnosticStatus.ERROR)
        assert "configure failed" in status.message and "gamma_1 = -0.5 rad" in status.message
        d.set_params(initial_position=[0.2, 0.7, 0.7])
        assert d.set("configure") and d.set("activate")
        assert h.spin_until(lambda: d.settled_on(np.array([0.2, 0.7, 0.7])), 5.0)
        assert d.wait_status(healthy)

        # shutdown -> finalized: nothing left but the state machine
        assert d.set("shutdown") and d.state() == (State.PRIMARY_STATE_FINALIZED, "finalized")
        assert d.available() == []
        assert d.wait_status(lambda s: s.message.startswith("finalized")).level == DiagnosticStatus.WARN

        # every change was announced on transition_event, in order (primary states only)
        assert h.spin_until(lambda: sum(e.goal_state.label == "finalized" for e in d.events) == 1, 5.0)
        primary = [e.goal_state.label for e in d.events
                   if e.goal_state.id in (State.PRIMARY_STATE_UNCONFIGURED, State.PRIMARY_STATE_INACTIVE,
                                          State.PRIMARY_STATE_ACTIVE, State.PRIMARY_STATE_FINALIZED)]
        assert primary == ["inactive", "active", "inactive", "active", "inactive", "unconfigured", "unconfigured",
                           "inactive", "active", "finalized"]
    finally:
        elapsed, control, err = d.stop(signal.SIGINT)
    assert d.proc.returncode == 0 and stops_promptly(elapsed, control) and "Traceback" not in err, (elapsed, control, err)


@pytest.mark.parametrize(("state", "sig"), [("unconfigured", signal.SIGTERM), ("inactive", signal.SIGINT),
                                            ("active", signal.SIGTERM)])
def test_signals_stop_the_drive_cleanly_in_every_state(h, state, sig):
    ns = f"lc_sig_{os.getpid()}_{state}"
    d = Drive(h, ns)
    try:
        for label in {"unconfigured": [], "inactive": ["configure"], "active": ["configure", "activate"]}[state]:
            assert d.set(label)
        assert d.state()[1] == state
        if state == "active":
            assert h.spin_until(lambda: len(d.js) >= 20, 10.0)
    finally:
        elapsed, control, err = d.stop(sig)
    assert d.proc.returncode == 0 and stops_promptly(elapsed, control) and "Traceback" not in err, (elapsed, control, err)


def test_autostart_comes_up_active(h):
    ns = f"lc_auto_{os.getpid()}"
    d = Drive(h, ns, "-p", "autostart:=true")
    try:
        assert d.state() == (State.PRIMARY_STATE_ACTIVE, "active")
        assert h.spin_until(lambda: len(d.js) >= 20, 10.0)
        assert np.max(np.abs(d.position() - HOME)) < 2 * RESOLUTION
    finally:
        elapsed, control, err = d.stop(signal.SIGTERM)
    assert d.proc.returncode == 0 and stops_promptly(elapsed, control), (elapsed, control, err)


def test_an_exception_in_a_transition_goes_through_error_processing_to_unconfigured(h):
    """A bug in a transition (injected: the mechanism cannot be built) must end in on_error, released, not in rclpy."""
    from sst_kinematics.nodes.motor_driver_node import MotorDriverNode

    drv = h.add(MotorDriverNode("motor_driver_node", namespace=f"lc_err_{os.getpid()}", context=h.context))
    events = h.collect(TransitionEvent, f"/lc_err_{os.getpid()}/motor_driver_node/transition_event", qos.RELIABLE)
    models = drv.models

    def broken():
        raise RuntimeError("bus not answering")

    class BrokenModels:  # the node's parameter group, whose mechanism cannot be built
        model = property(lambda self: broken())

    drv.models = BrokenModels()
    assert drv.trigger_configure() == TransitionCallbackReturn.ERROR
    assert drv.lifecycle_state == "unconfigured" and drv.model is None
    level, message, values = drv._diagnostic_state()
    assert level == DiagnosticStatus.ERROR and "error in configure: RuntimeError: bus not answering" in message
    drv.models = models
    assert drv.bring_up() and drv.failure is None and drv._diagnostic_state()[0] == DiagnosticStatus.OK
    # an error while active: the deactivation fails, on_error releases the topics and the model
    drv.model.hold = broken
    assert drv.trigger_deactivate() == TransitionCallbackReturn.ERROR
    assert drv.lifecycle_state == "unconfigured" and drv.model is None and drv._pub is None and drv._timer is None
    assert h.spin_until(lambda: [e.goal_state.label for e in events][-2:] == ["errorprocessing", "unconfigured"], 5.0)
    assert drv.bring_up()  # and it comes back


def test_lifecycle_services_on_the_bringups_events_executor_in_simulated_lock_step(h):
    """The in-process bringup (EventsExecutor, /clock in lock-step) with the drive left unconfigured: brought up
    over DDS, it steps on simulated time, stamps with it, and the clock settles on its joint_states."""
    from sst_bringup.bringup import Bringup

    ns = f"lc_sim_{os.getpid()}"
    with Bringup(sim_time=True, real_time_factor=0.0, activate=False, nodes=["motor_driver_node"], namespace=ns,
                 record=False) as b:
        d = LifecycleClient(h, ns)
        d.wait_ready()
        assert d.state()[1] == "unconfigured"
        t0 = b.now_s
        b.wait_sim(0.2)
        assert d.js == []
        assert d.set("configure") and d.set("activate") and d.state()[1] == "active"
        assert h.spin_until(lambda: len(d.js) >= 50, 20.0)
        stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in d.js])
        assert np.all(np.diff(stamps) > 0) and stamps[0] > t0 + 0.2 - 1e-9  # simulated time, after activation
        assert stamps[-1] <= b.now_s + 1e-9
        assert np.max(np.abs(np.array(d.js[-1].position) - HOME)) < 2 * RESOLUTION
        assert d.set("deactivate")
        t1 = b.now_s  # simulated time at the end of the transition
        b.wait_sim(0.3)  # the clock keeps running: a silent drive publishes nothing to wait for
        assert b.now_s >= t1 + 0.3
        h.spin_for(0.1)
        assert max(stamp_s(m) for m in d.js) <= t1 + 1e-9  # nothing stamped after the deactivation
        b.check()
