"""motor_driver_node with ``drive:=dynamixel`` over real DDS, against emulated servos on a pty.

The drive is its own process (its console script) driven through the standard lifecycle services (the
client of test_ros_driver_lifecycle, what ``ros2 lifecycle set`` does); the servos are a
:class:`DynamixelEmulator` in this process, so the test reads their control tables: a target must reach
them as the pulses computed here by hand and come back as joint_states; a fault mid-run (a hardware error,
the adapter unplugged) must end in ErrorProcessing with the reason; the watchdog must stop a move.
"""

from __future__ import annotations

import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest
from lifecycle_msgs.msg import State
from sst_kinematics.drive.dynamixel import control_table as ct
from sst_kinematics.drive.dynamixel.emulator import DynamixelEmulator
from sst_msgs_py.conversions import joint_state
from sst_msgs_py.testing.ros import RosHarness, status_values

from sst_msgs_py import topics

pytestmark = pytest.mark.ros


def _lifecycle_client_module():
    """test_ros_driver_lifecycle's ``Drive`` (the node process + its lifecycle client), loaded by path: the
    suite imports test files by importlib (they are not importable by name)."""
    path = Path(__file__).with_name("test_ros_driver_lifecycle.py")
    spec = importlib.util.spec_from_file_location("_sst_driver_lifecycle_client", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


Drive = _lifecycle_client_module().Drive

NAMES = list(topics.JOINT_NAMES)
START = (2048 + 300, 2048 + 500, 2048 + 700)
"""Start pulses: joint angles 300, 500, 700 x 2 pi / 4096 rad with the default zero 2048."""
PULSE = 2 * math.pi / 4096


@pytest.fixture
def h():
    with RosHarness() as harness:
        yield harness


@pytest.fixture
def emu():
    e = DynamixelEmulator.of([1, 2, 3], positions=START, limits=(2048, 3072)).start()
    yield e
    e.stop()


def drive(h, emu, *params: str, **live) -> Drive:
    """The node on the emulator's port; ``params`` as ``-p`` (the dynamixel.* the params file does not name),
    ``live`` set over the parameter service (the params file's motor_driver_node entries win over ``-p``)."""
    args = ["-p", f"dynamixel.port:={emu.port}", "-p", "dynamixel.latency_timer_ms:=40.0"]
    for p in params:
        args += ["-p", p]
    d = Drive(h, f"dxl_{os.getpid()}_{id(emu) % 10000}", *args)
    d.set_params(drive="dynamixel", rate_hz=100.0, **live)  # (unconfigured: drive may change)
    return d


def goals(emu) -> list[int]:
    return [emu.motor(i).get(ct.GOAL_POSITION) for i in (1, 2, 3)]


def torques(emu) -> list[int]:
    return [emu.motor(i).get(ct.TORQUE_ENABLE) for i in (1, 2, 3)]


def test_lifecycle_moves_the_servos_and_reads_them_back(h, emu):
    d = drive(h, emu, limits__max_velocity=[2.0] * 3)
    try:
        assert d.set("configure") and d.state() == (State.PRIMARY_STATE_INACTIVE, "inactive")
        assert torques(emu) == [0, 0, 0]
        assert d.set("activate") and d.state()[1] == "active"
        assert torques(emu) == [1, 1, 1] and goals(emu) == list(START)  # nothing jumps
        assert h.spin_until(lambda: len(d.js) > 5, 10.0)
        assert d.position() == pytest.approx([300 * PULSE, 500 * PULSE, 700 * PULSE], abs=1e-9)
        target = np.array([0.9, 0.35, 1.2])
        assert h.wait_for_subscribers(d.command, timeout=10.0)
        d.command.publish(joint_state(NAMES, target))
        # 0.9 rad = 586.6 pulses -> 2635; 0.35 rad = 228.2 -> 2276; 1.2 rad = 782.3 -> 2830
        assert h.spin_until(lambda: goals(emu) == [2635, 2276, 2830], 10.0), goals(emu)
        assert h.spin_until(lambda: d.settled_on(target, tol=PULSE), 15.0), d.position()
        status = d.wait_status(lambda s: "drive.cycles" in status_values(s))
        # a late reply on a busy host is one counted, tolerated cycle (a fault takes max_failed_cycles in a row:
        # test_dynamixel_backend); here the drive stayed active and counted what it missed
        assert d.state()[1] == "active" and "drive.timeouts" in status_values(status)
        assert d.set("deactivate") and d.state()[1] == "inactive"
        assert torques(emu) == [1, 1, 1]  # torque_on_deactivate hold
        assert d.set("cleanup") and d.state()[1] == "unconfigured"
        n = len(d.js)
        h.spin_for(0.3)
        assert len(d.js) <= n + 1
    finally:
        d.stop()


@pytest.mark.parametrize("fault", ["hardware_error", "port_lost"])
def test_a_fault_mid_run_ends_in_error_processing_with_the_reason(h, emu, fault):
    d = drive(h, emu, limits__max_velocity=[0.3] * 3)
    try:
        assert d.set("configure") and d.set("activate")
        assert h.wait_for_subscribers(d.command, timeout=10.0)
        d.command.publish(joint_state(NAMES, [1.4, 1.4, 1.4]))
        assert h.spin_until(lambda: emu.motor(2).get(ct.PRESENT_POSITION) > START[1] + 10, 10.0)
        if fault == "hardware_error":
            emu.set_hardware_error(2, 0x04)
        else:
            emu.close_port()
        assert h.spin_until(lambda: [e.goal_state.label for e in d.events][-3:]
                            == ["deactivating", "errorprocessing", "unconfigured"], 10.0), \
            [e.goal_state.label for e in d.events]
        status = d.wait_status(lambda s: s.message.startswith("unconfigured: fault"), 5.0)
        assert f"fault in cycle: {fault}: " in status.message, status.message
        if fault == "hardware_error":
            assert "gamma_2 (id 2) reports overheating" in status.message
            # the others were held where they were, short of the target
            assert all(g < 2048 + 900 for g in goals(emu))
        assert d.state()[1] == "unconfigured"
    finally:
        d.stop()


def test_the_watchdog_stops_the_servos_mid_move(h, emu):
    """0.2 rad/s toward a target 0.45 rad away (2.25 s) with a 0.3 s watchdog: the goal becomes the position at the
    trip and the servos rest there, far short of the target."""
    d = drive(h, emu, limits__max_velocity=[0.2] * 3, command_timeout=0.3)
    try:
        assert d.set("configure") and d.set("activate")
        assert h.wait_for_subscribers(d.command, timeout=10.0)
        start = np.array([300 * PULSE, 500 * PULSE, 700 * PULSE])
        target = start + 0.45  # (gamma_3 ends at 1.52 rad, inside its stroke)
        d.command.publish(joint_state(NAMES, target))
        far = [round(2048 + q / PULSE) for q in target]
        assert h.spin_until(lambda: goals(emu) == far, 5.0)
        assert h.spin_until(lambda: goals(emu) != far, 5.0)  # the watchdog's hold
        held = goals(emu)
        h.spin_for(1.0)
        assert goals(emu) == held
        rest = [emu.motor(i).get(ct.PRESENT_POSITION) for i in (1, 2, 3)]
        assert all(abs(r - g) <= 15 for r, g in zip(rest, held)), (rest, held)
        travelled = np.array(held) - np.array(START)
        assert np.all(travelled > 0) and np.all(travelled < 0.5 * 0.45 / PULSE), travelled
        assert "stale command" in d.wait_status(lambda s: "stale" in s.message).message
    finally:
        d.stop()


def test_a_bad_bus_fails_configure_with_its_reason_and_the_node_lives_on(h, emu):
    """No servo answers at the parameters' ids: configure fails (unconfigured, the reason on /diagnostics);
    with the right ids the same node configures."""
    d = drive(h, emu, "dynamixel.ids:=[4,5,6]")
    try:
        assert d.set("configure") is False and d.state()[1] == "unconfigured"
        status = d.wait_status(lambda s: "configure failed" in s.message, 10.0)
        assert "no_response: no reply from gamma_1 (id 4), gamma_2 (id 5), gamma_3 (id 6)" in status.message
        assert torques(emu) == [0, 0, 0] and goals(emu) == [0, 0, 0]  # nothing was written, nothing moves
        d.set_params(dynamixel__ids=[1, 2, 3])
        assert d.set("configure") and d.state()[1] == "inactive"
    finally:
        d.stop()
