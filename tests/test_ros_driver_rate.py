"""The drive reports its achieved update rate, and WARNs when it runs late (a saturated executor runs timers
late: docs/reliability.md, finding 5). Ticks are driven directly here, counted and timed by the test."""

from __future__ import annotations

import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from sst_kinematics.nodes.motor_driver_node import LATE_FRACTION, MotorDriverNode

pytestmark = pytest.mark.ros


@pytest.fixture
def driver():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = MotorDriverNode(context=ctx, namespace="/rate_test", parameter_overrides=[Parameter("rate_hz", value=200.0)])
    assert node.bring_up()  # an active drive ...
    node.destroy_timer(node._timer)  # ... whose ticks the test drives
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def ticks_for(node: MotorDriverNode, seconds: float, period: float) -> tuple[int, float]:
    """Tick the drive every ``period`` s for ``seconds``; returns (ticks, elapsed s) as the test measured them."""
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < seconds:
        node._tick()
        n += 1
        time.sleep(period)
    return n, time.monotonic() - t0


def test_late_ticks_warn_with_the_achieved_rate(driver):
    driver._diagnostic_state()  # opens the window
    n, elapsed = ticks_for(driver, 0.7, 0.05)  # ~20 Hz of 200 Hz
    level, message, values = driver._diagnostic_state()
    assert level == DiagnosticStatus.WARN and "running late" in message and "of rate_hz 200 Hz" in message
    assert values["update_rate_hz"] == pytest.approx(n / elapsed, rel=0.15)
    assert values["update_rate_hz"] < LATE_FRACTION * 200.0


def test_ticks_at_rate_are_ok_and_reported(driver):
    driver._diagnostic_state()
    n, elapsed = ticks_for(driver, 0.7, 0.0)  # as fast as the test can: well above 200 Hz
    level, message, values = driver._diagnostic_state()
    assert level == DiagnosticStatus.OK and "late" not in message
    assert values["update_rate_hz"] == pytest.approx(n / elapsed, rel=0.15) and n / elapsed > 200.0
    # under half a second since the last report: no rate (too short a window to judge)
    assert "update_rate_hz" not in driver._diagnostic_state()[2]
