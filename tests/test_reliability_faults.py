"""Faults injected for real into a running loop with the recorder on.

ik_node, fk_node, stiffness_node and the recorder run in one in-process bringup; the motor driver runs
as its own process (``motor_driver_node``), so it can be SIGKILLed and restarted, and its fault
parameters are set through its parameter service as a user would (``ros2 param set``), and its lifecycle
driven through its services (``ros2 lifecycle``). Detection
times are bounded by the documented figures: fk_node's ``stale_timeout`` (0.5 s in isotropic.yaml)
plus one diagnostics period (1 s); the driver's faults within one diagnostics period.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Quaternion
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sst_bringup.bringup import Bringup
from sst_msgs_py.bag.reader import BagReader
from sst_msgs_py.bag.writer import PROGRESS_FILE
from sst_msgs_py.conversions import joint_state
from sst_msgs_py.testing.ros import start_node

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_from_zyz, quaternion_from_matrix
from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PARAMS = ROOT / "sst_bringup" / "config" / "isotropic.yaml"
NS = f"flt_{os.getpid()}"
DESIGN = SSTDesign.isotropic()
STALE_TIMEOUT = 0.5  # fk_node, isotropic.yaml
DIAG_PERIOD = 1.0
NAMES = list(topics.JOINT_NAMES)


def stamp_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def quat(R: np.ndarray) -> Quaternion:
    q = quaternion_from_matrix(R)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def start_driver() -> subprocess.Popen:
    return start_node("motor_driver_node", NS, PARAMS, "-p", "autostart:=true")  # no lifecycle manager here


class Rig:
    def __init__(self, b: Bringup, bag: Path) -> None:
        self.b, self.bag = b, bag
        self.probe = b.create_node("fault_probe")
        self.js: list[tuple[float, JointState]] = []
        self.diags: list[tuple[float, float, DiagnosticStatus]] = []  # (received, monotonic; stamp, wall s; status)
        self.status: list[DiagnosticStatus] = []
        self.cmds: list[JointState] = []
        p = self.probe
        p.create_subscription(JointState, "joint_states", lambda m: self.js.append((time.monotonic(), m)),
                              qos.RELIABLE)
        p.create_subscription(DiagnosticArray, "/diagnostics",
                              lambda m: self.diags.extend((time.monotonic(), stamp_s(m.header.stamp), s)
                                                          for s in m.status), qos.RELIABLE)
        # counted exactly against the bag: a deep queue, so a burst the loaded executor is slow to take is
        # not dropped from a depth-10 history (the watchdog test streams 50 commands at 100 Hz)
        p.create_subscription(DiagnosticStatus, "target_status", self.status.append, qos.RELIABLE_INPUT)
        p.create_subscription(JointState, "actuator_commands", self.cmds.append, qos.RELIABLE_INPUT)
        self.target = p.create_publisher(Quaternion, "target_orientation", qos.profile(topics.TARGET_ORIENTATION))
        self.command = p.create_publisher(JointState, "actuator_commands", qos.profile(topics.ACTUATOR_COMMANDS))
        self.params_client = p.create_client(SetParameters, f"/{NS}/motor_driver_node/set_parameters")
        self.state_client = p.create_client(GetState, f"/{NS}/motor_driver_node/get_state")
        self.change_client = p.create_client(ChangeState, f"/{NS}/motor_driver_node/change_state")
        self.driver = start_driver()

    def position(self) -> np.ndarray:
        return np.array(self.js[-1][1].position)

    def wait(self, predicate, timeout: float, what: str) -> None:
        assert self.driver.poll() is None, self.driver.communicate()
        self.b.wait_for(predicate, timeout, what)

    def settled_on(self, gamma: np.ndarray, tol: float = 1e-5) -> bool:
        return bool(self.js) and float(np.max(np.abs(self.position() - gamma))) < tol

    def last_status(self, node: str, since: float = 0.0) -> DiagnosticStatus | None:
        found = [s for t, _, s in self.diags if t >= since and s.name.startswith(f"{node}:")]
        return found[-1] if found else None

    def level_since(self, node: str, level: int, since: float, needle: str = "") -> float | None:
        """Wall time of the first status of ``node`` at ``level`` (with ``needle``) after ``since``."""
        for t, _, s in self.diags:
            if t >= since and s.name.startswith(f"{node}:") and s.level == level and needle in s.message:
                return t
        return None

    def stamped_since(self, node: str, since_wall: float) -> list[tuple[float, DiagnosticStatus, dict[str, str]]]:
        """``(stamp, status, values)`` of ``node``'s diagnostics stamped (by the node's clock, this machine's wall
        clock) at or after ``since_wall``, in the order published."""
        return [(stamp, s, {kv.key: kv.value for kv in s.values}) for _, stamp, s in self.diags
                if stamp >= since_wall and s.name.startswith(f"{node}:")]

    def set_driver(self, **values) -> None:
        assert self.params_client.wait_for_service(timeout_sec=10.0)
        req = SetParameters.Request(parameters=[Parameter(k.replace("__", "."), value=v).to_parameter_msg()
                                                for k, v in values.items()])
        future = self.params_client.call_async(req)
        self.wait(future.done, 10.0, "the driver's parameter service")
        results = future.result().results
        assert all(r.successful for r in results), [r.reason for r in results]

    def _call(self, client, request):
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        self.wait(future.done, 10.0, client.srv_name)
        return future.result()

    def state(self) -> str:
        """``ros2 lifecycle get``: the driver's lifecycle state label."""
        return self._call(self.state_client, GetState.Request()).current_state.label

    def transition(self, label: str) -> bool:
        """``ros2 lifecycle set``: a transition by label."""
        return self._call(self.change_client, ChangeState.Request(transition=Transition(label=label))).success

    def go(self, R: np.ndarray, timeout: float = 5.0) -> np.ndarray:
        gamma = inverse_kinematics(DESIGN, R).gamma
        self.target.publish(quat(R))
        self.wait(lambda: self.settled_on(gamma), timeout, "the loop to settle on the target")
        return gamma


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    bag = tmp_path_factory.mktemp("faults") / "bag"
    with Bringup(record=True, bag_dir=bag, namespace=NS, without=("motor_driver_node", "viz_node")) as b:
        r = Rig(b, bag)
        try:
            r.wait(lambda: len(r.js) > 20, 20.0, "joint_states from the driver process")
            yield r
        finally:
            if r.driver.poll() is None:
                r.driver.send_signal(signal.SIGTERM)
                r.driver.communicate(timeout=10)


