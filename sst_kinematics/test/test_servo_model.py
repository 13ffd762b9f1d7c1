"""The simulated servo drive against closed-form responses and its limits."""

import math

import numpy as np
import pytest
from sst_kinematics.drive.servo_model import ServoModel, ServoParams

LO, HI = np.zeros(3), np.full(3, np.pi / 2)


def run(model: ServoModel, seconds: float, dt: float = 1e-3) -> np.ndarray:
    """Positions (k, n) after each dt step."""
    out = []
    for _ in range(int(round(seconds / dt))):
        model.step(dt)
        out.append(model.position.copy())
    return np.array(out)


def test_small_step_matches_critically_damped_closed_form():
    wn = 30.0
    p = ServoParams(natural_frequency=wn, damping=1.0, max_velocity=100.0, max_acceleration=1e6,
                    encoder_resolution=0.0, max_substep=5e-5)
    m = ServoModel(p, LO, HI, np.full(3, 0.5))
    c = np.array([0.01, -0.02, 0.005])
    m.set_command(0.5 + c)
    dt = 1e-3
    q = run(m, 0.3, dt)
    t = dt * np.arange(1, len(q) + 1)
    exact = 0.5 + c * (1.0 - (1.0 + wn * t) * np.exp(-wn * t))[:, None]
    assert np.max(np.abs(q - exact)) < 1e-3 * np.max(np.abs(c))


def test_underdamped_overshoot_matches_theory():
    wn, zeta = 20.0, 0.3
    p = ServoParams(natural_frequency=wn, damping=zeta, max_velocity=100.0, max_acceleration=1e6,
                    encoder_resolution=0.0, max_substep=5e-5)
    m = ServoModel(p, LO, HI, np.full(3, 0.5))
    m.set_command(np.full(3, 0.51))
    q = run(m, 0.4)
    overshoot = (q[:, 0].max() - 0.51) / 0.01
    assert overshoot == pytest.approx(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-2)


def test_velocity_and_acceleration_limits_and_travel_time():
    p = ServoParams(natural_frequency=50.0, max_velocity=1.0, max_acceleration=20.0, encoder_resolution=0.0)
    m = ServoModel(p, LO, HI, np.full(3, 0.1))
    m.set_command(np.full(3, 1.1))
    dt = 1e-3
    q, v = [], []
    for _ in range(2000):
        m.step(dt)
        q.append(m.position[0])
        v.append(m.velocity[0])
    v = np.array(v)
    assert np.max(np.abs(v)) <= 1.0 + 1e-12
    assert np.max(np.abs(np.diff(v))) / dt <= 20.0 + 1e-9
    assert np.max(v) == pytest.approx(1.0)  # it cruises at the limit
    # 1 rad at 1 rad/s plus ramp-up/down: reaching 0.9 of the way takes at least 0.9 s
    t90 = dt * (np.argmax(np.array(q) >= 1.0) + 1)
    assert 0.9 <= t90 < 1.2
    assert abs(q[-1] - 1.1) < 1e-6


def test_hard_stops_are_never_passed_and_saturate_effort():
    p = ServoParams(encoder_resolution=0.0)
    m = ServoModel(p, LO, HI, np.full(3, 1.4))
    m.set_command([2.0, -1.0, 1.0])
    q = run(m, 2.0)
    assert np.all(q[:, 0] <= np.pi / 2) and np.all(q[:, 1] >= 0.0)
    assert m.position[0] == np.pi / 2 and m.position[1] == 0.0
    assert abs(m.position[2] - 1.0) < 1e-6
    assert m.effort[0] == p.max_effort and m.effort[1] == -p.max_effort
    assert m.velocity[0] == 0.0 and m.velocity[1] == 0.0


def test_encoder_quantisation():
    res = 2 * np.pi / 4096
    m = ServoModel(ServoParams(encoder_resolution=res), LO, HI, [0.123456, 0.7, 1.3])
    q, valid = m.measure()
    assert np.all(valid)
    counts = q / res
    assert np.allclose(counts, np.round(counts), atol=1e-9)
    assert np.all(np.abs(q - m.position) <= res / 2 + 1e-15)


def test_noise_is_seeded_and_has_the_given_spread():
    p = ServoParams(noise_std=1e-3, encoder_resolution=0.0)
    a = ServoModel(p, LO, HI, np.full(3, 0.7), seed=7)
    b = ServoModel(p, LO, HI, np.full(3, 0.7), seed=7)
    c = ServoModel(p, LO, HI, np.full(3, 0.7), seed=8)
    ra = np.array([a.measure()[0] for _ in range(4000)])
    rb = np.array([b.measure()[0] for _ in range(4000)])
    rc = np.array([c.measure()[0] for _ in range(4000)])
    assert np.array_equal(ra, rb) and not np.array_equal(ra, rc)
    assert np.std(ra - 0.7) == pytest.approx(1e-3, rel=0.05)
    assert abs(np.mean(ra - 0.7)) < 1e-4


