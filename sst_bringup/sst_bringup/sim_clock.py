"""Simulated time for the in-process bringup: /clock in fixed steps, each step waited on by the loop.

The bringup's loop calls :meth:`SimClock.step` instead of a plain ``spin_once``:
it publishes ``/clock`` = t, then spins the executor until every *barrier* topic
(default ``joint_states`` and ``measured_orientation``) has delivered a message
stamped >= t, i.e. the lock-stepped driver has stepped its model to t and FK has
processed that state, or until ``barrier_timeout`` s of wall time (a node that is
not there, or a driver with an encoder drop-out, must not stall the clock: a topic
that timed out is left out of the barrier until it is heard again); then t
advances by ``step`` s. With ``real_time_factor`` > 0 the loop sleeps so that
simulated time runs at that multiple of wall time; 0 = as fast as possible.

Because the driver steps on each /clock message (not on a wall timer) and each
tick completes before the next, a run with the same inputs at the same simulated
times gives the same outputs (bags regenerate identically). Inputs are put on the
simulated time line with :meth:`SimClock.call_at` (``Bringup.call_at``): they run in
the loop thread before the tick they are due at, and the tick waits until what they
trigger (target -> ik_node -> command -> driver) has been processed.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable, Iterable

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
                 barrier_timeout: float = 0.5, start: float = 1.0) -> None:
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
        self._absent: set[str] = set()
        for name in barrier:
            if name not in BARRIER_TYPES:
                raise ValueError(f"unknown barrier topic {name!r}; choose from {sorted(BARRIER_TYPES)}")
            self._seen[name] = -1
            node.create_subscription(BARRIER_TYPES[name], name, self._seen_cb(name), qos.profile(topics.BY_NAME[name]))
        self._wall0: float | None = None
        self._sim0 = self.now_ns
        self._due: list[tuple[int, int, Callable[[], None]]] = []
        self._seq = 0
        self.quiet = 0.01
        self.paused = False

    def _seen_cb(self, name: str):
        def cb(msg) -> None:
            stamp = msg.header.stamp
            self._seen[name] = max(self._seen[name], stamp.sec * 1_000_000_000 + stamp.nanosec)
            self._absent.discard(name)
        return cb

    @property
    def now(self) -> Time:
        """The current simulated time."""
        return Time(nanoseconds=self.now_ns)

    def call_at(self, t_ns: int, fn: Callable[[], None]) -> None:
        """Run ``fn`` in the loop thread just before /clock reaches ``t_ns`` (now if already past).

        Inputs scheduled this way (a target, a wrench, a parameter change) are fully
        processed, including what they trigger downstream, before the driver steps to
        t: the loop spins until the executor has been idle for ``quiet`` s. Scheduling
        every input on simulated time is what makes a scripted run reproducible.
        """
        heapq.heappush(self._due, (int(t_ns), self._seq, fn))
        self._seq += 1

    def _run_due(self, executor) -> None:
        ran = False
        while self._due and self._due[0][0] <= self.now_ns:
            heapq.heappop(self._due)[2]()
            ran = True
        if not ran:
            return
        deadline = time.monotonic() + self.barrier_timeout
        while time.monotonic() < deadline:  # settle: until nothing happens for `quiet` s
            t = time.monotonic()
            executor.spin_once(timeout_sec=self.quiet)
            if time.monotonic() - t >= 0.9 * self.quiet:
                break

    def publish(self) -> None:
        """Publish /clock = the current simulated time."""
        self._pub.publish(Clock(clock=self.now.to_msg()))

    def step(self, executor) -> None:
        """One tick: run inputs due at t, publish t, spin until the barrier is met (or times out), advance t, pace."""
        if self.paused:  # time stands still (e.g. while discovery completes); inputs still flow
            executor.spin_once(timeout_sec=0.01)
            self._wall0 = None
            return
        if self._wall0 is None:
            self._wall0, self._sim0 = time.monotonic(), self.now_ns
        self._run_due(executor)
        self.publish()
        deadline = time.monotonic() + self.barrier_timeout
        while any(seen < self.now_ns for name, seen in self._seen.items() if name not in self._absent):
            if time.monotonic() > deadline:
                # e.g. an encoder drop-out withholds joint_states: skip that topic until it is heard again
                self.barrier_timeouts += 1
                self._absent.update(n for n, seen in self._seen.items() if seen < self.now_ns)
                break
            executor.spin_once(timeout_sec=0.001)
        executor.spin_once(timeout_sec=0.0)
        self.now_ns += self.step_ns
        self.ticks += 1
        if self.real_time_factor > 0.0:
            due = self._wall0 + (self.now_ns - self._sim0) * 1e-9 / self.real_time_factor
            while (ahead := due - time.monotonic()) > 0.0:
                executor.spin_once(timeout_sec=ahead)
