"""The ``sim`` drive backend: three simulated servos (:class:`~.servo_model.ServoModel`) behind the drive interface.

The default drive. Its parameters are the ``servo.*`` model constants and the ``fault.*`` injections
(:data:`SIM_PARAMS`); its velocity and acceleration limits are the node's per-actuator ``limits.max_velocity``
/ ``limits.max_acceleration`` (:data:`~.limits.LIMIT_SPECS`, the planner's too: one definition). The servo
constants (but ``servo.seed``), the limits and the faults may change while configured. It starts at ``DriveAxes.start`` (the node's ``start_at_home`` / ``initial_position``).

Time: :meth:`SimBackend.read` integrates the model from the previous read to ``now`` (s, the node's
clock, taken to whole ns as the node has it), at most 1 s per call; the first read after :meth:`~SimBackend.activate`, and a read whose ``now``
went backwards (a simulation restarted, a bag looped), resynchronises without integrating.

Faults: an injected stall (``fault.stall``) or encoder drop-out (``fault.encoder_dropout``) is what a
real drive detects as a blocked axis or a lost encoder: the next ``activate``/``read`` raises
:class:`~.interface.DriveFault` ``stall`` / ``encoder_lost`` naming the axis. ``emergency_stop`` and
``deactivate`` stop the model dead (set-point = position, velocity 0); with ``torque_on_deactivate``
``release`` the set-point is dropped instead (the axes are unpowered; the model has no gravity, so they
rest where they stopped).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from sst_msgs_py.param_spec import ParamSpec

from .axes import DriveAxes
from .interface import AXIS_OK_AT_REST, AXIS_OK_MOVING, DriveFault, DriveReading, check_goals
from .limits import LIMIT_SPECS
from .servo_model import ServoModel, ServoParams

_DEFAULT = ServoParams()

SERVO_KEYS = ("natural_frequency", "damping", "inertia", "max_effort", "encoder_resolution", "noise_std")
"""The ``servo.<key>`` parameters that are :class:`ServoParams` fields (the limits are ``limits.*``)."""
LIMIT_KEYS = {"max_velocity": "limits.max_velocity", "max_acceleration": "limits.max_acceleration"}
"""The :class:`ServoParams` fields taken, per axis, from the node's ``limits.*`` parameters."""

SIM_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("servo.natural_frequency", _DEFAULT.natural_frequency, "sim: position-loop natural frequency, rad/s",
              lo=0.0, hi=10000.0, lo_open=True),
    ParamSpec("servo.damping", _DEFAULT.damping, "sim: position-loop damping ratio", lo=0.0, hi=100.0, lo_open=True),
    ParamSpec("servo.inertia", _DEFAULT.inertia, "sim: reflected inertia per axis, kg m^2", lo=0.0, hi=1000.0),
    ParamSpec("servo.max_effort", _DEFAULT.max_effort, "sim: torque limit per axis, N m", lo=0.0, hi=1e6,
              lo_open=True),
    ParamSpec("servo.encoder_resolution", _DEFAULT.encoder_resolution, "sim: encoder resolution, rad per count"
              " (0 = none)", lo=0.0, hi=0.1),
    ParamSpec("servo.noise_std", _DEFAULT.noise_std, "sim: encoder noise standard deviation, rad", lo=0.0, hi=0.1),
    ParamSpec("servo.seed", 0, "sim: seed of the encoder noise (read at configure)", lo=0, hi=2**31 - 1),
    ParamSpec("fault.stall", [False, False, False], "sim: inject a stall (axis blocked) per axis; the drive faults"
              " with reason stall", length=3),
    ParamSpec("fault.encoder_dropout", [False, False, False], "sim: inject an encoder drop-out per axis; the drive"
              " faults with reason encoder_lost", length=3),
)

SIM_LIVE = frozenset(s.name for s in SIM_PARAMS + LIMIT_SPECS) - {"servo.seed", "limits.max_jerk"}
"""The sim parameters (and the ``limits.*`` it reads) that take effect while configured (:meth:`SimBackend.update`)."""


def servo_params_from(values: Mapping[str, Any]) -> ServoParams:
    """ServoParams from the ``servo.*`` parameter values and the per-axis ``limits.max_velocity`` /
    ``limits.max_acceleration`` (their defaults where ``values`` has none). Raises ValueError for values that make
    none."""
    limits = {k: tuple(float(x) for x in values[name]) if name in values else getattr(_DEFAULT, k)
              for k, name in LIMIT_KEYS.items()}
    return ServoParams(**{k: float(values[f"servo.{k}"]) for k in SERVO_KEYS}, **limits)


def check_sim(values: Mapping[str, Any]) -> str | None:
    """Cross-parameter check of the sim parameters: the reason they make no :class:`ServoParams`, or None."""
    try:
        servo_params_from(values)
    except ValueError as exc:
        return str(exc)
    return None


