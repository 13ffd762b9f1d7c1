"""ParamSpec checks and descriptors (the ROS-level behaviour is tested in tests/test_ros_*.py)."""

import math

import pytest
from sst_msgs_py.node import KeyedThrottle, ParamSpec, descriptor


def test_scalar_ranges_open_and_closed():
    spec = ParamSpec("rate_hz", 100.0, "rate", lo=0.0, hi=10.0, lo_open=True)
    assert spec.check(5.0) is None and spec.check(10.0) is None
    assert "> 0" in spec.check(0.0) and "<= 10" in spec.check(10.5)
    assert "finite" in spec.check(math.nan)
    d = descriptor(spec)
    assert d.floating_point_range[0].from_value == 0.0 and d.floating_point_range[0].to_value == 10.0
    assert d.additional_constraints == "(0, 10]" and d.description == "rate"


def test_arrays_are_checked_whole():
    spec = ParamSpec("design.alpha", [1.0, 2.0, 3.0], "angles", length=3, lo=0.0, hi=math.pi, lo_open=True)
    assert spec.check([1.0, 2.0, 3.0]) is None
    assert "exactly 3" in spec.check([1.0, 2.0])
    assert spec.check([1.0, 0.0, 2.0]) is not None and spec.check([1.0, 2.0, 4.0]) is not None
    assert not descriptor(spec).floating_point_range  # ranges apply to scalars only in rclpy


def test_integer_and_choice_parameters():
    spec = ParamSpec("seed", 0, "seed", lo=0, hi=10)
    assert descriptor(spec).integer_range[0].to_value == 10 and spec.check(11) is not None
    mode = ParamSpec("mode", "a", "mode", choices=("a", "b"))
    assert mode.check("b") is None and "one of" in mode.check("c")


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, msg):
        self.lines.append(msg)


def test_keyed_throttle_logs_once_per_period_per_key():
    log = _Logger()
    t = KeyedThrottle(log, period_s=60.0)
    assert t.warn("nan", "a") and not t.warn("nan", "b") and t.warn("zero", "c")
    assert log.lines == ["a", "c"]
    t2 = KeyedThrottle(log, period_s=0.0)
    t2.warn("k", "x")
    assert t2.warn("k", "y")


def test_keyed_throttle_quiet_repeats_log_an_unchanged_message_once_per_repeat_period(monkeypatch):
    """quiet_repeats: the same text under a key waits repeat_period_s, a changed text only period_s."""
    import sst_msgs_py.node.diagnostics as diagnostics

    now = [100.0]
    monkeypatch.setattr(diagnostics.time, "monotonic", lambda: now[0])
    log = _Logger()
    t = KeyedThrottle(log, period_s=1.0, repeat_period_s=60.0)
    assert t.warn("singular", "det 0", quiet_repeats=True)
    now[0] += 2.0  # past period_s, not past repeat_period_s
    assert not t.warn("singular", "det 0", quiet_repeats=True)
    assert t.warn("singular", "det 0")  # without quiet_repeats only period_s applies
    now[0] += 2.0
    assert not t.warn("singular", "det 0", quiet_repeats=True)
    assert t.warn("singular", "det 1e-12", quiet_repeats=True)  # changed text: logged
    now[0] += 59.0
    assert not t.warn("singular", "det 1e-12", quiet_repeats=True)
    now[0] += 1.5
    assert t.warn("singular", "det 1e-12", quiet_repeats=True)
    assert log.lines == ["det 0", "det 0 (1 similar suppressed)", "det 1e-12 (1 similar suppressed)",
                         "det 1e-12 (1 similar suppressed)"]


@pytest.mark.parametrize("value", [[1.0, 2.0], (1.0, 2.0)])
def test_length_check_accepts_sequences(value):
    assert ParamSpec("v", [0.0, 0.0], "v", length=2).check(value) is None


