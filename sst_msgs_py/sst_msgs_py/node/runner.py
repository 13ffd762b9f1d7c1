"""The ``main()`` of a node process: init, spin in short slices, clean exit on SIGINT/SIGTERM.

:func:`run_node` is the body of every node's ``main``; custom mains compose
:func:`install_stop_signals`, :func:`executor_for` and :func:`spin_until_stopped`, and tell
a Ctrl-C from a failure with :data:`~sst_msgs_py.interruption.INTERRUPTIONS` and
:func:`~sst_msgs_py.interruption.is_interruption`.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..console import quiet_broken_pipe
from ..interruption import INTERRUPTIONS, is_interruption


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
    """The executor a node process spins: rclpy's EventsExecutor, or the SingleThreadedExecutor for a node on
    simulated time (``use_sim_time``: its timers follow ``/clock``), with guard conditions, or whose
    ``needs_wait_set_executor`` attribute is true (it may create guard conditions later).

    Why, and what it saves: docs/ros_interface.md ("Running the nodes"). Spin it only with a timeout
    (:func:`spin_until_stopped`).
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
    completes, with ``timeout_sec=spin_period_s`` (it dispatches that period's events in
    C++); any other executor runs ``spin_once(timeout_sec=spin_period_s)``. No call blocks
    longer than ``spin_period_s``, so a stop request is seen within it.
    """
    from rclpy.task import Future

    never = Future() if is_events_executor(executor) else None
    while not stop.is_set() and rclpy.ok(context=context):
        try:
            if never is not None:
                executor.spin_until_future_complete(never, timeout_sec=spin_period_s)
            else:
                executor.spin_once(timeout_sec=spin_period_s)
        except INTERRUPTIONS as exc:
            if not is_interruption(exc, context):
                raise
            return


@quiet_broken_pipe
def run_node(factory: Callable[[], Node], args: list[str] | None = None, spin_period_s: float = 0.1, *,
             on_started: Callable[[Node], None] | None = None,
             on_stopped: Callable[[Node, Executor, bool], None] | None = None) -> int:
    """Init rclpy, build the node, spin until SIGINT/SIGTERM, shut down; returns the exit status.

    SIGINT and SIGTERM stop the spin loop within ``spin_period_s`` (see
    :func:`install_stop_signals`); an external shutdown of the context also ends it.
    An invalid parameter (e.g. from ``--params-file``), an unreadable params file,
    bad ``--ros-args`` or a resource the node cannot open (``OSError`` while it is
    built) are reported on stderr with the reason and give exit status 2.

    ``on_started(node)`` runs once the node spins; ``on_stopped(node, executor,
    signalled)`` runs after the spin loop ends (``signalled``: by SIGINT/SIGTERM),
    while the executor can still spin, before the node is destroyed. The signal
    handlers in place before the call are restored on return.
    """
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    stop = install_stop_signals()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # unreadable params file, bad --ros-args
        print(f"error: cannot start: {exc}", file=sys.stderr)
        _restore(previous)
        return 2
    node = None
    executor: Executor | None = None
    status = 0
    try:
        node = factory()
        executor = executor_for([node])
        executor.add_node(node)
        if on_started is not None:
            on_started(node)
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
    except OSError as exc:
        if node is not None or isinstance(exc, BrokenPipeError):
            raise
        print(f"error: cannot start: {exc}", file=sys.stderr)
        status = 2
    finally:
        try:
            if node is not None and executor is not None and on_stopped is not None:
                on_stopped(node, executor, stop.is_set())
        finally:
            if executor is not None:
                executor.shutdown(timeout_sec=0.5)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
            _restore(previous)
    return status


def _restore(handlers: dict) -> None:
    for sig, handler in handlers.items():
        signal.signal(sig, handler)