@pytest.mark.parametrize(("fault", "reason", "axis"), [("fault__stall", "stall", 1),
                                                       ("fault__encoder_dropout", "encoder_lost", 2)])
def test_a_drive_fault_stops_the_drive_with_its_reason_and_only_lifecycle_transitions_bring_it_back(
        rig, record_property, fault, reason, axis):
    A = rig.go(matrix_from_zyz(0.6, 0.7, 0.05))
    n_cmds = len(rig.cmds)
    mask = [False] * 3
    mask[axis] = True
    needle = f"{reason}: gamma_{axis + 1}"
    t_fault, t_fault_wall = time.monotonic(), time.time()
    rig.set_driver(**{fault: mask})
    t_applied_wall = time.time()  # the parameter service has answered: the fault is in effect
    rig.wait(lambda: rig.level_since("motor_driver_node", DiagnosticStatus.ERROR, t_fault, needle),
             DIAG_PERIOD + 5.0, f"ERROR {needle} in the driver's diagnostics")
    record_property("detected_s", round(rig.level_since("motor_driver_node", DiagnosticStatus.ERROR, t_fault, needle)
                                        - t_fault, 3))
    # reported in the first diagnostics after the fault took effect, by the driver's own stamps (a loaded host
    # delays both alike): one published in the same executor pass as the faulting cycle, before it, may still
    # say "following"; the next one says why it stopped
    after = rig.stamped_since("motor_driver_node", t_fault_wall)
    first = next(i for i, (_, s, _) in enumerate(after) if s.level == DiagnosticStatus.ERROR and needle in s.message)
    late = [s.message for stamp, s, _ in after[:first] if stamp >= t_applied_wall]
    assert len(late) <= 1, late
    assert rig.state() == "unconfigured"  # through ErrorProcessing: the bus closed
    t_down = time.time()  # (the drive stamps joint_states with this machine's clock)
    assert rig.last_status("motor_driver_node").message.startswith(f"unconfigured: fault in cycle: {needle}")
    rig.wait(lambda: rig.level_since("fk_node", DiagnosticStatus.STALE, t_fault), STALE_TIMEOUT + DIAG_PERIOD + 1.0,
             "fk_node STALE")
    # ik_node keeps running: a target during the outage is accepted and commanded; the drive moves on nothing
    R_c = matrix_from_zyz(0.5, 0.9, 0.1)
    n_status = len(rig.status)
    rig.target.publish(quat(R_c))
    rig.wait(lambda: len(rig.status) > n_status, 3.0, "target_status during the outage")
    assert rig.status[-1].message == "accepted" and len(rig.cmds) == n_cmds + 1
    time.sleep(0.5)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in rig.js]
    assert max(stamps) <= t_down  # nothing published after the fault (by stamp, not by count)
    assert np.max(np.abs(rig.position() - A)) < 1e-5  # the last position published: still at A
    # clearing the fault is not a recovery: it stays down until configure + activate
    rig.set_driver(**{fault: [False, False, False]})
    time.sleep(0.3)
    assert rig.state() == "unconfigured"
    t_up = time.monotonic()
    assert rig.transition("configure") and rig.transition("activate")
    # the reconfigured drive starts at home and holds there, or takes ik_node's current set-point (R_c's): ik_node
    # re-sends it to the new subscription, refused as rejected.inactive if it comes before the activation, and
    # followed if a loaded host delays it past it; nothing older is replayed. A target sent now is followed
    home = inverse_kinematics(DESIGN, matrix_from_zyz(*DESIGN.home_orientation_zyz)).gamma
    current = inverse_kinematics(DESIGN, R_c).gamma
    rig.wait(lambda: rig.js[-1][0] > t_up and (rig.settled_on(home) or rig.settled_on(current)), 10.0,
             "the drive back, at home or at the current set-point")
    rig.go(R_c, timeout=10.0)
    assert np.all(np.isfinite([m.position for _, m in rig.js]))
    rig.wait(lambda: rig.level_since("motor_driver_node", DiagnosticStatus.OK, t_up), DIAG_PERIOD + 1.5,
             "driver OK after the transitions")
    rig.wait(lambda: rig.level_since("fk_node", DiagnosticStatus.OK, t_up), DIAG_PERIOD + 1.5, "fk_node OK")


