"""Shared node machinery: validated parameters, diagnostics with rejection counters, throttled logs, main().

* :class:`ParamSpec` / :class:`ParameterSet`: declare parameters with a
  ``ParameterDescriptor`` (description, range) and validate every set in an
  on-set callback: an invalid value is refused with the reason and the old value
  kept; arrays are validated whole; cross-parameter checks run on the proposed
  values merged with the current ones. Several sets may live on one node (each
  validates only its own names).
* :class:`Diagnostics`: publishes ``/diagnostics`` (DiagnosticArray) at ~1 Hz with
  the node's state, its counters and its rejected inputs by reason; logs each
  rejection with a per-reason throttle.
* :func:`run_node`: the ``main()`` body of every node: init, spin in 0.1 s slices
  (:func:`spin_until_stopped`) on the executor :func:`executor_for` picks, clean exit
  on SIGINT/SIGTERM (:func:`install_stop_signals`, :func:`spin_until_stopped` for
  custom mains).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from . import qos
from .conversions import key_values
from .topics import DIAGNOSTICS

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

_BIG = sys.float_info.max


# --------------------------------------------------------------------------- parameters

@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: parameter name (dots allowed: ``design.base``).
        default: default value; its type is the parameter's (static) type, so a
            double parameter needs a float default (and ``500.0``, not ``500``, in YAML).
        description: what it is, with its unit.
        lo, hi: inclusive range for a scalar (or every element of an array).
        lo_open, hi_open: make that bound exclusive (e.g. a rate > 0).
        length: required length of an array parameter.
        choices: allowed values of a string parameter.
        read_only: refuse changes after declaration.
        constraints: extra human-readable constraint text for the descriptor.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    constraints: str = ""

    def descriptor(self) -> ParameterDescriptor:
        """The rclpy ParameterDescriptor: description, constraints text and (for scalars) the range."""
        text = [self.constraints] if self.constraints else []
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            text.append(f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}")
        if self.length is not None:
            text.append(f"exactly {self.length} values")
        if self.choices:
            text.append("one of " + ", ".join(self.choices))
        d = ParameterDescriptor(description=self.description, additional_constraints="; ".join(text),
                                read_only=self.read_only)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, int) and (self.lo is not None or self.hi is not None):
            d.integer_range = [IntegerRange(from_value=int(self.lo if self.lo is not None else -(2**63)),
                                            to_value=int(self.hi if self.hi is not None else 2**63 - 1), step=0)]
        elif isinstance(self.default, float) and (self.lo is not None or self.hi is not None):
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo if self.lo is not None else -_BIG),
                                                         to_value=float(self.hi if self.hi is not None else _BIG),
                                                         step=0.0)]
        return d

    def check(self, value: Any) -> str | None:
        """None if ``value`` is acceptable, else the reason (type is checked by rclpy)."""
        values = list(value) if isinstance(value, list | tuple) or hasattr(value, "__array__") else None
        if values is not None and self.length is not None and len(values) != self.length:
            return f"{self.name} needs exactly {self.length} values, got {len(values)}"
        if self.choices is not None and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}"
        numeric = values if values is not None else [value]
        if isinstance(self.default, bool) or isinstance(value, str):
            return None
        for x in numeric:
            if isinstance(x, bool | str):
                continue
            if isinstance(x, float) and not math.isfinite(x):
                return f"{self.name} must be finite, got {x!r}"
            if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
                return f"{self.name} must be {'>' if self.lo_open else '>='} {self.lo:g}, got {x!r}"
            if self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)):
                return f"{self.name} must be {'<' if self.hi_open else '<='} {self.hi:g}, got {x!r}"
        return None


CrossCheck = Callable[[Mapping[str, Any]], "str | None"]
"""A check over several parameters: gets name -> proposed-or-current value, returns a reason or None."""


class ParameterSet:
    """Declare ``specs`` on ``node`` and validate every later set of them.

    ``checks`` are cross-parameter checks (e.g. a whole design) run on the
    proposed values merged with the current ones; ``on_change(names)`` runs after
    a successful set (not during declaration). Current values are in
    ``self.values`` (and ``self[name]``).

    Raises (at construction):
        InvalidParameterValueException / InvalidParameterTypeException: an override
            (e.g. from a params file) fails validation; the message has the reason.
    """

    def __init__(self, node: Node, specs: Sequence[ParamSpec], checks: Iterable[CrossCheck] = (),
                 on_change: Callable[[set[str]], None] | None = None) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._checks = list(checks)
        self._on_change = on_change
        self._declaring = True
        self.values: dict[str, Any] = {}
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)
        node.declare_parameters("", [(s.name, s.default, s.descriptor()) for s in specs])
        self._declaring = False
        reason = self._cross_check({})
        if reason is not None:
            raise InvalidParameterValueException("parameters", "(combined)", reason)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _merged(self, proposed: Mapping[str, Any]) -> dict[str, Any]:
        merged = {name: spec.default for name, spec in self._specs.items()}
        merged.update(self.values)
        merged.update(proposed)
        return merged

    def _cross_check(self, proposed: Mapping[str, Any]) -> str | None:
        merged = self._merged(proposed)
        for check in self._checks:
            reason = check(merged)
            if reason is not None:
                return reason
        return None

    def _on_set(self, params: list) -> SetParametersResult:
        proposed = {}
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = _plain(p.value)
            reason = spec.check(value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = value
        if proposed:
            # (during declaration, names not declared yet take their defaults)
            reason = self._cross_check(proposed)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list) -> None:
        changed = set()
        for p in params:
            if p.name in self._specs:
                self.values[p.name] = _plain(p.value)
                changed.add(p.name)
        if changed and not self._declaring and self._on_change is not None:
            self._on_change(changed)


def _plain(value: Any) -> Any:
    """Parameter value as plain Python (arrays as lists of float/int/bool/str)."""
    if isinstance(value, str | bool | int | float) or value is None:
        return value
    return list(value)


# --------------------------------------------------------------------------- logging and diagnostics

class KeyedThrottle:
    """Log at most once per ``period_s`` (wall clock) per key; reports how many were suppressed."""

    def __init__(self, logger: Any, period_s: float = 1.0) -> None:
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self._suppressed: Counter[str] = Counter()

    def warn(self, key: str, message: str) -> bool:
        """Log ``message`` as a warning unless ``key`` was logged within the period; True if logged."""
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self._period:
            self._suppressed[key] += 1
            return False
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        self._logger.warning(message + (f" ({n} similar suppressed)" if n else ""))
        return True


StatusFn = Callable[[], "tuple[int, str, dict[str, object]]"]
"""Returns (level, message, key-values) of the node's state for its diagnostics status."""


