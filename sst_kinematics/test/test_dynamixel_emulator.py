"""The emulated X-series servos: what ROBOTIS' SDK sees on the pty, the profile motion, the faults.

Every bus test drives the real ``dynamixel_sdk`` (PortHandler on the pty's slave path, PacketHandler 2.0,
GroupSyncRead / GroupSyncWrite); the motion tests step one :class:`EmulatedMotor` on an explicit clock and
compare with the trapezoid computed here from the e-manual's units.
"""

from __future__ import annotations

import math
import os
import termios

import pytest
from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
)
from serial import SerialException
from sst_kinematics.drive.dynamixel import control_table as ct
from sst_kinematics.drive.dynamixel import protocol as p
from sst_kinematics.drive.dynamixel.bus import Port
from sst_kinematics.drive.dynamixel.device import EmulatedMotor
from sst_kinematics.drive.dynamixel.emulator import DynamixelEmulator

XM430 = ct.MODELS_BY_NAME["XM430-W350"]
PATIENT_MS = 100.0
"""The latency timer the bare SDK clients here count in their reply timeout (2 x 100 + 2 ms instead of the SDK's
34 ms): the emulator runs in a thread of this process, and a loaded host that keeps both off the CPU for
longer than 34 ms would turn a late reply into a timeout. A reply that never comes is still a timeout."""


def sdk_port(path: str) -> Port:
    """The SDK's PortHandler on ``path`` with :data:`PATIENT_MS` (the driver's ``Port``: it waits in select)."""
    return Port(path, PATIENT_MS)


@pytest.fixture
def bus():
    emu = DynamixelEmulator.of([1, 2, 3], positions=[1000, 2000, 3000]).start()
    port = sdk_port(emu.port)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield emu, port, PacketHandler(2.0)
    port.closePort() if port.is_open else None
    emu.stop()


def test_ping_read_write_through_the_sdk(bus):
    emu, port, ph = bus
    assert ph.ping(port, 2) == (1020, COMM_SUCCESS, 0)
    assert ph.ping(port, 9)[1] == COMM_RX_TIMEOUT
    assert ph.read1ByteTxRx(port, 1, ct.FIRMWARE_VERSION.address) == (46, COMM_SUCCESS, 0)
    assert ph.read4ByteTxRx(port, 3, ct.PRESENT_POSITION.address) == (3000, COMM_SUCCESS, 0)
    found, result = ph.broadcastPing(port)
    assert result == COMM_SUCCESS and found == {1: [1020, 46], 2: [1020, 46], 3: [1020, 46]}
    assert ph.write4ByteTxRx(port, 1, ct.PROFILE_VELOCITY.address, 77) == (COMM_SUCCESS, 0)
    assert emu.motor(1).get(ct.PROFILE_VELOCITY) == 77


def test_sync_read_and_sync_write_reach_every_servo(bus):
    emu, port, ph = bus
    write = GroupSyncWrite(port, ph, ct.GOAL_POSITION.address, 4)
    for i, goal in ((1, 1111), (2, 2222), (3, 3333)):
        write.addParam(i, list(goal.to_bytes(4, "little")))
    assert write.txPacket() == COMM_SUCCESS
    read = GroupSyncRead(port, ph, ct.GOAL_POSITION.address, 4)
    for i in (3, 1, 2):
        read.addParam(i)
    assert read.txRxPacket() == COMM_SUCCESS
    assert [read.getData(i, ct.GOAL_POSITION.address, 4) for i in (1, 2, 3)] == [1111, 2222, 3333]


def test_eeprom_is_locked_while_the_torque_is_on_and_goals_are_clamped_to_the_limits(bus):
    emu, port, ph = bus
    assert ph.write1ByteTxRx(port, 1, ct.OPERATING_MODE.address, 4) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, ct.OPERATING_MODE.address, 3) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, ct.MAX_POSITION_LIMIT.address, 1500) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 1) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, ct.OPERATING_MODE.address, 4) == (COMM_SUCCESS, p.ERR_ACCESS)
    assert ph.write4ByteTxRx(port, 1, ct.PRESENT_POSITION.address, 5) == (COMM_SUCCESS, p.ERR_ACCESS)
    ph.write4ByteTxRx(port, 1, ct.GOAL_POSITION.address, 4000)
    assert emu.motor(1).get(ct.GOAL_POSITION) == 1500


def test_hardware_error_sets_the_alert_bit_drops_the_torque_and_reboot_clears_it(bus):
    emu, port, ph = bus
    ph.write1ByteTxRx(port, 2, ct.TORQUE_ENABLE.address, 1)
    emu.set_hardware_error(2, 0x04)  # overheating: in the factory Shutdown(63) = 0x34
    model, result, error = ph.ping(port, 2)
    assert result == COMM_SUCCESS and error & p.ALERT
    assert ph.read1ByteTxRx(port, 2, ct.HARDWARE_ERROR_STATUS.address)[0] == 0x04
    assert ph.read1ByteTxRx(port, 2, ct.TORQUE_ENABLE.address)[0] == 0
    assert ph.write1ByteTxRx(port, 2, ct.TORQUE_ENABLE.address, 1) == (COMM_SUCCESS, p.ALERT | p.ERR_RESULT_FAIL)
    assert ph.reboot(port, 2) == (COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 2, ct.HARDWARE_ERROR_STATUS.address) == (0, COMM_SUCCESS, 0)
    emu.set_hardware_error(3, 0x01)  # input voltage: not a Shutdown bit, the torque stays
    ph.write1ByteTxRx(port, 3, ct.TORQUE_ENABLE.address, 1)
    assert ph.read1ByteTxRx(port, 3, ct.TORQUE_ENABLE.address) == (1, COMM_SUCCESS, p.ALERT)


