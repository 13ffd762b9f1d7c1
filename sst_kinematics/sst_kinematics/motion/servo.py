"""Velocity servoing: an angular-velocity command integrated into a jerk-limited set-point stream (no rclpy).

Each tick of 1 / rate_hz s (:meth:`TwistServo.tick`), in the spirit of MoveIt Servo:

1. the commanded angular velocity omega (rad/s, base frame; zero once ``timeout`` s pass without a command);
2. scaled by the conditioning (:func:`kci_scale`), from the KCI of the set-point one step ahead along omega:
   1 at or above ``soft_kci``, falling smoothly (smoothstep) to ``min_scale`` just above ``hard_kci``, 0 at or
   below it; a command that raises the KCI is not scaled (the way out of a badly conditioned pose stays open).
   The floor lets the set-point reach hard_kci in finite time (a scale that vanished there would make it creep
   toward hard_kci for ever); step 7 stops it there;
3. the joint velocity it needs, q_dot = J^-1 omega (omega = J q_dot), as the IK difference over the step,
   (IK(Exp(omega dt) R) - q) / dt on the mechanism's per-pose path (the same solve gives the KCI ahead);
   a pose ahead that the mechanism refuses for its reach (a stroke) is left to step 5;
4. one step of Ruckig (velocity interface) toward that q_dot under the actuator velocity, acceleration and
   jerk limits, from the stream's (q, q_dot, q_ddot): the set-points are jerk-limited in joint space;
5. the stroke limits: if a jerk-limited stop from the new state would end beyond a stroke
   (:func:`~.braking.braking_samples`' end), the step brakes instead (target q_dot = 0): by induction the
   set-point never passes a stroke, so it stops at it without overshoot;
6. the set-point's orientation and KCI by one call of the mechanism's FK (``fk_pose(..., kci=True)``),
   warm-started at the orientation the step predicts: the part lambda of the joint step along the step to
   the pose ahead turns the set-point by about Exp(lambda omega dt), one Newton iteration away;
7. the hard stop, the KCI's twin of step 5: in the band (set-point KCI < soft_kci) and moving toward a lower
   KCI, if the new set-point's KCI or that of the pose where a jerk-limited stop from the new state ends (its
   FK) is below hard_kci, the step brakes instead. The braking step follows the stop of the previous state,
   which ended at or above hard_kci, so no set-point goes below hard_kci and the servo comes to rest at the
   threshold (at most one look-ahead step, |omega| dt, short of it: where step 2's scale reaches 0), without
   a velocity jump. It then holds ("hard_kci") while the command would lower the KCI; a command that raises
   it moves at once.

A set-point whose pose the mechanism refuses (FK fails, unreachable) is never sent: the servo brakes instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

from ..drive.limits import ActuatorLimits
from ..mechanism import STROKE_TOL, Mechanism, PoseFK, continuous_joints
from ..so3.array_ns import SCALAR
from ..so3.quaternions import quaternion_multiply
from ..so3.rotvec import quaternion_from_rotvec
from .braking import stop_position

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
_ZERO: Vec3 = (0.0, 0.0, 0.0)
_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    """An angle difference the short way round, in [-pi, pi] (finite: NaN and inf are kept)."""
    return math.remainder(a, _TWO_PI) if math.isfinite(a) else a


@dataclass(frozen=True)
class ServoSettings:
    """``soft_kci`` > ``hard_kci`` >= 0: the conditioning band; ``timeout`` s without a command -> brake to rest;
    ``max_angular_velocity`` rad/s: the largest |omega| taken (larger commands are refused as absurd);
    ``min_scale`` in (0, 1]: the speed scale just above ``hard_kci`` (:func:`kci_scale`), so the set-point reaches
    hard_kci in finite time and brakes there instead of creeping toward it."""

    soft_kci: float = 0.15
    hard_kci: float = 0.05
    timeout: float = 0.2
    max_angular_velocity: float = 5.0
    min_scale: float = 0.1

    def __post_init__(self) -> None:
        if not (0.0 <= self.hard_kci < self.soft_kci <= 1.0):
            raise ValueError(f"need 0 <= hard_kci < soft_kci <= 1, got {self.hard_kci}, {self.soft_kci}")
        if not (0.0 < self.min_scale <= 1.0):
            raise ValueError(f"need 0 < min_scale <= 1, got {self.min_scale}")
        if not (self.timeout > 0.0 and self.max_angular_velocity > 0.0):
            raise ValueError("timeout and max_angular_velocity must be > 0")


def check_twist(omega: np.ndarray, settings: ServoSettings) -> tuple[str, str] | None:
    """(reason, message) if the angular velocity (3,) rad/s is unusable (``nan``, ``absurd_magnitude``), else None."""
    if not np.all(np.isfinite(omega)):
        return "nan", f"twist has a NaN or Inf component: {omega.tolist()}"
    norm = float(np.linalg.norm(omega))
    if norm > settings.max_angular_velocity:
        return "absurd_magnitude", (f"|omega| = {norm:.4g} rad/s > max_angular_velocity"
                                    f" {settings.max_angular_velocity:g} rad/s")
    return None


def kci_scale(kci_now: float, kci_next: float, settings: ServoSettings) -> float:
    """The speed scale in [0, 1]: 1 if the step raises the KCI; else 0 if ``kci_next`` <= hard_kci, 1 at or above
    soft_kci and min_scale + (1 - min_scale) smoothstep(x) in between, x = (kci_next - hard_kci) / (soft_kci -
    hard_kci) (C1 at soft_kci; at hard_kci the servo's brake, step 7, takes over from min_scale)."""
    if kci_next >= kci_now:
        return 1.0
    x = (kci_next - settings.hard_kci) / (settings.soft_kci - settings.hard_kci)
    if x <= 0.0:
        return 0.0
    x = min(1.0, x)
    return settings.min_scale + (1.0 - settings.min_scale) * x * x * (3.0 - 2.0 * x)


class TwistServo:
    """The servo state: set-point joints ``q``, ``qd``, ``qdd`` (3,) and orientation ``quaternion``.

    Args:
        mechanism: the device; limits: the actuator limits; settings: :class:`ServoSettings`; rate_hz: tick rate.
        joints: (3,) the current set-point's joints, rad, at rest; quaternion: its orientation (x, y, z, w).

    The state is kept on floats (3-tuples; :attr:`q`, :attr:`qd`, :attr:`qdd` hand out arrays): a tick is a few
    dozen float operations around one per-pose solve, one Ruckig step and one FK (module docstring).
    """

    def __init__(self, mechanism: Mechanism, limits: ActuatorLimits, settings: ServoSettings, rate_hz: float,
                 joints: np.ndarray, quaternion: Quat) -> None:
        self.mechanism, self.limits, self.settings = mechanism, limits, settings
        self.dt = 1.0 / rate_hz
        self.rate_hz = rate_hz
        self._q: Vec3 = tuple(float(x) for x in joints)  # type: ignore[assignment]
        self._qd: Vec3 = _ZERO
        self._qdd: Vec3 = _ZERO
        self.quaternion: Quat = tuple(float(x) for x in quaternion)  # type: ignore[assignment]
        lim = np.asarray(mechanism.limits(), dtype=float)
        cont = continuous_joints(lim)
        self._cont = tuple(bool(c) for c in cont)
        self._any_cont = any(self._cont)
        self._lo = tuple(-math.inf if c else float(x) for c, x in zip(cont, lim[:, 0]))
        self._hi = tuple(math.inf if c else float(x) for c, x in zip(cont, lim[:, 1]))
        self._omega: Vec3 = _ZERO
        self._last_command = -math.inf
        self.scale = 1.0
        self.kci = float(mechanism.solve(self.quaternion, unit=True).kci)
        self.held = ""  # why the last tick braked ("", "timeout", "stroke", "hard_kci", "pose")
        self._hard = False  # stopped at hard_kci: held until a command raises the KCI
        v, a, j = limits.arrays()
        self._vmax = tuple(float(x) for x in v)
        self._amax = tuple(float(x) for x in a)
        self._jmax = tuple(float(x) for x in j)
        self._otg = Ruckig(3, self.dt)
        self._inp = InputParameter(3)
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.max_velocity, self._inp.max_acceleration, self._inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
        self._inp.target_acceleration = [0.0, 0.0, 0.0]
        self._out = OutputParameter(3)

    @property
    def q(self) -> np.ndarray:
        """(3,) the set-point's joints, rad."""
        return np.array(self._q)

    @property
    def qd(self) -> np.ndarray:
        """(3,) its joint velocity, rad/s."""
        return np.array(self._qd)

    @property
    def qdd(self) -> np.ndarray:
        """(3,) its joint acceleration, rad/s^2."""
        return np.array(self._qdd)

    @property
    def omega(self) -> np.ndarray:
        """(3,) the last command, rad/s, base frame."""
        return np.array(self._omega)

    def command(self, omega_base: np.ndarray, now: float) -> None:
        """Take a validated angular velocity (3,) rad/s in the base frame at time ``now`` s."""
        self._omega = tuple(float(x) for x in omega_base)  # type: ignore[assignment]
        self._last_command = now

    @property
    def at_rest(self) -> bool:
        """The set-point stands still (|q_dot| <= 1e-9 rad/s, |q_ddot| <= 1e-6 rad/s^2: Ruckig's rounding)."""
        return all(abs(x) <= 1e-9 for x in self._qd) and all(abs(x) <= 1e-6 for x in self._qdd)

    def _step(self, target_qd: Vec3) -> tuple[Vec3, Vec3, Vec3]:
        """One Ruckig step (velocity interface) from the set-point toward ``target_qd``."""
        inp, out = self._inp, self._out
        inp.current_position, inp.current_velocity, inp.current_acceleration = self._q, self._qd, self._qdd
        inp.target_velocity = target_qd
        result = self._otg.update(inp, out)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig: {result}")
        return tuple(out.new_position), tuple(out.new_velocity), tuple(out.new_acceleration)  # type: ignore

    def _stop_inside(self, q: Vec3, qd: Vec3, qdd: Vec3) -> bool:
        """A jerk-limited stop from (q, qd, qdd) ends within the strokes (step 5)."""
        lo, hi = self._lo, self._hi
        if qd == _ZERO and qdd == _ZERO:
            return all(lo[i] - STROKE_TOL <= q[i] <= hi[i] + STROKE_TOL for i in range(3))
        # a bound on each joint's stopping distance: speed at most v_peak = |v| + a^2 / 2j on the way, for at most
        # T = |a| / j + v_peak / A + A / j; Ruckig's exact stop only when a stroke lies within v_peak T
        for i in range(3):
            a_max, j_max, a = self._amax[i], self._jmax[i], qdd[i]
            v_peak = abs(qd[i]) + a * a / (2.0 * j_max)
            reach = v_peak * (abs(a) / j_max + v_peak / a_max + a_max / j_max)
            if not (q[i] - reach >= lo[i] and q[i] + reach <= hi[i]):
                break
        else:
            return True
        end = self._stop_end(q, qd, qdd)
        return all(lo[i] - STROKE_TOL <= end[i] <= hi[i] + STROKE_TOL for i in range(3))

    def _stop_end(self, q: Vec3, qd: Vec3, qdd: Vec3) -> np.ndarray:
        return stop_position(np.array(q), np.array(qd), np.array(qdd), self.limits)

    def _stop_kci(self, q: Vec3, qd: Vec3, qdd: Vec3, quaternion: Quat) -> float:
        """The KCI where a jerk-limited stop from (q, qd, qdd) (orientation ``quaternion``) ends (step 7); 0 if the
        mechanism has no pose there."""
        end = self._stop_end(q, qd, qdd)
        if not np.all(np.isfinite(end)):
            return 0.0
        fk = self.mechanism.fk_pose(end.tolist(), quaternion, q, kci=True)
        return fk.kci if fk.converged else 0.0

    def _set_point(self, q: Vec3, dq_ahead: Vec3) -> PoseFK:
        """The new set-point's pose and KCI by the FK warm-started at the orientation predicted from this tick's
        look-ahead (step 6): the part lambda of the joint step along the step to the pose ahead, dq_ahead (rad),
        turns the set-point by about Exp(lambda omega dt)."""
        q0 = self._q
        d0, d1, d2 = q[0] - q0[0], q[1] - q0[1], q[2] - q0[2]
        a0, a1, a2 = dq_ahead
        n = a0 * a0 + a1 * a1 + a2 * a2
        h = self.dt * (d0 * a0 + d1 * a1 + d2 * a2) / n if n > 0.0 else 0.0
        w = self._omega
        warm = quaternion_multiply(quaternion_from_rotvec(SCALAR, w[0] * h, w[1] * h, w[2] * h), self.quaternion)
        return self.mechanism.fk_pose(q, warm, q0, kci=True)

    def _pose(self, q: Vec3, warm: Quat) -> PoseFK:
        """FK of the joints q from ``warm`` (the set-point's joints: the continuation's start), with its KCI."""
        return self.mechanism.fk_pose(q, warm, self._q, kci=True)

    def tick(self, now: float) -> None:
        """Advance the set-point by one step (see the module docstring)."""
        st = self.settings
        omega = self._omega if now - self._last_command <= st.timeout else _ZERO
        commanded = omega != _ZERO
        self.held = "" if commanded else ("timeout" if self._omega != _ZERO else "")
        target = _ZERO
        h = self.dt
        dq_ahead = None
        if commanded:
            wx, wy, wz = omega[0] * h, omega[1] * h, omega[2] * h
            ahead = quaternion_multiply(quaternion_from_rotvec(SCALAR, wx, wy, wz), self.quaternion)
            sol = self.mechanism.solve(ahead, unit=True)
            (j0, j1, j2), (q0, q1, q2) = sol.joints, self._q
            d0, d1, d2 = j0 - q0, j1 - q1, j2 - q2
            if self._any_cont:  # a continuous joint the short way round
                c0, c1, c2 = self._cont
                d0, d1, d2 = (_wrap(d0) if c0 else d0), (_wrap(d1) if c1 else d1), (_wrap(d2) if c2 else d2)
            if sol.reason and not (math.isfinite(d0) and math.isfinite(d1) and math.isfinite(d2)):
                self.held = "pose"  # no joints ahead at all (a 3-RRR leg cannot close): brake
                d0 = d1 = d2 = 0.0
            else:
                dq_ahead = (d0, d1, d2)
                if not sol.reason or sol.reason == "low_kci":  # else the reach: left to the stroke check
                    if sol.kci >= self.kci:
                        self._hard = False  # a command that raises the KCI releases the hard stop
                    self.scale = sc = 0.0 if self._hard else kci_scale(self.kci, sol.kci, st)
                    if sc <= 0.0:
                        self.held = "hard_kci"
                    d0, d1, d2 = d0 * sc, d1 * sc, d2 * sc
            v0, v1, v2 = self._vmax  # keep the direction: the whole q_dot scaled into the limits
            f = 1.0 / (h * max(1.0, abs(d0) / (h * v0), abs(d1) / (h * v1), abs(d2) / (h * v2)))
            target = (d0 * f, d1 * f, d2 * f)
        q, qd, qdd = self._step(target)
        if not self._stop_inside(q, qd, qdd):
            self.held = "stroke"
            q, qd, qdd = self._step(_ZERO)
            target = _ZERO
        fk = self._pose(q, self.quaternion) if dq_ahead is None else self._set_point(q, dq_ahead)
        kci = fk.kci
        if fk.converged:
            if target != _ZERO and kci < st.soft_kci and kci < self.kci and (
                    kci < st.hard_kci or self._stop_kci(q, qd, qdd, fk.quaternion) < st.hard_kci):
                self.held, self._hard, self.scale = "hard_kci", True, 0.0  # step 7: brake now
                q, qd, qdd = self._step(_ZERO)
                fk = self._pose(q, self.quaternion)
                kci = fk.kci
        if not fk.converged:
            self.held = "pose"
            q, qd, qdd = self._step(_ZERO)
            fk = self._pose(q, self.quaternion)
            if not fk.converged:
                return
            kci = fk.kci
        self._q, self._qd, self._qdd = q, qd, qdd
        self.quaternion = fk.quaternion
        self.kci = kci