class Diagnostics:
    """``/diagnostics`` publisher of one node with rejection counters by reason.

    Args:
        node: the node; the status is named ``"<node name>: <component>"``.
        component: what the status describes (e.g. ``"inverse kinematics"``).
        status: callable giving (level, message, key-values) of the current state.
        period_s: publish period in s on the node's clock (ROS time, so /clock with sim time).
        hardware_id: DiagnosticStatus.hardware_id.
    """

    def __init__(self, node: Node, component: str, status: StatusFn, period_s: float = 1.0,
                 hardware_id: str = "sst") -> None:
        self._node = node
        self._name = f"{node.get_name()}: {component}"
        self._status = status
        self._hardware_id = hardware_id
        self.rejections: Counter[str] = Counter()
        self.counters: Counter[str] = Counter()
        self.throttle = KeyedThrottle(node.get_logger())
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS.name, qos.profile(DIAGNOSTICS))
        self._timer = node.create_timer(period_s, self.publish)

    def reject(self, reason: str, message: str) -> None:
        """Count a rejected input under ``reason`` and log it (throttled per reason)."""
        self.rejections[reason] += 1
        self.throttle.warn(reason, f"rejected ({reason}): {message}")

    def status_msg(self) -> DiagnosticStatus:
        """The current DiagnosticStatus: the node's state plus counters and rejections."""
        level, message, values = self._status()
        values = dict(values)
        for key, n in sorted(self.counters.items()):
            values[key] = n
        values["rejected_total"] = sum(self.rejections.values())
        for reason, n in sorted(self.rejections.items()):
            values[f"rejected.{reason}"] = n
        return DiagnosticStatus(level=level_byte(level), name=self._name,
                                message=message, hardware_id=self._hardware_id, values=key_values(values))

    def publish(self) -> None:
        """Publish the status now (also called by the timer)."""
        msg = DiagnosticArray(status=[self.status_msg()])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


def level_byte(level: int) -> bytes:
    """DiagnosticStatus.level value (a byte) from an int level (OK/WARN/ERROR/STALE)."""
    return level if isinstance(level, bytes) else bytes([level])


# --------------------------------------------------------------------------- main()