def test_watchdog_holds_and_reports_when_commands_stop(rig, record_property):
    rig.set_driver(command_timeout=0.3)
    try:
        start = rig.position()
        goal = start + np.array([0.05, -0.05, 0.05])
        path = [start + (goal - start) * k / 100 for k in range(1, 101)]  # a streamed set-point, 100 Hz
        for g in path[:50]:
            rig.command.publish(joint_state(NAMES, g))
            time.sleep(0.01)
        t_stop, t_stop_wall = time.monotonic(), time.time()  # the stream stops half way
        rig.wait(lambda: rig.level_since("motor_driver_node", DiagnosticStatus.WARN, t_stop, "stale command"),
                 0.3 + DIAG_PERIOD + 5.0, "the watchdog's WARN")
        record_property("detected_s", round(rig.level_since("motor_driver_node", DiagnosticStatus.WARN, t_stop,
                                                            "stale command") - t_stop, 3))
        # by the driver's own account (command_age_s, its clock): never stale while the last command is younger
        # than command_timeout, and stale from the first diagnostics after a cycle has seen it older (one
        # published in the pass before that cycle may not say so yet)
        after = rig.stamped_since("motor_driver_node", t_stop_wall)
        ages = [(float(v["command_age_s"]), "stale command" in s.message) for _, s, v in after]
        assert not any(stale for age, stale in ages if age <= 0.3), ages
        old_enough = [stale for age, stale in ages if age > 0.3]
        assert True in old_enough[:2], ages
        held = rig.position()
        time.sleep(0.3)
        assert np.max(np.abs(rig.position() - held)) < 1e-5  # holds where it stopped ...
        assert np.max(np.abs(held - path[-1])) > 0.01  # ... short of the stream's end: no extrapolation
        values = {kv.key: kv.value for kv in rig.last_status("motor_driver_node").values}
        assert int(values["watchdog_trips"]) >= 1
    finally:
        rig.set_driver(command_timeout=0.0)
    # a new target resumes the loop
    rig.go(matrix_from_zyz(0.7, 0.8, 0.0))


