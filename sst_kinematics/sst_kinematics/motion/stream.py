"""The set-point stream a node sends at the drive rate: a plan's samples, after a jerk-limited stop if it pre-empts.

A new trajectory that arrives while the set-point moves does not jump: the stream first brakes the current
motion to rest (:func:`~.braking.braking_samples`, Ruckig), the new plan is checked and timed from that rest
pose (its orientation by the mechanism's FK), and its samples follow the braking ones. If the new plan is
refused nothing changes. :func:`stop_stream` is the same stop alone (a path-tolerance abort, a step target
pre-empting a trajectory). :func:`step_stream` is a step target with ``interpolate``: a two-point rest-to-rest
move along the geodesic, checked and timed by the same planner. No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..drive.limits import ActuatorLimits
from ..mechanism import Mechanism, continuous_joints
from .braking import braking_samples
from .plan import MotionPlan, plan_trajectory
from .waypoints import TrajectoryError, Waypoints

Quat = tuple[float, float, float, float]


@dataclass
class SetpointStream:
    """Set-points q, qd, qdd (m, 3) every 1 / rate_hz s; the plan's sample j is stream sample ``first`` + j.

    Attributes:
        plan: the plan streamed after the stop (None for a stop alone).
        first: index of the plan's first sample (the number of braking samples before it).
        rest: (x, y, z, w) orientation where the braking ends (the plan's start), or None if there is none.
        k: the next sample to send.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    plan: MotionPlan | None
    first: int
    rest: Quat | None
    k: int = 0

    @property
    def done(self) -> bool:
        return self.k >= len(self.q)

    def plan_index(self, k: int) -> int | None:
        """The plan's sample index of stream sample k, or None while braking (or for a stop alone)."""
        return k - self.first if self.plan is not None and k >= self.first else None

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(q, qd, qdd) of the last sample sent, or None before the first."""
        return None if self.k == 0 else (self.q[self.k - 1], self.qd[self.k - 1], self.qdd[self.k - 1])


def stop_stream(mechanism: Mechanism, state: tuple[np.ndarray, np.ndarray, np.ndarray], warm: Quat,
                limits: ActuatorLimits, rate_hz: float) -> SetpointStream:
    """The jerk-limited stop from ``state`` (q, qd, qdd); ``rest`` its end orientation (FK warm-started at ``warm``)."""
    q, qd, qdd = braking_samples(*state, limits, rate_hz)
    fk = mechanism.fk_pose(q[-1].tolist(), warm, state[0].tolist())
    return SetpointStream(q, qd, qdd, None, len(q), fk.quaternion if fk.converged else None)


def step_stream(mechanism: Mechanism, target: Quat, limits: ActuatorLimits, *, rate_hz: float, min_kci: float,
                commanded: Quat, state: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                max_angular_velocity: float | None = None) -> SetpointStream:
    """A step target (x, y, z, w, unit) as a rest-to-rest move: the geodesic from the set-point ``commanded`` (or,
    while it moves with ``state``, from where the jerk-limited stop ends) to ``target``, checked as every trajectory
    is (:func:`~.joint_path.joint_path`) and timed by the time-optimal law under ``limits`` (TOPP-RA), its tool
    angular rate capped at ``max_angular_velocity`` rad/s (None: no cap). Raises
    :class:`~.waypoints.TrajectoryError` (nothing changes then)."""
    wp = Waypoints(np.array([target], dtype=float), np.array([1.0]))  # a time > 0: the move starts at the set-point
    return trajectory_stream(mechanism, wp, limits, rate_hz=rate_hz, min_kci=min_kci, retime=True,
                             commanded=commanded, state=state, max_path_rate=max_angular_velocity)


def trajectory_stream(mechanism: Mechanism, waypoints: Waypoints, limits: ActuatorLimits, *, rate_hz: float,
                      min_kci: float, retime: bool, commanded: Quat,
                      state: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                      max_path_rate: float | None = None) -> SetpointStream:
    """The stream of a new trajectory from the set-point ``commanded`` moving with ``state`` (None or at rest: no
    braking); ``max_path_rate`` as :func:`~.plan.plan_trajectory`'s. Raises :class:`~.waypoints.TrajectoryError`
    (nothing changes then)."""
    moving = state is not None and (np.any(state[1] != 0.0) or np.any(state[2] != 0.0))
    if moving:
        stop = stop_stream(mechanism, state, commanded, limits, rate_hz)
        if stop.rest is None:
            raise TrajectoryError("preempt_failed", "the orientation where the running motion stops is unknown"
                                  " (FK did not converge)")
        start = stop.rest
    else:
        start = commanded
    plan = plan_trajectory(mechanism, waypoints, limits, rate_hz=rate_hz, min_kci=min_kci, retime=retime,
                           start=np.array(start), max_path_rate=max_path_rate)
    if not moving:
        return SetpointStream(plan.q, plan.qd, plan.qdd, plan, 0, start)
    # continuous joints: the plan's branch of each angle nearest where the braking ends
    cont = continuous_joints(mechanism.limits())
    shift = np.where(cont, 2.0 * np.pi * np.round((stop.q[-1] - plan.q[0]) / (2.0 * np.pi)), 0.0)
    return SetpointStream(np.vstack([stop.q, plan.q + shift]), np.vstack([stop.qd, plan.qd]),
                          np.vstack([stop.qdd, plan.qdd]), plan, len(stop.q), start)
