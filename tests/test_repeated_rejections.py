"""stiffness_node / compensator_node: an unchanged rejection that repeats (a singular pose held) is logged once."""

import pytest
from rclpy.node import Node
from sst_msgs_py.node import Diagnostics
from sst_msgs_py.testing.ros import RosHarness, unique_name
from sst_stiffness.nodes.repeated_rejections import RepeatedRejections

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
        diag.throttle._logger = sink = Lines()
        rep = RepeatedRejections(diag, period_s=0.3)
        for _ in range(50):
            rep.reject("singular", "det[r1 r2 r3] = 6e-17")
        assert diag.rejections["singular"] == 50 and len(sink.lines) == 1
        h.spin_for(1.1)  # past the repeat period and Diagnostics' 1 s per-reason throttle
        rep.reject("singular", "det[r1 r2 r3] = 6e-17")
        assert len(sink.lines) == 2 and "(49 identical rejections not logged)" in sink.lines[1]
        h.spin_for(1.1)
        rep.reject("singular", "det[r1 r2 r3] = 1e-12")  # a different message is logged at once
        rep.reject("compensation_failed", "x")  # and another reason too
        assert len(sink.lines) == 4 and diag.rejections["singular"] == 52
