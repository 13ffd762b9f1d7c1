"""The dynamixel backend over ROBOTIS' SDK against emulated servos on a pty: every bad input of issue 22
gives its reason and moves nothing; goals reach the servos as the pulses computed here by hand and come
back as positions; each fault is injected and ends in a DriveFault (never a traceback or a hang)."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from sst_kinematics.drive.axes import DriveAxes
from sst_kinematics.drive.backends import BACKENDS
from sst_kinematics.drive.dynamixel import control_table as ct
from sst_kinematics.drive.dynamixel.config import defaults
from sst_kinematics.drive.dynamixel.device import EmulatedMotor
from sst_kinematics.drive.dynamixel.emulator import DynamixelEmulator
from sst_kinematics.drive.interface import AxisStatus, DriveFault

STROKES = DriveAxes(np.zeros(3), np.full(3, math.pi / 2), np.zeros(3, bool))
"""The isotropic SST's strokes [0, pi/2] rad."""
INSIDE = (2048 + 200, 2048 + 400, 2048 + 600)
"""Start pulses inside the strokes with the default zero 2048."""


def values(emu: DynamixelEmulator | None = None, **overrides) -> dict:
    v = defaults()
    v["dynamixel.port"] = emu.port if emu else "/dev/sst_no_such_port"
    v["dynamixel.latency_timer_ms"] = 40.0  # replies may be slow on a loaded host: time out after 82 ms
    v["torque_on_deactivate"] = "hold"
    v.update({f"dynamixel.{k}" if k != "torque_on_deactivate" else k: x for k, x in overrides.items()})
    return v


def make(v: dict):
    return BACKENDS["dynamixel"].make(v, ("gamma_1", "gamma_2", "gamma_3"))


def fault_of(call) -> DriveFault:
    with pytest.raises(DriveFault) as info:
        call()
    return info.value


@pytest.fixture
def emu():
    e = DynamixelEmulator.of([1, 2, 3], positions=INSIDE, limits=(2048, 3072)).start()
    yield e
    e.stop()


@pytest.fixture
def drive(emu):
    b = make(values(emu))
    b.configure(STROKES)
    yield b
    b.cleanup()


def goals_of(emu):
    return [emu.motor(i).get(ct.GOAL_POSITION) for i in (1, 2, 3)]


