"""The ``sim`` drive backend behind the drive interface, against hand-computed expectations."""

import math

import numpy as np
import pytest
from sst_kinematics.drive.axes import DriveAxes
from sst_kinematics.drive.backends import BACKENDS, DEFAULT_BACKEND
from sst_kinematics.drive.interface import DriveBackend, DriveFault
from sst_kinematics.drive.sim_backend import SIM_PARAMS, SimBackend, check_sim
from sst_kinematics.rrr.mechanism import RRRMechanism
from sst_kinematics.sst.mechanism import SSTMechanism

RES = 2 * math.pi / 2**20


def values(**overrides):
    v = {s.name: s.default for s in SIM_PARAMS}
    v["torque_on_deactivate"] = "hold"
    v.update({k.replace("__", "."): x for k, x in overrides.items()})
    return v


def sst_axes(start=(0.4, 0.5, 0.6)) -> DriveAxes:
    return DriveAxes.of(SSTMechanism()).starting_at(start)


def configured(start=(0.4, 0.5, 0.6), **overrides) -> SimBackend:
    b = BACKENDS["sim"].make(values(**overrides), ("gamma_1", "gamma_2", "gamma_3"))
    b.configure(sst_axes(start))
    return b


def test_sim_is_the_registered_default_and_honours_the_protocol():
    assert DEFAULT_BACKEND == "sim" and BACKENDS["sim"].name == "sim"
    b = BACKENDS["sim"].make(values(), ("gamma_1", "gamma_2", "gamma_3"))
    assert isinstance(b, DriveBackend) and b.name == "sim"
    assert {s.name for s in BACKENDS["sim"].params} >= {"servo.natural_frequency", "fault.stall"}
    assert not {s.name for s in BACKENDS["sim"].params} & {"servo.max_velocity", "servo.max_acceleration"}
    assert "servo.seed" not in BACKENDS["sim"].live and "fault.stall" in BACKENDS["sim"].live
    assert {"limits.max_velocity", "limits.max_acceleration"} <= BACKENDS["sim"].live
    assert check_sim(values(servo__damping=0.0)) is not None and check_sim(values()) is None


def test_activate_reads_the_start_at_rest_and_nothing_moves_without_a_goal():
    b = configured(servo__encoder_resolution=0.0)
    r = b.activate(10.0)
    assert r.position == pytest.approx((0.4, 0.5, 0.6), abs=0) and r.velocity == (0.0, 0.0, 0.0)
    assert all(s.ok and not s.moving for s in r.status)
    for t in (10.5, 11.0, 12.0):
        assert b.read(t).position == (0.4, 0.5, 0.6)


def test_read_integrates_to_now_a_cruise_at_the_velocity_limit():
    """A 1 rad move at max_velocity 0.5 rad/s cruises at 0.5 rad/s: between 1 s and 1.5 s after the goal it
    covers 0.25 rad (the ramp at 60 rad/s^2 lasts under 10 ms)."""
    b = configured(start=(0.2, 0.2, 0.2), limits__max_velocity=[0.5, 0.5, 0.5], servo__encoder_resolution=0.0)
    b.activate(0.0)
    b.read(0.0)
    b.write((1.2, 0.2, 0.2))
    for k in range(1, 1001):
        r = b.read(k * 1e-3)
    p1 = r.position[0]
    for k in range(1001, 1501):
        r = b.read(k * 1e-3)
    assert r.position[0] - p1 == pytest.approx(0.25, abs=1e-9)
    assert r.velocity[0] == pytest.approx(0.5) and r.status[0].moving and not r.status[1].moving
    # one read of 0.2 s integrates the same as 200 of 1 ms (the model sub-steps at 1 ms)
    c = configured(start=(0.2, 0.2, 0.2), limits__max_velocity=[0.5, 0.5, 0.5], servo__encoder_resolution=0.0)
    c.activate(0.0)
    c.read(0.0)
    c.write((1.2, 0.2, 0.2))
    c.read(1.0)
    assert c.read(1.5).position[0] == pytest.approx(r.position[0], abs=1e-12)


def test_first_read_and_time_going_backwards_resynchronise():
    b = configured(servo__encoder_resolution=0.0)
    b.activate(0.0)
    b.write((0.9, 0.5, 0.6))
    assert b.read(5.0).position[0] == 0.4  # first read after activate: no integration from activation
    assert b.read(5.01).position[0] > 0.4
    q = b.read(5.02).position[0]
    assert b.read(1.0).position[0] == q  # backwards: no step
    assert b.read(1.01).position[0] > q


def test_encoder_resolution_quantises_the_reading():
    b = configured(start=(0.123456, 0.5, 0.6))
    q = b.activate(0.0).position
    assert q[0] == 0.123456  # activate reports the model's position (no encoder draw)
    r = b.read(0.001).position
    assert abs(r[0] / RES - round(r[0] / RES)) < 1e-6 and abs(r[0] - 0.123456) <= RES / 2