def test_node_processes_get_the_events_executor_unless_on_simulated_time():
    """executor_for: the EventsExecutor for wall-time nodes, the SingleThreadedExecutor under use_sim_time;
    spin_until_stopped dispatches on either and returns within its period once stopped."""
    import threading
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sst_msgs_py.node import executor_for, is_events_executor, spin_until_stopped

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        wall = rclpy.create_node("exec_wall", context=ctx)
        sim = rclpy.create_node("exec_sim", context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True)])
        for nodes, events in (([wall], True), ([sim], False), ([wall, sim], False)):
            ex = executor_for(nodes, context=ctx)
            assert is_events_executor(ex) is events
            assert isinstance(ex, SingleThreadedExecutor) is (not events)
            ex.shutdown(timeout_sec=0.5)
        ex = executor_for([wall], context=ctx)
        ex.add_node(wall)
        ticks, stop = [], threading.Event()
        wall.create_timer(0.01, lambda: ticks.append(time.monotonic()) or (len(ticks) >= 5 and stop.set()))
        t0 = time.monotonic()
        spin_until_stopped(ex, stop, context=ctx, spin_period_s=0.1)
        assert len(ticks) >= 5 and time.monotonic() - t0 < 2.0  # dispatched, and returned once stopped
        ex.shutdown(timeout_sec=0.5)
        wall.destroy_node()
        sim.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_built_parameters_build_each_accepted_set_once_and_refuse_what_builds_nothing():
    """BuiltParameters: an accepted set is built once (the check's object is kept), a set whose values make no
    object is refused with "invalid <what>: <error>" and leaves the value as it was."""
    import rclpy
    from rclpy.parameter import Parameter
    from sst_msgs_py.node import BuiltParameters

    builds = []

    def build(values):
        builds.append(values["x"])
        if values["x"] < 0.0:
            raise ValueError("x must be >= 0")
        return ("thing", values["x"])

    changed = []
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("built_params", context=ctx)
        bp = BuiltParameters(node, [ParamSpec("x", 1.0, "a length")], build, "thing", changed.append)
        assert bp.value == ("thing", 1.0)
        n = len(builds)
        assert node.set_parameters([Parameter("x", value=2.0)])[0].successful
        assert bp.value == ("thing", 2.0) and changed == [("thing", 2.0)] and builds[n:] == [2.0]
        result = node.set_parameters([Parameter("x", value=-1.0)])[0]
        assert not result.successful and result.reason == "invalid thing: x must be >= 0"
        assert bp.value == ("thing", 2.0) and changed == [("thing", 2.0)]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_an_rcl_error_is_an_interruption_only_once_its_context_is_shut_down():
    """is_interruption: KeyboardInterrupt and ExternalShutdownException always are; an RCLError only after its
    context shut down (the SIGINT handler's shutdown failing a publish or wait under way), never before;
    anything else never. spin_until_stopped (like sst_play and sst_command) returns on one, re-raises the rest."""
    import threading

    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException
    from sst_msgs_py.node import is_interruption, spin_until_stopped

    class FailingExecutor:
        def __init__(self, shut_down_first):
            self.shut_down_first = shut_down_first

        def spin_once(self, timeout_sec=None):
            if self.shut_down_first:
                rclpy.shutdown(context=ctx)
            raise RCLError("publish failed")

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        assert is_interruption(KeyboardInterrupt(), ctx) and is_interruption(ExternalShutdownException(), ctx)
        assert not is_interruption(RCLError("failed"), ctx) and not is_interruption(ValueError("no"), ctx)
        with pytest.raises(RCLError):
            spin_until_stopped(FailingExecutor(False), threading.Event(), context=ctx)
        spin_until_stopped(FailingExecutor(True), threading.Event(), context=ctx)  # returns: the Ctrl-C
        assert is_interruption(RCLError("failed"), ctx) and is_interruption(KeyboardInterrupt(), ctx)
        assert not is_interruption(ValueError("no"), ctx)
    finally:
        rclpy.try_shutdown(context=ctx)