def test_stall_blocks_one_axis_until_cleared():
    p = ServoParams(encoder_resolution=0.0)
    m = ServoModel(p, LO, HI, np.full(3, 0.5))
    m.set_faults(stalled=[False, True, False])
    m.set_command(np.full(3, 1.0))
    run(m, 1.0)
    assert m.position[1] == 0.5 and abs(m.position[0] - 1.0) < 1e-6
    assert m.effort[1] == p.max_effort
    m.set_faults(stalled=[False, False, False])
    run(m, 1.0)
    assert abs(m.position[1] - 1.0) < 1e-6


def test_encoder_dropout_gives_no_reading_and_brakes_the_axis():
    m = ServoModel(ServoParams(), LO, HI, np.full(3, 0.5))
    m.set_faults(dropout=[True, False, False])
    m.set_command(np.full(3, 0.8))
    run(m, 0.5)
    q, valid = m.measure()
    assert valid.tolist() == [False, True, True] and np.isnan(q[0])
    assert m.position[0] == 0.5
    m.set_faults(dropout=[False, False, False])
    run(m, 1.0)
    assert np.all(m.measure()[1]) and abs(m.position[0] - 0.8) < 1e-6


def test_step_size_does_not_change_the_trajectory_much():
    p = ServoParams(encoder_resolution=0.0, max_substep=1e-4)
    a = ServoModel(p, LO, HI, np.full(3, 0.2))
    b = ServoModel(p, LO, HI, np.full(3, 0.2))
    for m in (a, b):
        m.set_command([1.0, 0.4, 0.25])
    a.step(0.25)
    for _ in range(250):
        b.step(1e-3)
    assert np.allclose(a.position, b.position, atol=1e-6)


@pytest.mark.parametrize("kwargs", [{"natural_frequency": 0.0}, {"damping": -1.0}, {"max_velocity": np.nan},
                                    {"encoder_resolution": -1.0}, {"noise_std": np.inf}])
def test_bad_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        ServoParams(**kwargs)


def test_bad_inputs_raise():
    m = ServoModel(ServoParams(), LO, HI, np.full(3, 0.5))
    with pytest.raises(ValueError):
        m.set_command([0.1, np.nan, 0.2])
    with pytest.raises(ValueError):
        m.set_command([0.1, 0.2])
    with pytest.raises(ValueError):
        m.step(-1.0)
    with pytest.raises(ValueError):
        ServoModel(ServoParams(), [1.0, 0, 0], [0.0, 1, 1], [0, 0, 0])


def test_plain_float_reading_is_the_encoder_reading():
    """reading() (the drive's publish path) = measure() of an identically seeded model, None on any drop-out."""
    p = ServoParams(noise_std=2e-4, encoder_resolution=2 * np.pi / 2**20)
    a = ServoModel(p, LO, HI, [0.3, 0.7, 1.1], seed=3)
    b = ServoModel(p, LO, HI, [0.3, 0.7, 1.1], seed=3)
    for m in (a, b):
        m.set_command((0.5, 0.9, 1.0))  # a tuple: the drive's hot path
    for _ in range(50):
        a.step(2e-3)
        b.step(2e-3)
        got, (want, valid) = a.reading(), b.measure()
        assert np.all(valid) and got == want.tolist()
        v, e = a.velocity_effort()
        assert v == a.velocity.tolist() and e == a.effort.tolist()
    a.set_faults(dropout=[False, True, False])
    assert a.reading() is None


@pytest.mark.parametrize("bad", [(0.1, 0.2), (0.1, math.nan, 0.2), [0.1, 0.2, math.inf], np.array([0.1, 0.2])])
def test_set_command_rejects_wrong_length_or_non_finite(bad):
    m = ServoModel(ServoParams(), LO, HI, np.full(3, 0.5))
    with pytest.raises(ValueError, match="finite angles"):
        m.set_command(bad)
    assert m.command.tolist() == [0.5, 0.5, 0.5]


def test_hold_stops_dead_mid_move_and_stays_put():
    m = ServoModel(ServoParams(), LO, HI, np.full(3, 0.2))
    m.set_command([1.2, 0.3, 0.9])
    run(m, 0.1)
    assert np.all(np.abs(m.velocity[[0, 2]]) > 0.5)  # moving fast when the hold comes
    where = m.position
    m.hold()
    assert np.array_equal(m.command, where) and np.array_equal(m.velocity, np.zeros(3))
    assert np.array_equal(m.effort, np.zeros(3))
    run(m, 0.5)
    # nothing left to follow: the position is the held one to rounding, not where the move was heading
    assert np.max(np.abs(m.position - where)) < 1e-12
