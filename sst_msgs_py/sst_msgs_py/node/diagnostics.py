"""A node's ``/diagnostics`` status with rejection counters by reason, and throttled warnings.

:class:`Diagnostics` publishes a DiagnosticArray at ~1 Hz with the node's state,
its counters and its rejected inputs by reason, and logs each rejection with a
per-reason throttle (:class:`KeyedThrottle`; an unchanged rejection repeated message after message
can be logged once per minute instead).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node

from .. import qos
from ..conversions import key_values
from ..topics import DIAGNOSTICS

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


REPEAT_PERIOD_S = 60.0
"""An unchanged message (same key, same text) sent with ``quiet_repeats`` is logged again at most this often (s)."""


class KeyedThrottle:
    """Log at most once per ``period_s`` (wall clock) per key; reports how many were suppressed.

    With ``quiet_repeats`` a message identical to the key's last one is logged at most once per
    ``repeat_period_s`` (e.g. a singular pose held for seconds gives the same rejection on every
    message); a changed message is logged as soon as ``period_s`` allows.
    """

    def __init__(self, logger: Any, period_s: float = 1.0, repeat_period_s: float = REPEAT_PERIOD_S) -> None:
        self._logger = logger
        self._period = period_s
        self._repeat_period = repeat_period_s
        self._last: dict[str, tuple[float, str]] = {}
        self._suppressed: Counter[str] = Counter()

    def warn(self, key: str, message: str, *, quiet_repeats: bool = False) -> bool:
        """Log ``message`` as a warning unless ``key`` was logged within the period; True if logged."""
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None:
            age = now - last[0]
            if age < self._period or (quiet_repeats and last[1] == message and age < self._repeat_period):
                self._suppressed[key] += 1
                return False
        n = self._suppressed.pop(key, 0)
        self._last[key] = (now, message)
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

    def reject(self, reason: str, message: str, *, quiet_repeats: bool = False) -> None:
        """Count a rejected input under ``reason`` and log it (throttled per reason; with ``quiet_repeats`` an
        unchanged message at most once per :data:`REPEAT_PERIOD_S`, see :class:`KeyedThrottle`)."""
        self.rejections[reason] += 1
        self.throttle.warn(reason, f"rejected ({reason}): {message}", quiet_repeats=quiet_repeats)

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
