"""Simulated time for the in-process bringup: /clock in fixed steps, each step settled by the loop.

The bringup's loop calls :meth:`SimClock.step` instead of a plain ``spin_once``:
it runs the inputs due at t (:meth:`SimClock.call_at`) and settles them, publishes
``/clock`` = t and settles again, then advances t by ``step`` s. *Settling* is
:meth:`Delivery.settle <sst_bringup.delivery.Delivery.settle>`: spinning until every
message published in the process has been handled by every subscription on its
topic, counted, not timed. After a tick settles, the driver has stepped its model to
t and published its joint state, fk_node has turned it into measured_orientation,
stiffness_node, the compensator, ik_node and the driver have handled what that
triggers, and the recorder has everything: nothing is in flight when the next
/clock goes out, whatever the DDS latencies and the machine's load. A message that
never arrives ends a settle after ``settle_timeout`` s of wall time (counted in
``settle_timeouts``, logged once; the run goes on). With ``real_time_factor`` > 0
the loop sleeps so that simulated time runs at that multiple of wall time; 0 = as
fast as possible.

So a run with the same inputs at the same simulated times gives the same messages
in the same order (bags regenerate byte-identical). Only what is published in the
process is settled: a node in another process is not waited on.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from sst_msgs_py import qos, topics

from .delivery import Delivery


class SimClock:
    """Publishes /clock from ``node`` (which must not use sim time itself) in steps of ``step`` s.

    Args:
        node: a plain node (wall clock) that owns the /clock publisher.
        step: simulated time step in s (> 0); the driver integrates one step per tick.
        real_time_factor: simulated s per wall s (0 = as fast as possible).
        settle_timeout: longest wall wait of one settle in s (see :class:`~sst_bringup.delivery.Delivery`).
        start: simulated start time in s (> 0: rclpy treats time 0 as "no time yet").
        delivery: the delivery counts to settle on (None = a new one tracking ``node``); the
            bringup tracks every node of the process in it.
    """

    def __init__(self, node: Node, *, step: float = 0.002, real_time_factor: float = 1.0,
                 settle_timeout: float = 1.0, start: float = 1.0, delivery: Delivery | None = None) -> None:
        if not step > 0.0:
            raise ValueError(f"sim step must be > 0 s, got {step!r}")
        if not real_time_factor >= 0.0:
            raise ValueError(f"real-time factor must be >= 0, got {real_time_factor!r}")
        self.node = node
        self.step_ns = int(round(step * 1e9))
        self.real_time_factor = float(real_time_factor)
        self.now_ns = int(round(start * 1e9))
        self.ticks = 0
        self._pub = node.create_publisher(Clock, topics.CLOCK.name, qos.profile(topics.CLOCK))
        self.delivery = delivery if delivery is not None else Delivery(settle_timeout, node.get_logger())
        self.delivery.timeout = float(settle_timeout)
        self.delivery.track(node)
        self._wall0: float | None = None
        self._sim0 = self.now_ns
        self._due: list[tuple[int, int, Callable[[], None]]] = []
        self._seq = 0
        self.paused = False
        self.stepping = False

    @property
    def settle_timeouts(self) -> int:
        """Settles that ended on their timeout (a message that never arrived)."""
        return self.delivery.settle_timeouts

    @property
    def now(self) -> Time:
        """The current simulated time."""
        return Time(nanoseconds=self.now_ns)

    @property
    def held(self) -> bool:
        """Paused and not inside a tick: every message of the last tick has been handled."""
        return self.paused and not self.stepping

    def call_at(self, t_ns: int, fn: Callable[[], None]) -> None:
        """Run ``fn`` in the loop thread just before /clock reaches ``t_ns`` (now if already past).

        Inputs scheduled this way (a target, a wrench, a parameter change) are fully
        processed, including what they trigger downstream, before the driver steps to
        t (the loop settles them). Scheduling every input on simulated time is what
        makes a scripted run reproducible.
        """
        heapq.heappush(self._due, (int(t_ns), self._seq, fn))
        self._seq += 1

    def _run_due(self, executor) -> None:
        ran = False
        while self._due and self._due[0][0] <= self.now_ns:
            heapq.heappop(self._due)[2]()
            ran = True
        if ran:
            self.delivery.settle(executor)

    def publish(self) -> None:
        """Publish /clock = the current simulated time."""
        self._pub.publish(Clock(clock=self.now.to_msg()))

    def step(self, executor) -> None:
        """One tick: run and settle the inputs due at t, publish t and settle, advance t, pace."""
        if self.paused:  # time stands still (e.g. while discovery completes); inputs still flow
            executor.spin_once(timeout_sec=0.01)
            self._wall0 = None
            return
        self.stepping = True
        try:
            if self._wall0 is None:
                self._wall0, self._sim0 = time.monotonic(), self.now_ns
            self._run_due(executor)
            self.publish()
            self.delivery.settle(executor)
            self.now_ns += self.step_ns
            self.ticks += 1
        finally:
            self.stepping = False
        if self.real_time_factor > 0.0:
            due = self._wall0 + (self.now_ns - self._sim0) * 1e-9 / self.real_time_factor
            while (ahead := due - time.monotonic()) > 0.0:
                executor.spin_once(timeout_sec=ahead)