def test_write_refuses_a_goal_beyond_the_strokes_and_keeps_the_old_one():
    b = configured(servo__encoder_resolution=0.0)
    b.activate(0.0)
    b.write((0.5, 0.5, 0.5))
    with pytest.raises(DriveFault) as err:
        b.write((0.5, math.pi / 2 + 1e-6, -0.1))
    assert err.value.reason == "goal_outside_strokes" and err.value.axis is None
    assert "gamma_2 = 1.5708 rad not in [0, 1.5708]" in err.value.detail and "gamma_3 = -0.1 rad" in err.value.detail
    assert b.model.command.tolist() == [0.5, 0.5, 0.5]
    b.write((0.0, math.pi / 2, 0.3))  # on the stroke ends: accepted


@pytest.mark.parametrize(("fault", "reason", "axis"), [("fault__stall", "stall", 1),
                                                       ("fault__encoder_dropout", "encoder_lost", 2)])
def test_injected_faults_raise_with_the_axis_named(fault, reason, axis):
    b = configured()
    b.activate(0.0)
    b.read(0.0)
    mask = [False] * 3
    mask[axis] = True
    b.update({fault.replace("__", "."): mask})
    with pytest.raises(DriveFault) as err:
        b.read(0.01)
    assert err.value.reason == reason and err.value.axis == axis and f"gamma_{axis + 1}" in err.value.detail
    assert err.value.text == f"{reason}: {err.value.detail}"
    # injected before activation: the activation itself faults
    c = configured(**{fault: mask})
    with pytest.raises(DriveFault, match=reason):
        c.activate(0.0)


def test_emergency_stop_and_deactivate_stop_dead_and_cleanup_is_idempotent():
    b = configured(servo__encoder_resolution=0.0)
    b.activate(0.0)
    b.read(0.0)
    b.write((1.4, 0.5, 0.6))
    b.read(0.2)
    b.emergency_stop("test")
    q = b.model.position.tolist()
    assert b.model.command.tolist() == q and b.model.velocity.tolist() == [0.0] * 3
    assert b.read(0.5).position == tuple(q)
    b.deactivate()
    assert not b.released
    b.cleanup()
    b.cleanup()
    b.emergency_stop("after cleanup")  # never raises
    assert b.model is None
    r = configured(torque_on_deactivate="release")
    r.activate(0.0)
    r.deactivate()
    assert r.released


def test_continuous_axes_report_unwrapped_positions():
    """Joint space is unwrapped (the node wraps what it publishes): a 3-RRR axis driven past pi reads > pi."""
    axes = DriveAxes.of(RRRMechanism()).starting_at((3.0, 0.0, 0.0))
    b = SimBackend(values(servo__encoder_resolution=0.0))
    b.configure(axes)
    b.activate(0.0)
    b.read(0.0)
    b.write((3.3, 0.0, 0.0))
    for k in range(1, 1000):
        r = b.read(k * 1e-3)
    assert r.position[0] == pytest.approx(3.3, abs=1e-6) and r.position[0] > math.pi


def test_servo_constants_change_live():
    b = configured(servo__encoder_resolution=0.0, limits__max_velocity=[3.0, 3.0, 3.0])
    b.activate(0.0)
    b.read(0.0)
    b.update({"limits.max_velocity": [0.1, 0.2, 0.05]})
    b.write((1.4, 0.1, 1.2))
    peak = np.zeros(3)
    for k in range(1, 501):
        r = b.read(k * 1e-3)
        peak = np.maximum(peak, np.abs(r.velocity))
    assert peak == pytest.approx([0.1, 0.2, 0.05])  # each axis at its own limit


def test_the_servos_move_under_the_per_axis_limits():
    """Each axis' velocity and acceleration (finite differences of its positions) within its own limits.*, and
    reaching them on a long move; without limits.* in the values, the defaults (3 rad/s, 60 rad/s^2)."""
    assert configured().model.params.limits().velocity == (3.0, 3.0, 3.0)
    v, a = np.array([0.4, 1.5, 0.9]), np.array([5.0, 40.0, 12.0])
    b = configured(servo__encoder_resolution=0.0, limits__max_velocity=v.tolist(), limits__max_acceleration=a.tolist())
    b.activate(0.0)
    b.read(0.0)
    b.write((1.5, 0.1, 0.1))  # 1.1, 0.4, 0.5 rad away, clear of the stops
    h = 1e-3
    q = np.array([b.read(k * h).position for k in range(1, 3001)])
    qd = np.diff(q, axis=0) / h
    qdd = np.diff(qd, axis=0) / h
    assert np.all(np.abs(qd).max(axis=0) <= v * (1 + 1e-9))
    assert np.abs(qd).max(axis=0) == pytest.approx(v, rel=1e-6)
    assert np.all(np.abs(qdd).max(axis=0) <= a * (1 + 1e-6))
    assert np.abs(qdd[:50]).max(axis=0) == pytest.approx(a, rel=1e-6)  # the start: acceleration-limited