def test_sigkilled_driver_is_reported_stale_and_a_restart_resumes_with_the_recorder_running(rig, record_property):
    A = rig.go(matrix_from_zyz(0.8, 0.7, 0.05))
    rig.driver.kill()  # SIGKILL: no clean-up at all
    rig.driver.communicate(timeout=10)
    t_kill, t_kill_wall = time.monotonic(), time.time()
    heard_before_kill = {(m.header.stamp.sec, m.header.stamp.nanosec) for t, m in rig.js if t < t_kill}
    last_js = max(stamp_s(m.header.stamp) for _, m in rig.js)
    rig.b.wait_for(lambda: rig.level_since("fk_node", DiagnosticStatus.STALE, t_kill),
                   STALE_TIMEOUT + DIAG_PERIOD + 5.0, "fk_node STALE after the driver died")
    detected = rig.level_since("fk_node", DiagnosticStatus.STALE, t_kill) - t_kill
    record_property("detected_s", round(detected, 3))
    # fk_node's own account, each diagnostics after the kill: STALE exactly when its joint_states are older than
    # stale_timeout, and that age counted from a receipt no earlier than the last joint state the driver sent
    for stamp, s, v in rig.stamped_since("fk_node", t_kill_wall):
        age = float(v["joint_states_age_s"])
        assert (s.level == DiagnosticStatus.STALE) == (age > STALE_TIMEOUT), (s.message, age)
        assert age <= stamp - last_js + 1e-6, (age, stamp - last_js)
    # ik_node keeps running: a target sent while the drive is down is accepted and commanded
    R_b = matrix_from_zyz(0.6, 0.9, 0.0)
    B = inverse_kinematics(DESIGN, R_b).gamma
    n_status, n_cmds = len(rig.status), len(rig.cmds)
    rig.target.publish(quat(R_b))
    rig.b.wait_for(lambda: len(rig.cmds) > n_cmds and len(rig.status) > n_status, 3.0, "ik_node's answer")
    assert rig.status[-1].message == "accepted"
    assert np.max(np.abs(np.array(rig.cmds[-1].position) - B)) < 1e-12
    time.sleep(0.5)
    t_restart, t_restart_wall = time.monotonic(), time.time()
    rig.driver = start_driver()  # nothing else is restarted
    # (and the probe to have heard it for a while: under load it may match the new publisher late, and the
    # bag check below compares against what the probe heard since the restart)
    rig.wait(lambda: rig.settled_on(B) and sum(1 for t, _ in rig.js if t >= t_restart) > 60, 20.0,
             "the restarted drive to take the current set-point")
    record_property("resumed_s", round(time.monotonic() - t_restart, 3))
    t_ok = time.monotonic()
    rig.wait(lambda: rig.level_since("fk_node", DiagnosticStatus.OK, t_restart), DIAG_PERIOD + 5.0, "fk_node OK")
    rig.b.stop()
    # the recorder kept recording through the outage: every joint state the probe heard up to the kill, none
    # while the drive was down, all it heard after the restart (matched by stamp: one process holds both
    # subscriptions, so what the probe took the recorder took too; those heard in the last executor passes
    # before the stop are left out), and every target, status and command
    reader = BagReader(rig.bag)
    recorded = [(t, m.header.stamp) for _, t, m in reader.decoded_messages([f"/{NS}/joint_states"])]
    in_bag = {(stamp.sec, stamp.nanosec) for _, stamp in recorded}
    assert heard_before_kill and heard_before_kill <= in_bag  # recorded up to the kill ...
    stamps = np.array([t for t, _ in recorded]) * 1e-9
    k = int(np.searchsorted(stamps, t_kill_wall))  # the first joint state logged after the kill
    assert stamps[k] >= t_restart_wall  # ... nothing while the drive was down ...
    # ... and, from the first one the recorder took after the restart (its subscription matches the new drive on
    # its own schedule, maybe later than the probe's) to the last it took before the stop (its deep queue can
    # hold a backlog a loaded host had not worked off when the bringup stopped: the probe's depth-10 queue keeps
    # only the newest), everything the probe heard: no gap
    after = [(s.sec, s.nanosec) for t, s in recorded if t * 1e-9 >= t_restart_wall]
    first, last = min(after), max(after)
    heard_after = {(m.header.stamp.sec, m.header.stamp.nanosec) for t, m in rig.js if t_restart <= t < t_ok}
    heard_after = {s for s in heard_after if first <= s <= last}
    assert len(stamps) - k > 50 and len(heard_after) > 30 and heard_after <= in_bag
    assert reader.topics[f"/{NS}/target_status"].message_count == len(rig.status)
    assert reader.topics[f"/{NS}/actuator_commands"].message_count == len(rig.cmds)
    assert not np.allclose(A, B) and math.isfinite(detected)