def test_injected_faults_as_the_sdk_sees_them(bus):
    emu, port, ph = bus
    read = GroupSyncRead(port, ph, ct.PRESENT_POSITION.address, 4)
    for i in (1, 2, 3):
        read.addParam(i)
    emu.drop_replies(2)
    assert read.txRxPacket() == COMM_RX_TIMEOUT
    assert read.txRxPacket() == COMM_SUCCESS
    emu.corrupt_replies(3)
    assert read.txRxPacket() == COMM_RX_CORRUPT
    emu.silence(1)
    assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT and ph.ping(port, 2)[1] == COMM_SUCCESS
    emu.silence(1, False)
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    path = emu.port
    emu.close_port()
    with pytest.raises((SerialException, termios.error)):  # tcflush or the write, as the hangup lands first
        ph.ping(port, 2)
    assert not os.path.exists(path)


def test_at_another_baud_rate_nothing_answers(bus):
    emu, port, ph = bus
    assert port.setBaudRate(57600)
    assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
    assert emu.client_baud_rate() == 57600
    assert port.setBaudRate(1_000_000)
    assert ph.ping(port, 1)[1] == COMM_SUCCESS


def test_two_servos_with_one_id_collide():
    motors = [EmulatedMotor(1, XM430, 100.0), EmulatedMotor(1, XM430, 3000.0)]
    with DynamixelEmulator(motors) as emu:
        port = sdk_port(emu.port)
        port.openPort()
        ph = PacketHandler(2.0)
        assert ph.ping(port, 1)[:2] == (1020, COMM_SUCCESS)  # the same reply twice: the collision is invisible
        assert ph.read4ByteTxRx(port, 1, ct.PRESENT_POSITION.address)[1] == COMM_RX_CORRUPT
        port.closePort()


def _trapezoid(distance: float, v: float, a: float, t: float) -> float:
    """Distance covered after t s of a rest-to-rest trapezoid (or triangle) over ``distance``."""
    t1 = v / a
    if a * t1 * t1 > distance:  # triangle
        t1 = math.sqrt(distance / a)
        v = a * t1
    t_total = t1 + distance / v
    if t <= t1:
        return 0.5 * a * t * t
    if t <= t_total - t1:
        return 0.5 * a * t1 * t1 + v * (t - t1)
    tr = max(0.0, t_total - t)
    return distance - 0.5 * a * tr * tr


@pytest.mark.parametrize(("profile_v", "profile_a", "distance"), [(100, 20, 3000.0), (200, 5, 1000.0)])
def test_motion_follows_the_velocity_based_profile(profile_v, profile_a, distance):
    m = EmulatedMotor(1, XM430, 500.0)
    m.write_bytes(ct.PROFILE_VELOCITY.address, profile_v.to_bytes(4, "little"))
    m.write_bytes(ct.PROFILE_ACCELERATION.address, profile_a.to_bytes(4, "little"))
    m.write_bytes(ct.TORQUE_ENABLE.address, b"\x01")
    m.update(0.0)
    m.write_bytes(ct.GOAL_POSITION.address, int(500 + distance).to_bytes(4, "little"))
    v = profile_v * 0.229 / 60.0 * 4096  # pulses/s (e-manual units: 0.229 rev/min, 214.577 rev/min^2)
    a = profile_a * 214.577 / 3600.0 * 4096
    for t in (0.05, 0.2, 0.5, 1.0, 2.0, 4.0):
        m.update(t)
        assert m.position - 500.0 == pytest.approx(_trapezoid(distance, v, a, t), abs=0.004 * distance + 2.0), t
    assert m.get(ct.PRESENT_POSITION) == 500 + distance and m.get(ct.MOVING) == 0


def test_no_motion_with_the_torque_off():
    m = EmulatedMotor(1, XM430, 500.0)
    m.update(0.0)
    m.write_bytes(ct.GOAL_POSITION.address, (900).to_bytes(4, "little"))
    m.update(1.0)
    assert m.get(ct.PRESENT_POSITION) == 500
    m.write_bytes(ct.TORQUE_ENABLE.address, b"\x01")
    m.update(1.5)
    assert m.get(ct.PRESENT_POSITION) == 900  # Velocity Limit 350 x 0.229 rev/min = 5472 pulses/s: there in 0.1 s


def test_fast_sync_read_is_one_packet_the_sdk_reads(bus):
    emu, port, ph = bus
    read = GroupSyncRead(port, ph, ct.PRESENT_POSITION.address, 4)
    for i in (2, 3, 1):
        read.addParam(i)
    assert read.fastSyncRead() == COMM_SUCCESS
    assert [read.getData(i, ct.PRESENT_POSITION.address, 4) for i in (1, 2, 3)] == [1000, 2000, 3000]
    emu.corrupt_replies(3)  # the last segment's CRC is the packet's
    assert read.fastSyncRead() == COMM_RX_CORRUPT
    emu.drop_replies(3)  # the chain breaks at servo 3: a short packet
    assert read.fastSyncRead() in (COMM_RX_CORRUPT, COMM_RX_TIMEOUT)
    assert read.fastSyncRead() == COMM_SUCCESS
