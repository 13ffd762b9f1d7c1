"""A planned motion: the path, its time law, sampled at the drive rate and checked against the actuator limits.

:func:`plan_trajectory` is the whole pre-check of a trajectory, in order: the geometry
(:func:`~.joint_path.joint_path`: every waypoint and every geodesic between them), the timing (the
waypoints' own, :func:`~.time_law.timed_law`, or with ``retime`` the time-optimal one,
:func:`~.retime.retimed_law`), then the set-points at the drive rate (:func:`sample_plan`) against the
joint limits and the actuator velocity and acceleration limits (:func:`check_limits`). q_dot and
q_ddot are the chain rule on the two splines (q_dot = q'(s) s_dot, q_ddot = q''(s) s_dot^2 +
q'(s) s_ddot), not differences of samples. Nothing here moves anything: a refusal is a
:class:`~.waypoints.TrajectoryError` naming the point or segment and why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..drive.limits import ActuatorLimits
from ..mechanism import STROKE_TOL, Mechanism, continuous_joints
from ..so3.quaternions import matrix_from_quaternion
from ..so3.rotvec import relative_rotvec_from_matrices
from .joint_path import PATH_STEP, JointPath, joint_path
from .retime import retimed_law
from .time_law import TimeLaw, timed_law
from .waypoints import TrajectoryError, Waypoints

START_TOLERANCE = 1e-3
"""rad: the largest angle between the current set-point and a first waypoint at time 0."""
STRETCH_MARGIN = 1.01
"""A retimed law whose samples exceed a limit is stretched by this much more than the excess (the samples move)."""
LIMIT_REASONS = ("velocity_limit", "acceleration_limit", "joint_limit")
"""The reasons a timing is refused (beside the geometric ones of :func:`~.joint_path.joint_path`)."""


@dataclass(frozen=True)
class MotionPlan:
    """The set-points of one trajectory, at the drive rate.

    Attributes:
        t: (k,) s from the start, 1 / rate_hz apart, the last exactly ``duration``.
        q, qd, qdd: (k, 3) joints rad, rad/s, rad/s^2.
        s: (k,) path parameter in rad.
        path: the geometric path; law: its time law.
        point_times: (n,) when the plan passes each waypoint of the path, s.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    s: np.ndarray
    path: JointPath
    law: TimeLaw
    point_times: np.ndarray

    @property
    def duration(self) -> float:
        return self.law.duration

    def progress(self, k: int) -> tuple[int, float, float]:
        """At sample k: (the waypoint last passed, path numbering; the fraction of the way to the next in [0, 1];
        the time left in s). At the last sample: (the last waypoint, 1.0, 0.0)."""
        sp = self.path.s_points
        seg = int(self.path.segment_of(self.s[k]))
        span = sp[seg + 1] - sp[seg] if seg + 1 < len(sp) else 0.0
        frac = 1.0 if span <= 0.0 else float(np.clip((self.s[k] - sp[seg]) / span, 0.0, 1.0))
        if k == len(self.t) - 1:
            seg, frac = len(sp) - 1, 1.0
        return seg, frac, float(self.duration - self.t[k])


