#!/usr/bin/env python3
"""Benchmark of motion planning (issue 23) beside the IK alone, on both mechanisms, in one run.

For a 100-point trajectory (a figure-of-eight sweep around the home pose):

* the IK alone: the batched ``Mechanism.ik`` of the path's geodesic samples (what any check must do once);
* the full pre-check: ``plan_trajectory`` with the waypoints' timing (points, geodesics, timing, set-points at
  100 Hz, limits); target <= 50 ms;
* the TOPP-RA retiming: ``retimed_law`` on the checked path, and the whole ``plan_trajectory(retime=True)``;
  target <= 50 ms each;
* the velocity servo's library time per tick (``TwistServo.tick`` turning back and forth at 0.2 rad/s) beside one
  per-pose IK (``Mechanism.solve``), with Ruckig's own step and the tick in the KCI band (the hard-stop check's
  Ruckig stop, FK and KCI on every tick); target <= 50 us for the tick.

Best of the rounds; ``--quick`` (CI): fewer rounds. Exits 1 if a target is missed (not with ``--quick``, which
only checks the paths run).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from sst_kinematics.drive.limits import ActuatorLimits
from sst_kinematics.motion import plan_trajectory, waypoints
from sst_kinematics.motion.joint_path import geodesic_batch, joint_path
from sst_kinematics.motion.retime import retimed_law
from sst_kinematics.motion.servo import ServoSettings, TwistServo
from sst_kinematics.rrr.mechanism import RRRMechanism
from sst_kinematics.so3.quaternions import quaternion_from_matrix
from sst_kinematics.so3.rotvec import matrix_from_rotvec
from sst_kinematics.sst.mechanism import SSTMechanism

TARGET_MS = 50.0
TARGET_TICK_US = 50.0


def best_ms(fn, rounds: int) -> float:
    b = math.inf
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        b = min(b, time.perf_counter() - t)
    return b * 1e3


def sweep(mech, n: int = 100) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n)
    phi = np.stack([0.15 * np.sin(t), 0.15 * np.sin(2 * t), 0.1 * (np.cos(t) - 1.0)], axis=1)
    return quaternion_from_matrix(matrix_from_rotvec(phi) @ mech.home())


def measure(mech, limits: ActuatorLimits, rounds: int) -> tuple[int, dict[str, float]]:
    """(number of path samples, {row: best ms}) for the sweep on ``mech``."""
    wp = waypoints(sweep(mech), np.linspace(0.0, 20.0, 100))
    path = joint_path(mech, wp.quaternions, 0.05)
    seg = path.segment_of(path.s[1:])
    frac = np.clip((path.s[1:] - path.s_points[seg]) / np.diff(path.s_points)[seg], 0.0, 1.0)
    R = geodesic_batch(path.R_points[seg], path.R_points[seg + 1], frac)  # the path's samples
    return len(path.s), {
        "IK alone (batched, the path's samples)": best_ms(lambda: mech.ik(R), rounds),
        "full pre-check (plan_trajectory)": best_ms(
            lambda: plan_trajectory(mech, wp, limits, rate_hz=100.0, min_kci=0.05), rounds),
        "TOPP-RA retiming (retimed_law)": best_ms(lambda: retimed_law(path, limits), rounds),
        "pre-check + retiming (retime=True)": best_ms(
            lambda: plan_trajectory(mech, wp, limits, rate_hz=100.0, min_kci=0.05, retime=True), rounds),
    }


def servo_tick_us(mech, rounds: int, n: int = 200) -> dict[str, float]:
    """Best us per call on ``mech``: the servo tick turning back and forth about the base z axis (0.2 rad/s, 0.5 s
    each way, a fresh servo each round: moving, not held at a stroke; each block of 25 ticks the best of the rounds),
    the same tick with the hard-stop check on
    every tick (soft_kci = 1: the whole workspace in the band,
    the stop's end checked on every tick that lowers the KCI), Ruckig's step alone (``TwistServo._step``, with its
    argument conversion) and one per-pose ``Mechanism.solve``."""
    R = mech.home()
    q0 = tuple(float(x) for x in quaternion_from_matrix(R))
    joints = mech.ik(R).q
    omegas = [np.array([0.0, 0.0, 0.2 if (k // 50) % 2 == 0 else -0.2]) for k in range(n)]

    block = 25

    def ticks(settings):  # s per block of 25 ticks (a block fits in a time slice of a loaded host)
        servo = TwistServo(mech, ActuatorLimits(), settings, 100.0, joints, q0)
        out = []
        for b in range(0, n, block):
            t0 = time.perf_counter()
            for k in range(b, b + block):
                servo.command(omegas[k], 0.01 * k)
                servo.tick(0.01 * k)
            out.append(time.perf_counter() - t0)
        return out

    def best_us(settings):  # the best of the rounds for each block, summed: the run without preemption
        return float(np.sum(np.min([ticks(settings) for _ in range(rounds)], axis=0))) * 1e6 / n

    servo = TwistServo(mech, ActuatorLimits(), ServoSettings(), 100.0, joints, q0)
    for k in range(30):  # moving: Ruckig's step from a state with velocity and acceleration
        servo.command(omegas[0], 0.01 * k)
        servo.tick(0.01 * k)
    target = tuple(float(x) for x in servo.qd * 1.01)

    def steps():
        for _ in range(n):
            servo._step(target)

    def solves():
        for _ in range(n):
            mech.solve(q0, unit=True)
    return {"tick": best_us(ServoSettings()), "tick, hard-stop check on": best_us(ServoSettings(soft_kci=1.0, hard_kci=0.0)),
            "ruckig": best_ms(steps, rounds) * 1e3 / n, "solve": best_ms(solves, rounds) * 1e3 / n}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer rounds for CI")
    args = parser.parse_args(argv)
    rounds = 3 if args.quick else 11
    limits = ActuatorLimits()
    missed = []
    print(f"bench_motion{' (quick)' if args.quick else ''}: 100-point trajectory, 100 Hz set-points, best of {rounds}")
    for mech in (SSTMechanism(), RRRMechanism()):
        n_samples, rows = measure(mech, limits, rounds)
        ik = rows["IK alone (batched, the path's samples)"]
        print(f"  {mech.name}: {n_samples} path samples")
        for name, ms in rows.items():
            target = "" if name.startswith("IK") else f"  (target <= {TARGET_MS:g} ms)"
            print(f"    {name:42s} {ms:8.2f} ms  {ms / ik:6.1f} x IK{target}")
            if target and ms > TARGET_MS:
                missed.append(f"{mech.name} {name}")
        us = servo_tick_us(mech, max(rounds, 21))  # 200 ticks a round: 21 rounds are cheap and steadier
        solve, tick = us["solve"], us["tick"]
        print(f"    {'one per-pose IK (Mechanism.solve)':42s} {solve:8.1f} us")
        print(f"    {'servo tick (TwistServo.tick)':42s} {tick:8.1f} us  {tick / solve:6.1f} x solve"
              f"  (target <= {TARGET_TICK_US:g} us; Ruckig's step {us['ruckig']:.1f} us of it)")
        print(f"    {'servo tick, hard-stop check every tick':42s} {us['tick, hard-stop check on']:8.1f} us"
              f"  {us['tick, hard-stop check on'] / solve:6.1f} x solve  (in the KCI band only)")
        if tick > TARGET_TICK_US:
            missed.append(f"{mech.name} servo tick")
    if missed and not args.quick:
        print("bench_motion: missed:", ", ".join(missed))
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
