"""The framework every SST node is built on.

* :mod:`.params`: :class:`ParamSpec` / :class:`ParameterSet`, declared and validated parameters (:func:`descriptor`);
  :class:`BuiltParameters`, a set whose value is one object built from it.
* :mod:`.diagnostics`: :class:`Diagnostics` (``/diagnostics`` with rejection counters), :class:`KeyedThrottle`
  (per key, optionally quiet on unchanged repeats),
  the status levels :data:`OK`, :data:`WARN`, :data:`ERROR`, :data:`STALE`.
* :mod:`.lifecycle`: :class:`ManagedNode` (guarded lifecycle transitions, ``bring_up``), the rclpy#1209
  workaround :func:`refuse_unavailable_transitions`.
* :mod:`.runner`: :func:`run_node` (a node process's ``main``), :func:`executor_for`,
  :func:`spin_until_stopped`, :func:`install_stop_signals`; :data:`INTERRUPTIONS` and
  :func:`is_interruption` (from :mod:`sst_msgs_py.interruption`: a Ctrl-C or external shutdown, an RCLError
  after the context shut down included, is no failure).
"""

from ..interruption import INTERRUPTIONS, is_interruption
from .diagnostics import ERROR, OK, REPEAT_PERIOD_S, STALE, WARN, Diagnostics, KeyedThrottle, StatusFn, level_byte
from .lifecycle import ManagedNode, refuse_unavailable_transitions
from .params import BuiltParameters, CrossCheck, ParameterSet, ParamSpec, descriptor
from .runner import (
    executor_for,
    install_stop_signals,
    is_events_executor,
    run_node,
    spin_until_stopped,
    uses_sim_time,
)

__all__ = [
    "ERROR", "INTERRUPTIONS", "OK", "REPEAT_PERIOD_S", "STALE", "WARN", "BuiltParameters", "CrossCheck", "Diagnostics", "KeyedThrottle", "ManagedNode", "ParamSpec", "ParameterSet",
    "StatusFn", "descriptor", "executor_for", "install_stop_signals", "is_events_executor", "is_interruption", "level_byte", "refuse_unavailable_transitions", "run_node",
    "spin_until_stopped", "uses_sim_time",
]