def sample_plan(path: JointPath, law: TimeLaw, rate_hz: float) -> MotionPlan:
    """The plan of ``path`` under ``law`` sampled every 1 / ``rate_hz`` s (and at the end)."""
    n = int(np.floor(law.duration * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < law.duration:
        t = np.append(t, law.duration)
    s, sd, sdd = law.at(t), law.at(t, 1), law.at(t, 2)
    dq, ddq = path.at(s, 1), path.at(s, 2)
    qd = dq * sd[:, None]
    qdd = ddq * (sd * sd)[:, None] + dq * sdd[:, None]
    # when each waypoint is passed: s(t) is non-decreasing, so interpolate t over s on a fine grid
    tf = np.linspace(0.0, law.duration, max(2, 20 * n))
    point_times = np.interp(path.s_points, np.maximum.accumulate(law.at(tf)), tf)
    return MotionPlan(t=t, q=path.at(s), qd=qd, qdd=qdd, s=s, path=path, law=law, point_times=point_times)


def check_limits(plan: MotionPlan, mechanism: Mechanism, limits: ActuatorLimits, names: tuple[str, ...]) -> None:
    """Raise TrajectoryError ``joint_limit`` / ``velocity_limit`` / ``acceleration_limit`` for the first set-point
    of ``plan`` beyond the mechanism's joint limits or the actuator limits, naming the segment, joint (``names``)
    and numbers."""
    lim = np.asarray(mechanism.limits(), dtype=float)
    cont = continuous_joints(lim)
    outside = ~cont & ((plan.q < lim[:, 0] - STROKE_TOL) | (plan.q > lim[:, 1] + STROKE_TOL))
    v, a, _ = limits.arrays()
    for reason, bad, values, bound, unit in (
            ("joint_limit", outside, plan.q, None, "rad"),
            ("velocity_limit", np.abs(plan.qd) > v * (1.0 + 1e-9), plan.qd, v, "rad/s"),
            ("acceleration_limit", np.abs(plan.qdd) > a * (1.0 + 1e-9), plan.qdd, a, "rad/s^2")):
        if bad.any():
            k, i = np.unravel_index(int(np.argmax(bad)), bad.shape)
            seg = int(plan.path.segment_of(plan.s[k]))
            what = (f"{names[i]} = {values[k, i]:.6g} {unit} not in [{lim[i, 0]:.6g}, {lim[i, 1]:.6g}]"
                    if bound is None else f"{names[i]} needs {abs(values[k, i]):.4g} {unit} > limit {bound[i]:.4g}")
            raise TrajectoryError(reason, f"{plan.path.segment_name(seg)} at t = {plan.t[k]:.3f} s: {what}",
                                  segment=seg - plan.path.offset)


def _stretch_factor(plan: MotionPlan, limits: ActuatorLimits) -> float:
    """The smallest time stretch (>= 1) that brings the plan's velocities and accelerations within ``limits``."""
    v, a, _ = limits.arrays()
    rv = float((np.abs(plan.qd) / v).max(initial=0.0))
    ra = float((np.abs(plan.qdd) / a).max(initial=0.0))
    return max(1.0, rv, np.sqrt(ra))


def capped_law(law: TimeLaw, max_rate: float) -> TimeLaw:
    """``law`` stretched in time (:meth:`~.time_law.TimeLaw.stretched`) so that its path rate |s_dot| is at most
    ``max_rate`` rad/s (s is the geodesic angle: the tool's angular rate); unchanged if it already is. The
    stretch lowers every joint velocity and acceleration with it, so the limits still hold.
    Exact for the piecewise-quadratic laws of TOPP-RA: s_dot is linear between their breakpoints."""
    peak = float(np.abs(law.at(law.s.x, 1)).max(initial=0.0))
    return law.stretched(peak / max_rate) if peak > max_rate else law


def plan_trajectory(mechanism: Mechanism, waypoints: Waypoints, limits: ActuatorLimits, *, rate_hz: float,
                    min_kci: float = 0.0, retime: bool = False, start: np.ndarray | None = None,
                    step: float = PATH_STEP, max_path_rate: float | None = None) -> MotionPlan:
    """Check and plan a trajectory; raises :class:`~.waypoints.TrajectoryError` with the reason.

    Args:
        start: (4,) unit quaternion (x, y, z, w) of the current set-point, or None. With a first waypoint after
            time 0 the path starts there (its first segment runs from the set-point to point 0: the path's
            ``offset`` is 1, messages keep the user's numbering); at time 0 the first waypoint must be within
            :data:`START_TOLERANCE` of it. None: the trajectory starts at its first waypoint.
        rate_hz: the drive rate the plan is sampled at.
        retime: replace the waypoints' times by the time-optimal law under ``limits``.
        max_path_rate: with ``retime``, a cap in rad/s on the path rate s_dot (the tool's angular rate) besides the
            limits (:func:`capped_law`); None: none.
    """
    quats, times, offset = waypoints.quaternions, waypoints.times, 0
    if start is not None:
        start = np.asarray(start, dtype=float)
        if times[0] > 0.0:
            quats, times, offset = np.vstack([start, quats]), np.concatenate([[0.0], times]), 1
        else:
            gap = float(np.linalg.norm(relative_rotvec_from_matrices(matrix_from_quaternion(start),
                                                                     matrix_from_quaternion(quats[0]))))
            if gap > START_TOLERANCE:
                raise TrajectoryError("start_mismatch", f"point 0 at time 0 is {gap:.4g} rad from the current"
                                      f" set-point (tolerance {START_TOLERANCE:g} rad): give it a time > 0",
                                      point=0)
    else:
        times = times - times[0]
    path = joint_path(mechanism, quats, min_kci, step, offset)
    if retime:
        law = retimed_law(path, limits)
        plan = sample_plan(path, law, rate_hz)
        for _ in range(5):  # TOPP-RA imposes the limits on its grid only: stretch the rest within them
            factor = _stretch_factor(plan, limits)
            if factor <= 1.0:
                break
            law = law.stretched(factor * STRETCH_MARGIN)
            plan = sample_plan(path, law, rate_hz)
        if max_path_rate is not None:
            law = capped_law(law, max_path_rate)
            plan = sample_plan(path, law, rate_hz)
    else:
        plan = sample_plan(path, timed_law(times, path.s_points), rate_hz)
    names = tuple(f"{mechanism.joint_symbol}_{i + 1}" for i in range(3))
    check_limits(plan, mechanism, limits, names)
    return plan