def install_stop_signals() -> threading.Event:
    """Make SIGINT and SIGTERM set (and return) an Event instead of raising or shutting rclpy down.

    The spin loop checks the event between ``spin_once`` calls, so the context stays
    valid until the loop exits: no callback ever runs on a shut-down context.
    """
    stop = threading.Event()

    def _handler(signum: int, frame: object) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _handler)
    return stop


def uses_sim_time(node: Node) -> bool:
    """True if the node's ``use_sim_time`` parameter is set."""
    return node.has_parameter("use_sim_time") and bool(node.get_parameter("use_sim_time").value)


def executor_for(nodes: Sequence[Node], context: Context | None = None) -> Executor:
    """The executor a node process spins: rclpy's EventsExecutor, SingleThreadedExecutor under simulated time.

    The EventsExecutor dispatches each ready entity from a C++ event queue instead of
    rebuilding a wait set in Python per ``spin_once``: at 1 kHz it halves a node's CPU
    (``bench/soak_loop.py``; docs/reliability.md). It is only ever spun with a timeout
    (:func:`spin_until_stopped`; its ``spin()`` without one never dispatches in rclpy
    7.1.6). Its timers follow the steady/system clock, so a node on simulated time
    (``use_sim_time``, timers driven by ``/clock``) gets the SingleThreadedExecutor, as does
    a node that has or may create guard conditions (the EventsExecutor of rclpy 7.1.6 raises
    "Guard conditions not supported"): it says so with a true ``needs_wait_set_executor``
    attribute (stiffness_node with ``allow_fem``).
    """
    from rclpy.experimental import EventsExecutor

    if any(uses_sim_time(n) or getattr(n, "needs_wait_set_executor", False) or list(n.guards) for n in nodes):
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def is_events_executor(executor: object) -> bool:
    """True for rclpy's EventsExecutor (a C++ class that only looks like an ``Executor``)."""
    from rclpy.impl.implementation_singleton import rclpy_implementation

    return isinstance(executor, rclpy_implementation.EventsExecutor)


def spin_until_stopped(executor: Executor, stop: threading.Event, context: Context | None = None,
                       spin_period_s: float = 0.1) -> None:
    """Spin ``executor`` until ``stop`` is set or the context shuts down, returning to Python every ``spin_period_s``.

    An EventsExecutor runs ``spin_until_future_complete`` on a future that never
    completes, with ``timeout_sec=spin_period_s``: it dispatches every event of that
    period in C++ (a ``spin_once`` loop would pay a Python round trip per message);
    any other executor runs ``spin_once(timeout_sec=spin_period_s)``. Either way no
    call blocks longer than ``spin_period_s``, so a stop request is seen within it.
    """
    from rclpy.task import Future

    never = Future() if is_events_executor(executor) else None
    while not stop.is_set() and rclpy.ok(context=context):
        try:
            if never is not None:
                executor.spin_until_future_complete(never, timeout_sec=spin_period_s)
            else:
                executor.spin_once(timeout_sec=spin_period_s)
        except (KeyboardInterrupt, ExternalShutdownException):
            return
        except RCLError:
            if rclpy.ok(context=context):
                raise
            return


def run_node(factory: Callable[[], Node], args: list[str] | None = None, spin_period_s: float = 0.1) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM, shut down; returns the exit status.

    SIGINT and SIGTERM stop the spin loop within ``spin_period_s`` (see
    :func:`install_stop_signals`); an external shutdown of the context also ends it.
    An invalid parameter (e.g. from ``--params-file``), an unreadable params file or
    bad ``--ros-args`` are reported on stderr with the reason and give exit status 2.
    """
    stop = install_stop_signals()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # unreadable params file, bad --ros-args
        print(f"error: cannot start: {exc}", file=sys.stderr)
        return 2
    node = None
    executor: Executor | None = None
    status = 0
    try:
        node = factory()
        executor = executor_for([node])
        executor.add_node(node)
        spin_until_stopped(executor, stop, spin_period_s=spin_period_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidParameterValueException, InvalidParameterTypeException, ValueError) as exc:
        if node is not None:
            raise
        hint = " (write doubles with a decimal point, e.g. 1.0)" if ("of type 'INTEGER" in str(exc)
                                                                 and "expecting type 'DOUBLE" in str(exc)) else ""
        print(f"error: invalid parameters: {exc}{hint}", file=sys.stderr)
        status = 2
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=0.5)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