def wait_until(cond, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition never held"
        time.sleep(0.01)


# ---------------------------------------------------------------------------------------- bad input
def test_port_missing():
    f = fault_of(lambda: make(values()).configure(STROKES))
    assert f.reason == "port_missing" and "/dev/sst_no_such_port" in f.detail


def test_port_without_permission(emu):
    """As root the permission check is real only for another user: the check runs as nobody."""
    if os.geteuid() != 0:
        os.chmod(emu.port, 0)
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
        assert f.reason == "port_permission"
        return
    os.chmod(emu.port, 0o600)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child drops to nobody and configures; nothing it does reaches pytest
        try:
            os.setgid(65534)
            os.setuid(65534)
            make(values(emu)).configure(STROKES)
            text = "configured"
        except DriveFault as exc:
            text = exc.text
        except BaseException as exc:
            text = f"unexpected {exc!r}"
        os.write(write_end, text.encode())
        os._exit(0)
    os.close(write_end)
    os.waitpid(pid, 0)
    text = os.read(read_end, 4096).decode()
    os.close(read_end)
    assert text.startswith("port_permission: no permission to open"), text
    assert "dialout" in text


def test_no_servo_answering():
    with DynamixelEmulator.of([7, 8, 9]) as emu:
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "no_response"
    assert "gamma_1 (id 1), gamma_2 (id 2), gamma_3 (id 3)" in f.detail and "1000000" in f.detail


def test_lost_replies_at_configure_are_tried_again_and_a_silent_servo_is_not():
    """Each configure instruction is sent up to bus.TRIES (3) times while its reply is lost: two lost replies
    of one servo (the ping's, then a read's) cost two repeats; three in a row are a servo that is not there."""
    with DynamixelEmulator.of([1, 2, 3], positions=INSIDE, limits=(2048, 3072)) as emu:
        emu.drop_replies(2, 2)
        b = make(values(emu))
        b.configure(STROKES)
        assert emu.motor(2).get(ct.TORQUE_ENABLE) == 0  # configured (torque comes at activate)
        b.cleanup()
        emu.drop_replies(2, 3)
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "no_response" and f.axis == 1 and "gamma_2 (id 2)" in f.detail


def test_one_servo_missing_is_named():
    with DynamixelEmulator.of([1, 3], positions=INSIDE[:2]) as emu:
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "no_response" and f.axis == 1 and "gamma_2 (id 2)" in f.detail


def test_wrong_model():
    xl430 = ct.Model("XL430-W250", 1060, 1.0)
    motors = [EmulatedMotor(1, ct.MODELS_BY_NAME["XM430-W350"], INSIDE[0]), EmulatedMotor(2, xl430, INSIDE[1]),
              EmulatedMotor(3, ct.MODELS_BY_NAME["XM430-W350"], INSIDE[2])]
    with DynamixelEmulator(motors) as emu:
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "wrong_model" and f.axis == 1 and "XL430-W250" in f.detail


def test_duplicate_ids_in_the_parameters_make_no_backend():
    assert "distinct" in BACKENDS["dynamixel"].check(values(ids=[1, 1, 3]))
    with pytest.raises(ValueError, match="distinct"):
        make(values(ids=[1, 1, 3]))


def test_two_servos_sharing_an_id_on_the_bus():
    model = ct.MODELS_BY_NAME["XM430-W350"]
    motors = [EmulatedMotor(1, model, INSIDE[0]), EmulatedMotor(2, model, 2300.0), EmulatedMotor(2, model, 2900.0),
              EmulatedMotor(3, model, INSIDE[2])]
    with DynamixelEmulator(motors) as emu:
        f = fault_of(lambda: make(values(emu, write_position_limits=True)).configure(STROKES))
    assert f.reason == "duplicate_id" and f.axis == 1 and "id 2" in f.detail


def test_baud_mismatch_names_the_rate_the_servos_use():
    with DynamixelEmulator.of([1, 2, 3], baud_rate=57600, positions=INSIDE) as emu:
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "baud_mismatch" and "57600" in f.detail and "dynamixel.baud_rate 1000000" in f.detail


def test_firmware_limits_wider_than_the_strokes_are_refused_or_written():
    with DynamixelEmulator.of([1, 2, 3], positions=INSIDE) as emu:  # factory limits 0..4095
        f = fault_of(lambda: make(values(emu)).configure(STROKES))
        assert f.reason == "position_limits" and "[0, 4095]" in f.detail and "[2048, 3072]" in f.detail
        assert [emu.motor(i).get(ct.MAX_POSITION_LIMIT) for i in (1, 2, 3)] == [4095] * 3
        # direction -1, zero 3000: the stroke [0, pi/2] rad is pulses [3000 - 1024, 3000]
        b = make(values(emu, write_position_limits=True, direction=[1, -1, 1], zero=[2048.0, 3000.0, 2048.0]))
        b.configure(STROKES)
        assert [(emu.motor(i).get(ct.MIN_POSITION_LIMIT), emu.motor(i).get(ct.MAX_POSITION_LIMIT)) for i in (1, 2, 3)
                ] == [(2048, 3072), (1976, 3000), (2048, 3072)]
        b.cleanup()


@pytest.mark.parametrize(("limits", "refused"), [((2047, 3072), True), ((2048, 3073), True), ((2048, 3072), False),
                                                 ((2049, 3071), False)])
def test_one_pulse_of_firmware_limit_beyond_the_stroke_is_refused(limits, refused):
    with DynamixelEmulator.of([1, 2, 3], positions=INSIDE, limits=limits) as emu:
        b = make(values(emu))
        if refused:
            assert fault_of(lambda: b.configure(STROKES)).reason == "position_limits"
        else:
            b.configure(STROKES)
        b.cleanup()


def test_goal_outside_the_strokes_is_refused_and_nothing_is_sent(drive, emu):
    drive.activate(0.0)
    before = goals_of(emu)
    f = fault_of(lambda: drive.write([0.3, 1.7, 0.3]))
    assert f.reason == "goal_outside_strokes" and f.axis == 1 and "gamma_2 = 1.7 rad" in f.detail
    time.sleep(0.05)
    assert goals_of(emu) == before


def test_a_servo_outside_its_stroke_is_not_activated(emu):
    emu.motor(3).position = 2000.0  # below the stroke start 2048 (joint angle < 0)
    emu.motor(3).update(time.monotonic())
    b = make(values(emu))
    b.configure(STROKES)
    f = fault_of(lambda: b.activate(0.0))
    assert f.reason == "goal_outside_strokes" and "gamma_3" in f.detail
    assert [emu.motor(i).get(ct.TORQUE_ENABLE) for i in (1, 2, 3)] == [0, 0, 0]
    b.cleanup()


def test_hardware_error_at_configure(emu):
    emu.set_hardware_error(2, 0x24)
    f = fault_of(lambda: make(values(emu)).configure(STROKES))
    assert f.reason == "hardware_error" and f.axis == 1
    assert "overheating, overload" in f.detail and "0x24" in f.detail


def test_a_continuous_joint_needs_extended_position_mode(emu):
    axes = DriveAxes(np.full(3, -1e6), np.full(3, 1e6), np.ones(3, bool), names=("theta_1", "theta_2", "theta_3"))
    b = make(values(emu))
    f = fault_of(lambda: b.configure(axes))
    assert f.reason == "mode_refused" and "extended_position" in f.detail


def test_eeprom_changes_are_refused_while_a_torque_is_on(emu):
    emu.set_register(1, ct.TORQUE_ENABLE, 1)
    f = fault_of(lambda: make(values(emu, operating_mode="extended_position")).configure(STROKES))
    assert f.reason == "mode_refused" and "torque is on" in f.detail
    assert emu.motor(1).get(ct.OPERATING_MODE) == 3


# ---------------------------------------------------------------------------------------- running
def test_activation_starts_where_the_servos_are(drive, emu):
    reading = drive.activate(0.0)
    assert goals_of(emu) == list(INSIDE)
    assert [emu.motor(i).get(ct.TORQUE_ENABLE) for i in (1, 2, 3)] == [1, 1, 1]
    assert reading.position == pytest.approx([200 * 2 * math.pi / 4096, 400 * 2 * math.pi / 4096,
                                              600 * 2 * math.pi / 4096], abs=1e-12)


def test_goals_reach_the_servos_as_pulses_and_come_back_as_positions(emu):
    """Extended position mode, gear ratio 2, directions (+1, -1, +1), zeros (1000, 5000, -300)."""
    emu.motor(1).position, emu.motor(2).position, emu.motor(3).position = 1500.0, 4000.0, 500.0
    v = values(emu, operating_mode="extended_position", gear_ratio=[2.0, 2.0, 2.0], direction=[1, -1, 1],
               zero=[1000.0, 5000.0, -300.0])
    v.update({"limits.max_velocity": [2.0, 1.0, 0.5], "limits.max_acceleration": [20.0, 10.0, 5.0]})
    b = make(v)
    b.configure(STROKES)
    assert [emu.motor(i).get(ct.OPERATING_MODE) for i in (1, 2, 3)] == [4, 4, 4]
    b.activate(0.0)
    # the profiles are the per-actuator limits.*, rounded down (never above the limit): 2 rad/s at the joint =
    # 4 rad/s at the servo = 38.197 rev/min = 166.8 units of 0.229 rev/min -> 166; 1 -> 83.4 -> 83; 0.5 -> 41.7
    # -> 41. 20 rad/s^2 -> 40 rad/s^2 = 22918.3 rev/min^2 = 106.8 units of 214.577 rev/min^2 -> 106; 10 -> 53.4
    # -> 53; 5 -> 26.7 -> 26
    assert [emu.motor(i).get(ct.PROFILE_VELOCITY) for i in (1, 2, 3)] == [166, 83, 41]
    assert [emu.motor(i).get(ct.PROFILE_ACCELERATION) for i in (1, 2, 3)] == [106, 53, 26]
    goal = [0.3, 0.5, 1.2]
    b.write(goal)
    per_rad = 4096 * 2 / (2 * math.pi)  # pulses per joint rad at gear ratio 2
    expected = [round(1000 + 0.3 * per_rad), round(5000 - 0.5 * per_rad), round(-300 + 1.2 * per_rad)]
    assert expected == [1391, 4348, 1265]
    wait_until(lambda: goals_of(emu) == expected)
    wait_until(lambda: all(not s.moving for s in b.read(0.0).status) and b.read(0.0).position[0] > 0.29)
    reading = b.read(0.0)
    assert reading.position == pytest.approx(goal, abs=2 * math.pi / 8192)
    assert all(s.ok for s in reading.status)
    b.cleanup()


def test_fast_sync_read_reads_the_same_cycle(emu):
    b = make(values(emu, fast_sync_read=True))
    b.configure(STROKES)
    first = b.activate(0.0)
    assert first.position == pytest.approx([200 * 2 * math.pi / 4096, 400 * 2 * math.pi / 4096,
                                            600 * 2 * math.pi / 4096], abs=1e-12)
    b.write([0.5, 0.6, 0.7])
    wait_until(lambda: all(not s.moving for s in b.read(0.0).status) and b.read(0.0).position[0] > 0.49)
    assert b.read(0.0).position == pytest.approx([0.5, 0.6, 0.7], abs=2 * math.pi / 8192)
    emu.corrupt_replies(2)
    r = b.read(0.0)
    assert r.counters["crc_errors"] == 1 and not r.status[0].ok
    b.cleanup()


def test_velocity_and_effort_are_converted_from_the_servo_units():
    """Axis 0 reversed (direction -1, zero 3500): pulses rise while the joint angle falls."""
    with DynamixelEmulator.of([1, 2, 3], positions=[3000, INSIDE[1], INSIDE[2]]) as emu:
        v = values(emu, direction=[-1, 1, 1], zero=[3500.0, 2048.0, 2048.0], write_position_limits=True)
        v["limits.max_velocity"] = [0.6, 3.0, 3.0]  # a cruise of ~0.9 s at 25 units (0.5995 rad/s): a steady speed
        b = make(v)
        b.configure(STROKES)
        start = b.activate(0.0)
        assert start.position[0] == pytest.approx(500 * 2 * math.pi / 4096, abs=1e-12)
        emu.set_load_current(1, 0.5)
        b.write([0.2, start.position[1], start.position[2]])
        wait_until(lambda: b.read(0.0).velocity[0] < -0.55)
        r = b.read(0.0)
        # Present Current round(0.5 / 2.69 mA) = 186 units; XM430-W350: 4.1 N m / 2.3 A at 12 V; direction -1
        assert r.effort[0] == pytest.approx(-186 * 2.69e-3 * 4.1 / 2.3, rel=1e-12)
        assert r.effort[1] == 0.0
        units = emu.motor(1).get(ct.PRESENT_VELOCITY)
        assert units > 0 and r.velocity[0] == pytest.approx(-units * 0.229 / 60 * 2 * math.pi, rel=1e-12)
        assert r.status[0].moving and not r.status[1].moving
        b.cleanup()


def test_deactivate_holds_or_releases(emu):
    for mode, torque in (("hold", 1), ("release", 0)):
        b = make(values(emu, torque_on_deactivate=mode))
        if mode == "release":
            for i in (1, 2, 3):
                emu.set_register(i, ct.TORQUE_ENABLE, 0)
        b.configure(STROKES)
        b.activate(0.0)
        b.write([1.0, 1.0, 1.0])
        b.deactivate()
        assert [emu.motor(i).get(ct.TORQUE_ENABLE) for i in (1, 2, 3)] == [torque] * 3
        b.cleanup()
        b.cleanup()  # idempotent


def test_a_bad_crc_is_counted_and_repeated_ones_fault(drive, emu):
    first = drive.activate(0.0)
    emu.corrupt_replies(2)
    r = drive.read(0.0)
    assert r.counters["crc_errors"] == 1 and not any(s.ok for s in r.status) and r.position == first.position
    assert drive.read(0.0).status[0].ok
    emu.corrupt_replies(3, 3)
    drive.read(0.0)
    drive.read(0.0)
    f = fault_of(lambda: drive.read(0.0))
    assert f.reason == "crc_error" and "3 failed bus cycles in a row" in f.detail


def test_a_servo_that_stops_answering_faults_by_name(drive, emu):
    drive.activate(0.0)
    emu.silence(3)
    assert drive.read(0.0).counters["timeouts"] == 1
    drive.read(0.0)
    f = fault_of(lambda: drive.read(0.0))
    assert f.reason == "no_response" and f.axis == 2 and "gamma_3 (id 3) stopped answering" in f.detail


def test_a_dropped_reply_is_one_missed_cycle(drive, emu):
    drive.activate(0.0)
    emu.drop_replies(1)
    assert drive.read(0.0).counters["timeouts"] == 1
    assert all(s.ok for s in drive.read(0.0).status)


def test_a_missed_reply_is_waited_for_without_spinning(drive, emu):
    """The SDK's reply timeout still ends the read, but the wait sleeps in select: CPU well under the wall time
    (the SDK's own zero-timeout loop would spin through the whole 82 ms)."""
    drive.activate(0.0)
    emu.drop_replies(2)
    wall, cpu = time.perf_counter(), time.thread_time()
    assert drive.read(0.0).counters["timeouts"] == 1
    wall, cpu = time.perf_counter() - wall, time.thread_time() - cpu
    assert wall >= 0.080 and cpu < 0.3 * wall, (wall, cpu)


def test_hardware_error_mid_run(drive, emu):
    drive.activate(0.0)
    emu.set_hardware_error(3, 0x01)  # input voltage: not in the factory Shutdown(63) 0x34, the servo keeps going
    r = drive.read(0.0)
    assert r.status[2] == AxisStatus(ok=False, moving=False, errors=("input voltage",)) and r.status[0].ok
    assert emu.motor(3).get(ct.TORQUE_ENABLE) == 1
    emu.set_hardware_error(1, 0x20)
    f = fault_of(lambda: drive.read(0.0))
    assert f.reason == "hardware_error" and f.axis == 0 and "overload" in f.detail


def test_the_port_vanishing_mid_run(drive, emu):
    drive.activate(0.0)
    emu.close_port()
    f = fault_of(lambda: drive.read(0.0))
    assert f.reason == "port_lost"
    assert fault_of(lambda: drive.write([0.5, 0.5, 0.5])).reason == "port_lost"
    drive.emergency_stop("port_lost")  # never raises
    drive.cleanup()
    drive.cleanup()


def test_emergency_stop_holds_where_the_servos_are(drive, emu):
    drive.activate(0.0)
    for i in (1, 2, 3):
        emu.set_register(i, ct.PROFILE_VELOCITY, 20)
    drive.write([1.5, 1.5, 1.5])
    wait_until(lambda: emu.motor(1).get(ct.PRESENT_POSITION) > INSIDE[0] + 20)
    target = goals_of(emu)
    drive.emergency_stop("test")
    wait_until(lambda: goals_of(emu) != target)  # (the sync write is on its way through the pty)
    held = goals_of(emu)
    assert all(g < t for g, t in zip(held, target))
    time.sleep(0.3)
    assert all(abs(emu.motor(i).get(ct.PRESENT_POSITION) - g) <= 30 for i, g in zip((1, 2, 3), held))