def test_sigkilled_bringup_recording_the_loop_is_recovered_by_reindex(tmp_path, record_property):
    """The whole loop with its recorder in one sst_bringup process, SIGKILLed while targets stream at 200 Hz."""
    import rclpy

    bag = tmp_path / "killed"
    ns = f"kill_rec_{os.getpid()}"
    proc = subprocess.Popen([str(BIN / "sst_bringup"), "--bag-dir", str(bag), "--namespace", ns,
                             "--without", "viz_node"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ.copy())
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("kill_rec_probe", namespace=ns, context=context)
    try:
        pub = node.create_publisher(Quaternion, "target_orientation", qos.profile(topics.TARGET_ORIENTATION))
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 3:  # ik_node, fk_node, the recorder
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        time.sleep(1.0)
        rate, sent = 200.0, 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 2.5:
            while time.perf_counter() < t0 + sent / rate:
                time.sleep(0.0005)
            pub.publish(quat(matrix_from_zyz(0.7 + 0.001 * (sent % 100), 0.8, 0.05)))
            sent += 1
        proc.kill()  # SIGKILL mid-stream: no summary, no metadata.yaml
        proc.communicate(timeout=10)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert not (bag / "metadata.yaml").exists()
    note = json.loads((bag / PROGRESS_FILE).read_text())  # (reindex removes it once it has reported from it)
    info = subprocess.run([str(BIN / "sst_bag"), "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert info.returncode != 0 and "sst_bag reindex" in info.stderr and "Traceback" not in info.stderr
    fix = subprocess.run([str(BIN / "sst_bag"), "reindex", str(bag)], capture_output=True, text=True, timeout=60)
    assert fix.returncode == 0, fix.stderr
    recovered = BagReader(bag).topics[f"/{ns}/target_orientation"].message_count
    chunk = 1.0  # the recorder's default chunk_duration
    assert sent - rate * (chunk + 0.1 + 0.4) <= recovered <= sent, (recovered, sent)
    true_loss = sent - recovered
    assert "lost " in fix.stdout
    # per topic "<topic>: <recovered> of <received by the last progress note> received" (the "of" part only when
    # the note counted at least what was recovered): the reported loss of the targets is a lower bound of the real one
    line = next(x for x in fix.stdout.splitlines() if x.strip().startswith(f"/{ns}/target_orientation:"))
    noted = note["received"][f"/{ns}/target_orientation"]
    if " of " in line:  # the note counted at least what is on disk: the loss it reports is a lower bound
        assert int(line.split(" of ")[1].split()[0]) == noted
        reported = noted - recovered
        assert 0 <= reported <= true_loss, (reported, true_loss, line)
    else:  # a chunk was flushed after the last note (the kill came between a flush and its note): it counted fewer
        assert noted < recovered, (noted, recovered, line)
        reported = 0
    record_property("targets_lost", true_loss)
    record_property("targets_sent", sent)
    record_property("loss_reported", reported)
    info = subprocess.run([str(BIN / "sst_bag"), "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
