"""Tell a Ctrl-C from a failure: :data:`INTERRUPTIONS` to catch, :func:`is_interruption` to decide.

Every ``main`` and spin loop that exits cleanly on Ctrl-C or an external shutdown catches the same
three types and asks the same question, here. Kept out of :mod:`sst_msgs_py.node` (which re-exports
it) so that ``sst_play`` need not import the node framework (numpy, diagnostics, lifecycle) for it.
"""

from __future__ import annotations

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException

INTERRUPTIONS = (KeyboardInterrupt, ExternalShutdownException, RCLError)
"""The exception types that may be a Ctrl-C or an external shutdown: catch these, then ask :func:`is_interruption`."""


def is_interruption(exc: BaseException, context: Context | None = None) -> bool:
    """True if ``exc`` ends the process as Ctrl-C does (exit cleanly), False if it is a failure (re-raise it).

    ``KeyboardInterrupt`` and ``ExternalShutdownException`` always are. An ``RCLError`` is one when
    ``context`` (None: rclpy's default context) is shut down: rclpy's SIGINT handler shuts the context
    down at once, and a publish or wait under way then fails with an ``RCLError`` before the
    ``KeyboardInterrupt`` is raised (a loaded host widens that window). Any other exception is not.
    Use::

        except INTERRUPTIONS as exc:
            if not is_interruption(exc, context):
                raise
    """
    if isinstance(exc, RCLError):
        return not rclpy.ok(context=context)
    return isinstance(exc, (KeyboardInterrupt, ExternalShutdownException))
