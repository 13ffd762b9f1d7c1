"""Velocity servoing (issue 23): twist checks, KCI scaling, jerk-limited set-points, stroke stop, timeout.

References: finite differences of the set-points against the limits, scipy's Rotation for the orientation
change per tick, the mechanism's KCI and strokes.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from sst_kinematics.drive.limits import ActuatorLimits
from sst_kinematics.motion.servo import ServoSettings, TwistServo, check_twist, kci_scale
from sst_kinematics.rrr.design import RRRDesign
from sst_kinematics.rrr.mechanism import RRRMechanism
from sst_kinematics.so3.quaternions import quaternion_from_matrix
from sst_kinematics.sst.mechanism import SSTMechanism

RATE = 100.0
LIMITS = ActuatorLimits(velocity=(1.0, 0.8, 1.2), acceleration=(20.0, 15.0, 25.0), jerk=(400.0, 300.0, 500.0))
CASES = [SSTMechanism(), RRRMechanism(RRRDesign.from_degrees(80, 95, 50, 60), "+-+")]


def servo(mech, settings=None, limits=LIMITS):
    settings = settings or ServoSettings()
    R = mech.home()
    return TwistServo(mech, limits, settings, RATE, mech.ik(R).q, tuple(quaternion_from_matrix(R)))


def run(s, omega, n, t0=0.0, command=True):
    qs, quats, held = [], [], []
    for k in range(n):
        t = t0 + k / RATE
        if command:
            s.command(np.asarray(omega, dtype=float), t)
        s.tick(t)
        qs.append(s.q.copy())
        quats.append(s.quaternion)
        held.append(s.held)
    return np.array(qs), np.array(quats), held


def within_limits(qs, limits=LIMITS):
    v = np.diff(qs, axis=0) * RATE
    a = np.diff(v, axis=0) * RATE
    j = np.diff(a, axis=0) * RATE
    vl, al, jl = limits.arrays()
    assert np.all(np.abs(v) <= vl * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= al * (1 + 1e-6) + 1e-6)
    assert np.all(np.abs(j) <= jl * (1 + 1e-6) + 1e-3)


def test_bad_twists_are_named():
    st = ServoSettings(max_angular_velocity=2.0)
    assert check_twist(np.array([np.nan, 0, 0]), st)[0] == "nan"
    assert check_twist(np.array([0, np.inf, 0]), st)[0] == "nan"
    assert check_twist(np.array([2.0, 0.1, 0]), st)[0] == "absurd_magnitude"
    assert check_twist(np.array([1.0, 1.0, 1.0]), st) is None
    with pytest.raises(ValueError):
        ServoSettings(soft_kci=0.1, hard_kci=0.2)


def test_kci_scale_is_a_smoothstep_between_the_thresholds():
    st = ServoSettings(soft_kci=0.3, hard_kci=0.1, min_scale=0.2)
    assert kci_scale(0.5, 0.1, st) == 0.0 and kci_scale(0.5, 0.05, st) == 0.0
    assert kci_scale(0.5, 0.3, st) == 1.0 and kci_scale(0.5, 0.4, st) == 1.0
    assert kci_scale(0.5, 0.2, st) == pytest.approx(0.2 + 0.8 * 0.5)
    assert kci_scale(0.15, 0.2, st) == 1.0  # raising the KCI is never slowed
    h = 1e-6  # C1 at soft_kci; min_scale just above hard_kci (where the brake takes over)
    assert (kci_scale(1.0, 0.3, st) - kci_scale(1.0, 0.3 - h, st)) / h < 1e-4
    assert kci_scale(1.0, 0.1 + h, st) == pytest.approx(0.2, abs=1e-9)
    with pytest.raises(ValueError):
        ServoSettings(min_scale=0.0)


@pytest.mark.parametrize("mech", CASES, ids=["sst", "rrr"])
def test_the_set_point_turns_at_the_commanded_rate_jerk_limited(mech):
    s = servo(mech, ServoSettings(soft_kci=0.01, hard_kci=0.0))
    omega = np.array([0.0, 0.0, 0.2]) if mech.name == "sst" else np.array([0.1, -0.1, 0.05])
    qs, quats, _ = run(s, omega, 80)
    within_limits(qs)
    rot = Rotation.from_quat(quats)
    rates = (rot[1:] * rot[:-1].inv()).as_rotvec() * RATE  # base frame: R_{k+1} R_k^T
    assert np.allclose(rates[-20:], omega, atol=1e-4)  # after the jerk-limited ramp-up
    assert np.linalg.norm(rates[0]) < np.linalg.norm(omega)  # no jump at the start


def test_a_stroke_stops_the_motion_without_overshoot():
    mech = SSTMechanism()
    s = servo(mech)
    qs, _, held = run(s, [0.6, 0.0, 0.0], 400)
    lim = mech.limits()
    assert np.all(qs >= lim[:, 0] - 1e-9) and np.all(qs <= lim[:, 1] + 1e-9)
    assert "stroke" in held
    within_limits(qs)
    assert np.allclose(np.diff(qs[-20:], axis=0), 0.0, atol=1e-12)  # at rest, against the stroke
    assert np.min(np.abs(qs[-1][:, None] - lim)) < 0.02  # stopped close to it


HARD_CASES = [(CASES[0], [0.4, 0.0, 0.0], dict(soft_kci=0.9, hard_kci=0.75)),
              (CASES[1], [-0.4, 0.0, 0.0], dict(soft_kci=0.5, hard_kci=0.35))]


@pytest.mark.parametrize("min_scale", [0.1, 1.0], ids=["slowed", "unslowed"])
@pytest.mark.parametrize(("mech", "omega", "band"), HARD_CASES, ids=["sst", "rrr"])
def test_the_motion_slows_toward_soft_kci_and_stops_dead_at_hard_kci(mech, omega, band, min_scale):
    """min_scale 1: no slow-down in the band, so the stop from full speed (about 0.02 rad) is longer than the
    step the servo looks ahead (|omega| / RATE = 0.004 rad): only braking on the stop's end keeps above hard_kci."""
    st = ServoSettings(**band, min_scale=min_scale)
    s = servo(mech, st)
    qs, quats, held = run(s, omega, 400)  # a twist held toward a singularity for 4 s
    kci = mech.kci(Rotation.from_quat(quats).as_matrix())  # the batched conditioning, not the servo's per-pose path
    assert kci.min() >= st.hard_kci  # no set-point below hard_kci
    within_limits(qs)  # jerk-limited braking: no velocity jump
    assert s.at_rest and np.allclose(np.diff(qs[-20:], axis=0), 0.0, atol=1e-12)  # at rest, not creeping
    # at the threshold, not before it: a creep toward it (no speed floor) is still 0.012 above after these 4 s
    assert kci[-1] - st.hard_kci < 0.004
    first = held.index("hard_kci")  # held once, to the end ("servo held: hard_kci" is reported once)
    assert set(held[:first]) == {""} and set(held[first:]) == {"hard_kci"}
    speed = np.linalg.norm(np.diff(qs, axis=0), axis=1) * RATE  # slower inside the band than outside it
    inside = (kci[1:] < st.soft_kci) & (kci[1:] > st.hard_kci + 0.02)
    if min_scale < 1.0:
        assert speed[inside].min() < 0.5 * speed[kci[1:] > st.soft_kci].max()
    # a twist that raises the KCI still moves, at once
    qs2, quats2, held2 = run(s, -np.asarray(omega), 30, t0=5.0)
    kci2 = mech.kci(Rotation.from_quat(quats2).as_matrix())
    assert kci2[-1] > kci[-1] + 0.02 and held2[-1] == "" and np.all(np.diff(kci2) >= 0.0)
    within_limits(np.concatenate([qs, qs2]))


def test_a_silent_command_brings_the_set_point_to_rest():
    mech = SSTMechanism()
    s = servo(mech, ServoSettings(timeout=0.1))
    s.command(np.array([0.0, 0.0, 0.3]), 0.0)
    qs, _, held = run(s, None, 80, command=False)
    within_limits(qs)
    assert "timeout" in held and np.allclose(np.diff(qs[-10:], axis=0), 0.0, atol=1e-12) and s.at_rest
    assert np.linalg.norm(qs[-1] - qs[0]) > 0.0  # it moved first
