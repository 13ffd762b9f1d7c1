"""Delivery counts: the point in a run where every message published in the process has been handled.

:class:`Delivery` wraps ``publish`` of every publisher and the callback of every
subscription of the nodes it tracks, and counts per topic what was published and
what each subscription handled. :meth:`Delivery.settle` spins the executor until
every subscription has handled every message published on its topic: a point in
the run that does not depend on DDS latencies or on how busy the machine is. The
simulated clock (:class:`~sst_bringup.sim_clock.SimClock`) settles after the inputs
due at a tick and after each tick, so a run on simulated time is reproducible
message for message.

Only what is published *in the process* is counted (messages from other processes
cannot be waited on). A message that never arrives (a best-effort sample lost, a
reader not yet matched) ends a settle after ``timeout`` s: it is counted in
``settle_timeouts``, logged once, and forgiven so that later settles are not held
up by it.
"""

from __future__ import annotations

import time
from typing import Any

IGNORED_TOPICS = ("/rosout", "/parameter_events")
"""Topics not counted (rclpy's own, with readers outside the process)."""


class Delivery:
    """Counts publishes per topic and handled messages per subscription of the tracked nodes.

    Publishers and subscriptions a tracked node creates later (a lifecycle transition, the
    recorder discovering a topic, a time source) are wrapped at the next settle; destroyed
    subscriptions are forgotten.

    Args:
        timeout: longest wall wait of one :meth:`settle` in s.
        logger: where the first timeout is reported (an rclpy logger; None = silent).
    """

    ENTITY_METHODS = ("create_publisher", "create_subscription", "destroy_publisher", "destroy_subscription",
                      "create_lifecycle_publisher", "destroy_lifecycle_publisher")
    """Node methods after which the node's publishers and subscriptions are scanned again."""

    def __init__(self, timeout: float = 1.0, logger: Any = None) -> None:
        if not timeout > 0.0:
            raise ValueError(f"settle timeout must be > 0 s, got {timeout!r}")
        self.timeout = float(timeout)
        self.logger = logger
        self.published: dict[str, int] = {}
        self.settle_timeouts = 0
        self._nodes: list[Any] = []
        self._pubs: set[int] = set()
        self._subs: dict[int, tuple[Any, str, str, list[int]]] = {}  # id -> (sub, topic, node name, [count])
        self._dirty = False
        self._shapes: list[tuple[int, ...]] = []  # per node: ids of its publishers and subscriptions, last scan

    # ------------------------------------------------------------------ tracking
    def track(self, node: Any) -> None:
        """Count ``node``'s publishers and subscriptions (call before the executor spins it)."""
        if any(n is node for n in self._nodes):
            return
        self._nodes.append(node)
        self._shapes.append(())
        for name in self.ENTITY_METHODS:  # a scan only after one of these ran, not every settle
            method = getattr(node, name, None)
            if method is not None:
                setattr(node, name, self._marking(method))
        self._dirty = True
        self.refresh()

    def _marking(self, method: Any) -> Any:
        def marked(*args: Any, **kwargs: Any) -> Any:
            try:
                return method(*args, **kwargs)
            finally:
                self._dirty = True
        return marked

    def refresh(self) -> None:
        """Wrap publishers and subscriptions created since the last call; forget destroyed subscriptions."""
        if not self._dirty:
            return
        self._dirty = False
        changed = False
        for k, node in enumerate(self._nodes):
            pubs, subs = list(node.publishers), list(node.subscriptions)
            shape = (*map(id, pubs), -1, *map(id, subs))
            if self._shapes[k] == shape:
                continue
            changed = True
            self._shapes[k] = shape
            for pub in pubs:
                if id(pub) not in self._pubs and pub.topic_name not in IGNORED_TOPICS:
                    self._wrap_publisher(pub)
            for sub in subs:
                if id(sub) not in self._subs and sub.topic_name not in IGNORED_TOPICS:
                    self._wrap_subscription(node.get_name(), sub)
        if changed:
            live = {id(s) for node in self._nodes for s in node.subscriptions}
            for key in [k for k in self._subs if k not in live]:
                del self._subs[key]

    def _wrap_publisher(self, pub: Any) -> None:
        self._pubs.add(id(pub))
        publish, topic, counts = pub.publish, pub.topic_name, self.published
        counts.setdefault(topic, 0)

        def counted(msg: Any) -> None:
            if getattr(pub, "is_activated", True):  # an inactive lifecycle publisher sends nothing
                counts[topic] += 1
            publish(msg)
        pub.publish = counted

    def _wrap_subscription(self, node_name: str, sub: Any) -> None:
        # a reader made mid-run never gets what was published before it: count from now
        count = [self.published.get(sub.topic_name, 0)]
        self._subs[id(sub)] = (sub, sub.topic_name, node_name, count)
        callback = sub.callback

        def counted(msg: Any) -> None:
            count[0] += 1
            callback(msg)
        sub.callback = counted

    # ------------------------------------------------------------------ settling
    def pending(self) -> list[str]:
        """``node: topic (handled of published)`` for every subscription still behind."""
        published = self.published
        return [f"{node}: {topic} ({count[0]} of {published[topic]})"
                for _sub, topic, node, count in self._subs.values() if count[0] < published.get(topic, 0)]

    def _behind(self) -> bool:
        published = self.published
        return any(count[0] < published.get(topic, 0) for _sub, topic, _node, count in self._subs.values())

    def settle(self, executor: Any, timeout: float | None = None) -> bool:
        """Spin ``executor`` (from the loop thread) until nothing is pending; False if it timed out.

        On a timeout (``timeout`` s, default :attr:`timeout`) the missing messages are
        taken as lost: ``settle_timeouts`` grows, the first one is logged, and the
        counts are brought level so that the next settle does not wait for them.
        """
        self.refresh()
        if not self._behind():
            return True
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while self._behind():
            if time.monotonic() > deadline:
                self._give_up()
                return False
            executor.spin_once(timeout_sec=0.001)
        return True

    def _give_up(self) -> None:
        pending = self.pending()
        self.settle_timeouts += 1
        if self.settle_timeouts == 1 and self.logger is not None:
            self.logger.warning(f"messages not delivered within {self.timeout} s (a best-effort sample lost, "
                                f"or a reader not matched yet), continuing: {'; '.join(pending)} "
                                "(counted in settle_timeouts; logged once)")
        published = self.published
        for _sub, topic, _node, count in self._subs.values():
            count[0] = max(count[0], published.get(topic, 0))
