"""Simulated position-controlled servo drives (one per actuator), pure numpy.

Each axis follows its position command with a second-order response

    a = omega_n^2 (q_cmd - q) - 2 zeta omega_n qd,

its acceleration clipped to +-``max_acceleration`` (rad/s^2) and its velocity to
+-``max_velocity`` (rad/s), integrated semi-implicitly in sub-steps of at most
``max_substep`` s, and stopped dead at the hard stops (the strokes, rad). The
encoder reads the position with optional seeded Gaussian noise and quantises it
to ``encoder_resolution`` rad. Faults for tests: a stalled axis (mechanically
blocked: it does not move, the drive saturates at ``max_effort``) and an encoder
drop-out (no reading; the drive brakes that axis until the encoder returns).
Effort is inertia x acceleration (N m), saturated at ``max_effort``.

Shapes: every per-axis array is (n,), n = number of axes (3 for the SST).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class ServoParams:
    """Drive parameters (SI units: rad, s, N m, kg m^2).

    Attributes:
        natural_frequency: omega_n in rad/s (> 0) of the closed position loop.
        damping: zeta (> 0); 1 is critically damped.
        max_velocity: rad/s (> 0).
        max_acceleration: rad/s^2 (> 0).
        inertia: reflected inertia in kg m^2 (>= 0), for the effort.
        max_effort: N m (> 0), the drive's torque limit (reported when stalled).
        encoder_resolution: rad per count (>= 0; 0 = no quantisation).
        noise_std: encoder noise standard deviation in rad (>= 0).
        max_substep: largest integration step in s (> 0).
    """

    natural_frequency: float = 60.0
    damping: float = 1.0
    max_velocity: float = 3.0
    max_acceleration: float = 60.0
    inertia: float = 0.01
    max_effort: float = 5.0
    encoder_resolution: float = 2.0 * np.pi / 2**20
    noise_std: float = 0.0
    max_substep: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("natural_frequency", "damping", "max_velocity", "max_acceleration", "max_effort", "max_substep"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"servo {name} must be finite and > 0, got {value!r}")
        for name in ("inertia", "encoder_resolution", "noise_std"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"servo {name} must be finite and >= 0, got {value!r}")


class ServoModel:
    """n servo axes between hard stops ``lower``..``upper`` (rad), starting at rest at ``initial``.

    Args:
        params: the drive parameters.
        lower, upper: (n,) hard stops in rad (lower <= upper).
        initial: (n,) start position in rad (clipped to the stops).
        seed: seed of the encoder-noise generator (a run is reproducible).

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
        self.params = params
        self.lower = lower
        self.upper = upper
        n = lower.size
        self.position = np.clip(initial, lower, upper)
        self.velocity = np.zeros(n)
        self.acceleration = np.zeros(n)
        self.effort = np.zeros(n)
        self.command = self.position.copy()
        self.stalled = np.zeros(n, dtype=bool)
        self.dropout = np.zeros(n, dtype=bool)
        self.at_stop = np.zeros(n, dtype=bool)
        self.time = 0.0
        self._rng = np.random.default_rng(seed)

    @property
    def n(self) -> int:
        """Number of axes."""
        return self.position.size

    def set_command(self, command: ArrayLike) -> None:
        """Set the (n,) position set-point in rad (finite); held until the next one."""
        command = np.asarray(command, dtype=float).reshape(-1)
        if command.shape != (self.n,) or not np.all(np.isfinite(command)):
            raise ValueError(f"command must be {self.n} finite angles in rad")
        self.command = command.copy()

    def set_faults(self, stalled: ArrayLike | None = None, dropout: ArrayLike | None = None) -> None:
        """Inject or clear faults: (n,) bool masks of stalled axes and encoder drop-outs."""
        if stalled is not None:
            self.stalled = np.asarray(stalled, dtype=bool).reshape(self.n).copy()
        if dropout is not None:
            self.dropout = np.asarray(dropout, dtype=bool).reshape(self.n).copy()

    def step(self, dt: float) -> None:
        """Advance the model by ``dt`` s (>= 0) in equal sub-steps of at most ``max_substep``."""
        if not np.isfinite(dt) or dt < 0.0:
            raise ValueError(f"time step must be finite and >= 0 s, got {dt!r}")
        if dt == 0.0:
            return
        k = int(np.ceil(dt / self.params.max_substep))
        h = dt / k
        for _ in range(k):
            self._substep(h)
        self.time += dt

    def _substep(self, h: float) -> None:
        p = self.params
        wn, z = p.natural_frequency, p.damping
        q, qd = self.position, self.velocity
        demand = wn * wn * (self.command - q) - 2.0 * z * wn * qd
        a = np.clip(demand, -p.max_acceleration, p.max_acceleration)
        qd_new = np.clip(qd + a * h, -p.max_velocity, p.max_velocity)
        held = self.stalled | self.dropout
        qd_new = np.where(held, 0.0, qd_new)
        q_new = q + qd_new * h
        below, above = q_new <= self.lower, q_new >= self.upper
        self.at_stop = (below & (qd_new <= 0.0)) | (above & (qd_new >= 0.0))
        q_new = np.clip(q_new, self.lower, self.upper)
        qd_new = np.where(self.at_stop, 0.0, qd_new)
        self.acceleration = (qd_new - qd) / h
        effort = p.inertia * self.acceleration
        # Blocked axes (stall, or pushing into a hard stop) see the drive's full torque.
        pushing = (below & (demand < 0.0)) | (above & (demand > 0.0)) | (self.stalled & (demand != 0.0))
        effort = np.where(pushing, np.sign(demand) * p.max_effort, effort)
        self.effort = np.clip(effort, -p.max_effort, p.max_effort)
        self.position, self.velocity = q_new, qd_new

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Encoder reading: (position (n,) rad, quantised, with noise; valid (n,) bool, False on drop-out).

        Invalid entries hold NaN; callers must not publish them.
        """
        q = self.position
        if self.params.noise_std > 0.0:
            q = q + self._rng.normal(0.0, self.params.noise_std, size=self.n)
        res = self.params.encoder_resolution
        if res > 0.0:
            q = np.round(q / res) * res
        valid = ~self.dropout
        return np.where(valid, q, np.nan), valid

    @property
    def following_error(self) -> np.ndarray:
        """(n,) command - position in rad."""
        return self.command - self.position
