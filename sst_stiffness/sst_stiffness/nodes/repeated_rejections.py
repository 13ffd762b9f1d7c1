"""Rejections of a pose the model cannot evaluate, logged once while they repeat unchanged.

A singular pose held for seconds (e.g. the identity: E on a base vertex) gives the same rejection on
every message; Diagnostics.reject logs one per second per reason. :class:`RepeatedRejections` logs an
unchanged message (same reason, same text) once per ``period_s`` with the count suppressed since, and
any new message at once (still throttled per reason by Diagnostics); every rejection is counted.
"""

from __future__ import annotations

import time
from typing import Any

REPEAT_PERIOD_S = 60.0
"""An identical rejection is logged again at most this often (s, wall clock)."""


class RepeatedRejections:
    """Wraps a node's :class:`sst_msgs_py.node.Diagnostics` for rejections that repeat."""

    def __init__(self, diagnostics: Any, period_s: float = REPEAT_PERIOD_S) -> None:
        self._diagnostics = diagnostics
        self._period = period_s
        self._last: dict[str, tuple[str, float]] = {}
        self.suppressed: dict[str, int] = {}

    def reject(self, reason: str, message: str) -> None:
        """Count the rejection under ``reason``; log it unless it repeats the last one of that reason."""
        now = time.monotonic()
        last = self._last.get(reason)
        if last is not None and last[0] == message and now - last[1] < self._period:
            self._diagnostics.rejections[reason] += 1
            self.suppressed[reason] = self.suppressed.get(reason, 0) + 1
            return
        n = self.suppressed.pop(reason, 0)
        self._last[reason] = (message, now)
        self._diagnostics.reject(reason, message + (f" ({n} identical rejections not logged)" if n else ""))
