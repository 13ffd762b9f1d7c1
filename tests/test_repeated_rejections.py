"""stiffness_node / compensator_node: an unchanged rejection that repeats (a singular pose held) is logged once."""

import pytest
from rclpy.node import Node
from sst_msgs_py.node import Diagnostics, KeyedThrottle
from sst_msgs_py.testing.ros import RosHarness, unique_name

pytestmark = pytest.mark.ros


class Lines:
    """Collects what the node's logger is asked to warn (the log sink of the test)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, message: str) -> None:
        self.lines.append(message)


def test_identical_rejections_are_counted_and_logged_once_per_period():
    with RosHarness() as h:
        node = h.add(Node(unique_name("rejecting"), context=h.context))
        diag = Diagnostics(node, "test", lambda: (0, "ok", {}))
        sink = Lines()
        diag.throttle = KeyedThrottle(sink, repeat_period_s=0.3)  # the node's throttle, logging into the test
        for _ in range(50):
            diag.reject("singular", "det[r1 r2 r3] = 6e-17", quiet_repeats=True)
        assert diag.rejections["singular"] == 50 and len(sink.lines) == 1
        h.spin_for(1.1)  # past the repeat period and Diagnostics' 1 s per-reason throttle
        diag.reject("singular", "det[r1 r2 r3] = 6e-17", quiet_repeats=True)
        assert len(sink.lines) == 2 and "(49 similar suppressed)" in sink.lines[1]
        h.spin_for(1.1)
        diag.reject("singular", "det[r1 r2 r3] = 1e-12", quiet_repeats=True)  # a different message is logged at once
        diag.reject("compensation_failed", "x", quiet_repeats=True)  # and another reason too
        assert len(sink.lines) == 4 and diag.rejections["singular"] == 52
