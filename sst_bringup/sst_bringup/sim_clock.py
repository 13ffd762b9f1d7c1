"""Simulated time for the in-process bringup: /clock in fixed steps, each step waited on by the loop.

The bringup's loop calls :meth:`SimClock.step` instead of a plain ``spin_once``:
it publishes ``/clock`` = t, then spins the executor until every *barrier* topic
(default ``joint_states`` and ``measured_orientation``) has delivered a message
stamped >= t, i.e. the lock-stepped driver has stepped its model to t and FK has
processed that state, or until ``barrier_timeout`` s of wall time (a node that is
not there, or a driver with an encoder drop-out, must not stall the clock); then
t advances by ``step`` s. With ``real_time_factor`` > 0 the loop sleeps so that
simulated time runs at that multiple of wall time; 0 = as fast as possible.

Because the driver steps on each /clock message (not on a wall timer) and each
tick completes before the next, a run with the same inputs at the same simulated
times gives the same outputs (bags regenerate identically).
"""

from __future__ import annotations

import time
from collections.abc import Iterable

from geometry_msgs.msg import QuaternionStamped
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from sst_msgs_py import qos, topics

BARRIER_TYPES = {topics.JOINT_STATES.name: JointState, topics.MEASURED_ORIENTATION.name: QuaternionStamped}
"""Topics a tick may wait on (they carry a header stamp set from the simulated clock)."""


class SimClock:
    """Publishes /clock from ``node`` (which must not use sim time itself) in steps of ``step`` s.

    Args:
        node: a plain node (wall clock) that owns the /clock publisher and barrier subscriptions.
        step: simulated time step in s (> 0); the driver integrates one step per tick.
        real_time_factor: simulated s per wall s (0 = as fast as possible).
        barrier: topic names from :data:`BARRIER_TYPES` waited on each tick.
        barrier_timeout: longest wall wait per tick in s.
        start: simulated start time in s (> 0: rclpy treats time 0 as "no time yet").
    """

    def __init__(self, node: Node, *, step: float = 0.002, real_time_factor: float = 1.0,
                 barrier: Iterable[str] = (topics.JOINT_STATES.name, topics.MEASURED_ORIENTATION.name),
                 barrier_timeout: float = 0.05, start: float = 1.0) -> None:
        if not step > 0.0:
            raise ValueError(f"sim step must be > 0 s, got {step!r}")
        if not real_time_factor >= 0.0:
            raise ValueError(f"real-time factor must be >= 0, got {real_time_factor!r}")
        self.node = node
        self.step_ns = int(round(step * 1e9))
        self.real_time_factor = float(real_time_factor)
        self.barrier_timeout = float(barrier_timeout)
        self.now_ns = int(round(start * 1e9))
        self.ticks = 0
        self.barrier_timeouts = 0
        self._pub = node.create_publisher(Clock, topics.CLOCK.name, qos.profile(topics.CLOCK))
        self._seen: dict[str, int] = {}
        for name in barrier:
            if name not in BARRIER_TYPES:
                raise ValueError(f"unknown barrier topic {name!r}; choose from {sorted(BARRIER_TYPES)}")
            self._seen[name] = -1
            node.create_subscription(BARRIER_TYPES[name], name, self._seen_cb(name), qos.profile(topics.BY_NAME[name]))
        self._wall0: float | None = None
        self._sim0 = self.now_ns

    def _seen_cb(self, name: str):
        def cb(msg) -> None:
            stamp = msg.header.stamp
            self._seen[name] = max(self._seen[name], stamp.sec * 1_000_000_000 + stamp.nanosec)
        return cb

    @property
    def now(self) -> Time:
        """The current simulated time."""
        return Time(nanoseconds=self.now_ns)

    def publish(self) -> None:
        """Publish /clock = the current simulated time."""
        self._pub.publish(Clock(clock=self.now.to_msg()))

    def step(self, executor) -> None:
        """One tick: publish t, spin until the barrier is met (or times out), advance t, pace."""
        if self._wall0 is None:
            self._wall0 = time.monotonic()
        self.publish()
        deadline = time.monotonic() + self.barrier_timeout
        while any(seen < self.now_ns for seen in self._seen.values()):
            if time.monotonic() > deadline:
                self.barrier_timeouts += 1
                break
            executor.spin_once(timeout_sec=0.001)
        executor.spin_once(timeout_sec=0.0)
        self.now_ns += self.step_ns
        self.ticks += 1
        if self.real_time_factor > 0.0:
            due = self._wall0 + (self.now_ns - self._sim0) * 1e-9 / self.real_time_factor
            while (ahead := due - time.monotonic()) > 0.0:
                executor.spin_once(timeout_sec=ahead)