class SimBackend:
    """The simulated drive (``name = "sim"``). ``values``: the :data:`SIM_PARAMS`, ``torque_on_deactivate`` and the
    ``limits.*`` (:data:`~.limits.LIMIT_SPECS`; their defaults if absent).

    Attributes:
        model: the :class:`ServoModel` while configured, else None.
        released: True after a deactivation with ``torque_on_deactivate`` ``release`` (until activated).
    """

    name = "sim"

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._values = dict(values)
        self._params = servo_params_from(values)
        self.model: ServoModel | None = None
        self.released = False
        self._axes: DriveAxes | None = None
        self._last: int | None = None  # ns of the previous read
        self._goal: list[float] | None = None  # the model's set-point as last written (None: changed since)
        self._faulted = False  # a fault injected
        self._cycles = 0

    # ------------------------------------------------------------------ the drive interface
    def configure(self, axes: DriveAxes) -> None:
        """Build the model at ``axes.start`` (else the middle of each range), at rest."""
        start = axes.start if axes.start is not None else np.where(axes.continuous, 0.0, 0.5 * (axes.lower
                                                                                                + axes.upper))
        self._axes = axes
        self.model = ServoModel(self._params, axes.lower, axes.upper, start, seed=int(self._values["servo.seed"]))
        self._apply_faults()

    def activate(self, now: float) -> DriveReading:
        """Hold where the axes are (the set-point is the position: nothing queued is replayed); the reading is
        the model's position without encoder noise (no draw of the noise generator)."""
        m = self._model()
        m.hold()
        self.released = False
        self._last = self._goal = None
        self._check_faults()
        return self._reading(m.position.tolist())

    def read(self, now: float) -> DriveReading:
        """Integrate to ``now`` (s) and read the encoders."""
        m = self._model()
        t = round(now * 1e9)  # ns: the node clock's own unit (exact on simulated time; ~0.2 us on the epoch)
        last = self._last
        if last is None or t < last:
            last = t  # first read, or time went backwards: resynchronise, do not integrate
        m.step(min((t - last) * 1e-9, 1.0))
        self._last = t
        self._cycles += 1
        self._check_faults()
        return self._reading(m.reading())

    def write(self, goals: Sequence[float]) -> None:
        """Set the model's set-point (rad); refuses a goal beyond the stops. (The goal written last cycle again, the
        node's steady state, is already the model's: nothing to do.)"""
        if goals == self._goal:
            return
        check_goals(self._axes, goals)
        self._model().set_command(goals)
        self._goal = list(goals)

    def deactivate(self) -> None:
        """Stop dead; hold (or, per ``torque_on_deactivate``, release) the axes."""
        if self.model is not None:
            self.model.hold()
            self._goal = None
            self.released = self._values.get("torque_on_deactivate", "hold") == "release"

    def cleanup(self) -> None:
        """Release the model."""
        self.model = self._axes = None
        self._last = None

    def emergency_stop(self, reason: str) -> None:
        """Stop every axis dead where it is."""
        if self.model is not None:
            self.model.hold()
            self._goal = None

    # ------------------------------------------------------------------ additions
    def update(self, values: Mapping[str, Any]) -> None:
        """Apply changed :data:`SIM_LIVE` parameters while configured (the servo constants, the limits, the faults)."""
        self._values.update(values)
        self._params = servo_params_from(self._values)
        if self.model is not None:
            self.model.params = self._params
            self._apply_faults()

    # ------------------------------------------------------------------ internals
    def _model(self) -> ServoModel:
        if self.model is None:
            raise DriveFault("not_configured", "the sim drive is not configured")
        return self.model

    def _apply_faults(self) -> None:
        stall, dropout = self._values["fault.stall"], self._values["fault.encoder_dropout"]
        self.model.set_faults(stalled=stall, dropout=dropout)
        self._faulted = any(stall) or any(dropout)

    def _check_faults(self) -> None:
        if not self._faulted:
            return
        m = self.model
        for i, out in enumerate(m.dropout.tolist()):
            if out:
                raise DriveFault("encoder_lost", f"{self._axes.names[i]}: no encoder reading", axis=i)
        for i, blocked in enumerate(m.stalled.tolist()):
            if blocked:
                q, e = float(m.position[i]), float(m.following_error[i])
                raise DriveFault("stall", f"{self._axes.names[i]} blocked at {q:.6g} rad (following error"
                                 f" {e:.3g} rad, torque limit {self._params.max_effort:g} N m)", axis=i)

    def _reading(self, position: list[float]) -> DriveReading:
        m = self.model
        velocity, effort = m.velocity_effort()
        status = tuple([AXIS_OK_MOVING if v != 0.0 else AXIS_OK_AT_REST for v in velocity])
        return DriveReading(tuple(position), tuple(velocity), tuple(effort), status, {"cycles": self._cycles})


__all__ = ["LIMIT_KEYS", "SERVO_KEYS", "SIM_LIVE", "SIM_PARAMS", "SimBackend", "check_sim", "servo_params_from"]
