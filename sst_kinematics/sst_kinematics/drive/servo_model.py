"""Simulated position-controlled servo drives (one per actuator), pure numpy.

Each axis follows its position command with a second-order response

    a = omega_n^2 (q_cmd - q) - 2 zeta omega_n qd,

its acceleration clipped to +-``max_acceleration`` (rad/s^2) and its velocity to
+-``max_velocity`` (rad/s), each one value for every axis or one per axis, integrated semi-implicitly in sub-steps of at most
``max_substep`` s, and stopped dead at the hard stops (the strokes, rad). The
encoder reads the position with optional seeded Gaussian noise and quantises it
to ``encoder_resolution`` rad. Faults for tests: a stalled axis (mechanically
blocked: it does not move, the drive saturates at ``max_effort``) and an encoder
drop-out (no reading; the drive brakes that axis until the encoder returns).
Effort is inertia x acceleration (N m), saturated at ``max_effort``.

Shapes: every per-axis array is (n,), n = number of axes (3 for the SST).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .limits import DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_VELOCITY, ActuatorLimits


@dataclass(frozen=True)
class ServoParams:
    """Drive parameters (SI units: rad, s, N m, kg m^2).

    Attributes:
        natural_frequency: omega_n in rad/s (> 0) of the closed position loop.
        damping: zeta (> 0); 1 is critically damped.
        max_velocity: rad/s (> 0), one float for every axis or a tuple of one per axis; default
            :data:`~.limits.DEFAULT_MAX_VELOCITY` (the ``limits.max_velocity`` default, the planner's too).
        max_acceleration: rad/s^2 (> 0), likewise; default :data:`~.limits.DEFAULT_MAX_ACCELERATION`.
        inertia: reflected inertia in kg m^2 (>= 0), for the effort.
        max_effort: N m (> 0), the drive's torque limit (reported when stalled).
        encoder_resolution: rad per count (>= 0; 0 = no quantisation).
        noise_std: encoder noise standard deviation in rad (>= 0).
        max_substep: largest integration step in s (> 0).
    """

    natural_frequency: float = 60.0
    damping: float = 1.0
    max_velocity: float | tuple[float, ...] = DEFAULT_MAX_VELOCITY
    max_acceleration: float | tuple[float, ...] = DEFAULT_MAX_ACCELERATION
    inertia: float = 0.01
    max_effort: float = 5.0
    encoder_resolution: float = 2.0 * np.pi / 2**20
    noise_std: float = 0.0
    max_substep: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("max_velocity", "max_acceleration"):
            value = getattr(self, name)
            if isinstance(value, Sequence) or isinstance(value, np.ndarray):
                value = tuple(float(x) for x in value)
                if not value or not all(math.isfinite(x) and x > 0.0 for x in value):
                    raise ValueError(f"servo {name} must be finite and > 0 on every axis, got {list(value)!r}")
                object.__setattr__(self, name, value)
        for name in ("natural_frequency", "damping", "max_velocity", "max_acceleration", "max_effort", "max_substep"):
            value = getattr(self, name)
            if isinstance(value, tuple):
                continue
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"servo {name} must be finite and > 0, got {value!r}")
        for name in ("inertia", "encoder_resolution", "noise_std"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"servo {name} must be finite and >= 0, got {value!r}")

    def per_axis(self, name: str, n: int) -> list[float]:
        """``max_velocity`` or ``max_acceleration`` (``name``) as n floats, one per axis.

        Raises:
            ValueError: a per-axis tuple whose length is not n.
        """
        value = getattr(self, name)
        if isinstance(value, tuple):
            if len(value) != n:
                raise ValueError(f"servo {name} has {len(value)} values for {n} axes")
            return list(value)
        return [float(value)] * n

    def limits(self, jerk: float | None = None) -> ActuatorLimits:
        """These servos' velocity and acceleration limits as the planner's :class:`~.limits.ActuatorLimits`
        (three axes; ``jerk`` rad/s^3 on each, default the limits' own)."""
        v, a = tuple(self.per_axis("max_velocity", 3)), tuple(self.per_axis("max_acceleration", 3))
        if jerk is None:
            return ActuatorLimits(velocity=v, acceleration=a)  # type: ignore[arg-type]
        return ActuatorLimits(v, a, (jerk,) * 3)  # type: ignore[arg-type]


class ServoModel:
    """n servo axes between hard stops ``lower``..``upper`` (rad), starting at rest at ``initial``.

    Args:
        params: the drive parameters.
        lower, upper: (n,) hard stops in rad (lower <= upper).
        initial: (n,) start position in rad (clipped to the stops).
        seed: seed of the encoder-noise generator (a run is reproducible).

    The state is kept as Python floats and stepped with scalar arithmetic; the attributes below
    return fresh (n,) arrays.

    Raises:
        ValueError: for mismatched shapes, NaN/Inf or lower > upper.
    """

    def __init__(self, params: ServoParams, lower: ArrayLike, upper: ArrayLike, initial: ArrayLike,
                 seed: int = 0) -> None:
        lower = np.asarray(lower, dtype=float).reshape(-1)
        upper = np.asarray(upper, dtype=float).reshape(-1)
        initial = np.asarray(initial, dtype=float).reshape(-1)
        if not (lower.shape == upper.shape == initial.shape):
            raise ValueError(f"lower, upper and initial must have one shape, got {lower.shape}, {upper.shape},"
                             f" {initial.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(np.isfinite(initial))):
            raise ValueError("hard stops and initial position must be finite")
        if np.any(lower > upper):
            raise ValueError("each lower hard stop must be <= its upper one")
        n = lower.size
        self._n = n
        self.params = params
        self._lo = lower.tolist()
        self._hi = upper.tolist()
        self._q = np.clip(initial, lower, upper).tolist()
        self._qd = [0.0] * n
        self._acc = [0.0] * n
        self._eff = [0.0] * n
        self._cmd = list(self._q)
        self._stalled = [False] * n
        self._dropout = [False] * n
        self._stop = [False] * n
        self.time = 0.0
        self._rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------ state as arrays
    @property
    def params(self) -> ServoParams:
        """The drive parameters (settable: the per-axis limits are taken from it at once)."""
        return self._params

    @params.setter
    def params(self, value: ServoParams) -> None:
        vmax, amax = value.per_axis("max_velocity", self._n), value.per_axis("max_acceleration", self._n)
        self._params, self._vmax, self._amax = value, vmax, amax

    @property
    def n(self) -> int:
        """Number of axes."""
        return self._n

    position = property(lambda self: np.array(self._q), doc="(n,) position in rad")
    velocity = property(lambda self: np.array(self._qd), doc="(n,) velocity in rad/s")
    acceleration = property(lambda self: np.array(self._acc), doc="(n,) acceleration in rad/s^2")
    effort = property(lambda self: np.array(self._eff), doc="(n,) effort in N m")
    command = property(lambda self: np.array(self._cmd), doc="(n,) position set-point in rad")
    stalled = property(lambda self: np.array(self._stalled), doc="(n,) bool, stall injected")
    dropout = property(lambda self: np.array(self._dropout), doc="(n,) bool, encoder drop-out injected")
    at_stop = property(lambda self: np.array(self._stop), doc="(n,) bool, resting against a hard stop")

    @property
    def lower(self) -> np.ndarray:
        """(n,) lower hard stops in rad."""
        return np.array(self._lo)

    @lower.setter
    def lower(self, value: ArrayLike) -> None:
        self._lo = np.asarray(value, dtype=float).reshape(self._n).tolist()

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper hard stops in rad."""
        return np.array(self._hi)

    @upper.setter
    def upper(self, value: ArrayLike) -> None:
        self._hi = np.asarray(value, dtype=float).reshape(self._n).tolist()

    @property
    def following_error(self) -> np.ndarray:
        """(n,) command - position in rad."""
        return np.array(self._cmd) - np.array(self._q)

    # ------------------------------------------------------------------ inputs
    def set_command(self, command: ArrayLike) -> None:
        """Set the (n,) position set-point in rad (finite); held until the next one."""
        if type(command) is tuple or type(command) is list:  # plain floats (the drive's hot path)
            cmd = [float(x) for x in command]
        else:
            cmd = np.asarray(command, dtype=float).reshape(-1).tolist()
        if len(cmd) != self._n or not all(math.isfinite(x) for x in cmd):
            raise ValueError(f"command must be {self._n} finite angles in rad")
        self._cmd = cmd

    def hold(self) -> None:
        """Stop dead where the axes are and hold there: set-point = position, velocity, acceleration and effort 0
        (a drive disabled with its brakes on; what the lifecycle's deactivate does)."""
        self._cmd = list(self._q)
        self._qd = [0.0] * self._n
        self._acc = [0.0] * self._n
        self._eff = [0.0] * self._n

    def set_faults(self, stalled: ArrayLike | None = None, dropout: ArrayLike | None = None) -> None:
        """Inject or clear faults: (n,) bool masks of stalled axes and encoder drop-outs."""
        if stalled is not None:
            self._stalled = np.asarray(stalled, dtype=bool).reshape(self._n).tolist()
        if dropout is not None:
            self._dropout = np.asarray(dropout, dtype=bool).reshape(self._n).tolist()

    # ------------------------------------------------------------------ dynamics
    def step(self, dt: float) -> None:
        """Advance the model by ``dt`` s (>= 0) in equal sub-steps of at most ``max_substep``."""
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"time step must be finite and >= 0 s, got {dt!r}")
        if dt == 0.0:
            return
        k = math.ceil(dt / self.params.max_substep)
        h = dt / k
        for _ in range(k):
            self._substep(h)
        self.time += dt

    def _substep(self, h: float) -> None:
        p = self.params
        wn = p.natural_frequency
        k_p, k_d = wn * wn, 2.0 * p.damping * wn
        emax, inertia = p.max_effort, p.inertia
        for i in range(self._n):
            amax, vmax = self._amax[i], self._vmax[i]
            q, qd = self._q[i], self._qd[i]
            demand = k_p * (self._cmd[i] - q) - k_d * qd
            a = amax if demand > amax else (-amax if demand < -amax else demand)
            v = qd + a * h
            v = vmax if v > vmax else (-vmax if v < -vmax else v)
            if self._stalled[i] or self._dropout[i]:
                v = 0.0
            q_new = q + v * h
            lo, hi = self._lo[i], self._hi[i]
            below, above = q_new <= lo, q_new >= hi
            stop = (below and v <= 0.0) or (above and v >= 0.0)
            q_new = lo if q_new < lo else (hi if q_new > hi else q_new)
            if stop:
                v = 0.0
            acc = (v - qd) / h
            effort = inertia * acc
            # Blocked axes (stall, or pushing into a hard stop) see the drive's full torque.
            if (below and demand < 0.0) or (above and demand > 0.0) or (self._stalled[i] and demand != 0.0):
                effort = math.copysign(emax, demand)
            effort = emax if effort > emax else (-emax if effort < -emax else effort)
            self._q[i], self._qd[i], self._acc[i], self._eff[i], self._stop[i] = q_new, v, acc, effort, stop

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Encoder reading: (position (n,) rad, quantised, with noise; valid (n,) bool, False on drop-out).

        Invalid entries hold NaN; callers must not publish them.
        """
        valid = ~np.array(self._dropout)
        return np.where(valid, np.array(self._read()), np.nan), valid

    def velocity_effort(self) -> tuple[list[float], list[float]]:
        """(velocity rad/s, effort N m) as plain float lists (copies)."""
        return list(self._qd), list(self._eff)

    def reading(self) -> list[float] | None:
        """:meth:`measure` on plain floats for the drive's publish path: the positions in rad, or None
        if any encoder is out (a drive publishes all axes or none)."""
        q = self._read()  # (the noise is drawn either way: one draw per reading, as measure())
        return None if any(self._dropout) else q

    def _read(self) -> list[float]:
        q = self._q
        if self.params.noise_std > 0.0:
            q = [a + b for a, b in zip(q, self._rng.normal(0.0, self.params.noise_std, size=self._n).tolist())]
        res = self.params.encoder_resolution
        if res > 0.0:
            return [round(a / res) * res for a in q]
        return list(q)
