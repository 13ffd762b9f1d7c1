"""``sst_play``: publish a bag's messages with their recorded timing (:class:`Player`).

The bag is validated completely (:class:`~sst_msgs_py.bag.reader.BagReader`) and
every selected topic's message type resolved *before* the first message is
published, so a bad bag or an unknown type is refused, never half played.
Messages go out as the recorded serialized bytes (no decoding), on publishers
whose reliability, durability, deadline and lifespan are the offered QoS stored
in the bag; reliable topics get KEEP_ALL history so even ``--fast`` replay never
overwrites a message a subscriber has not acknowledged.

Timing: message ``k`` is published at ``t_start + (log_time_k - log_time_0) / rate``
(sleep, then a short busy-wait for the last millisecond), ``t_start`` taken once
the first message has been read. A message that is late (the process was not
scheduled in time) goes out at once, so one stall is caught up, never carried
on. The summary line gives the median and largest lateness; the ``sst_play``
logger at debug level logs each publish with its own. ``--clock HZ`` publishes
``/clock`` with the bag time at that rate (for ``use_sim_time`` nodes).

Command line::

    sst_play BAG [--rate R | --fast] [--topics T ...] [--exclude RE] [--remap FROM:=TO ...]
             [--loop] [--clock [HZ]] [--delay S] [--wait-for-subscribers S] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import itertools
import re
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .. import qos as contract_qos
from ..console import plural, quiet_broken_pipe
from ..interruption import INTERRUPTIONS, is_interruption
from ..msg_definitions import UnknownMessageTypeError, message_class
from ..topics import CLOCK
from .metadata import INFINITE_NS
from .reader import BagError, BagReader


class PlayError(BagError):
    """A bag that cannot be played as asked (unknown type, empty selection, bad remap)."""


def _ns(t: dict[str, Any]) -> int:
    return int(t.get("sec", 0)) * 1_000_000_000 + int(t.get("nsec", 0))


def publisher_qos(profiles: list[dict[str, Any]]) -> QoSProfile:
    """The QoS to offer for a topic recorded with ``profiles`` (v9 dicts), as rosbag2 adapts it.

    RELIABLE if every recorded publisher was, TRANSIENT_LOCAL if every one was;
    finite deadline/lifespan kept; history KEEP_ALL if reliable (KEEP_LAST 10 otherwise).
    """
    if not profiles:
        profiles = [{"reliability": "reliable", "durability": "volatile"}]
    reliable = all(str(p.get("reliability", "reliable")).lower() not in ("best_effort", "2") for p in profiles)
    latched = all(str(p.get("durability", "volatile")).lower() in ("transient_local", "1") for p in profiles)
    q = QoSProfile(
        history=HistoryPolicy.KEEP_ALL if reliable else HistoryPolicy.KEEP_LAST, depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    first = profiles[0]
    for key in ("deadline", "lifespan"):
        ns = _ns(first.get(key) or {})
        if 0 < ns < INFINITE_NS:
            setattr(q, key, Duration(nanoseconds=ns))
    return q


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``['/a:=/b', 'c:=d']`` -> ``{'/a': '/b', '/c': '/d'}``; PlayError if malformed."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise PlayError(f"remap {item!r} must be FROM:=TO")
        src, dst = (s.strip() for s in item.split(":=", 1))
        if not src or not dst:
            raise PlayError(f"remap {item!r} must be FROM:=TO")
        out["/" + src.lstrip("/")] = "/" + dst.lstrip("/")
    return out


@dataclass
class PlayStats:
    """What a play published: counts per (output) topic, lateness of each publish (s), loops."""

    counts: dict[str, int] = field(default_factory=dict)
    lateness: list[float] = field(default_factory=list)
    loops: int = 0
    wall_time: float = 0.0

    @property
    def message_count(self) -> int:
        """Messages published."""
        return sum(self.counts.values())

    def lateness_summary(self) -> str:
        """``late median X ms, max Y ms`` over the timed publishes ("" if none was timed, e.g. ``--fast``)."""
        if not self.lateness:
            return ""
        return f"late median {statistics.median(self.lateness) * 1e3:.2f} ms, max {max(self.lateness) * 1e3:.2f} ms"


class Player:
    """Replay ``bag`` through publishers on ``node``; ``prepare`` validates, ``play`` publishes.

    Args:
        node: node that owns the publishers.
        bag: an opened (validated) BagReader.
        rate: time scale (2.0 = twice as fast); ignored when ``fast``.
        fast: publish as fast as possible (still in log-time order).
        topics: topic names to play (default: all; one the bag lacks is warned about and skipped, all
            lacking is an error); ``exclude``: regex of names to skip.
        remap: recorded name -> published name.
        loop: start again at the end until stopped.
        clock_hz: publish /clock from the bag time at this rate (0 = no clock).
    """

    def __init__(self, node: Node, bag: BagReader, *, rate: float = 1.0, fast: bool = False,
                 topics: Iterable[str] | None = None, exclude: str | None = None,
                 remap: dict[str, str] | None = None, loop: bool = False, clock_hz: float = 0.0) -> None:
        if not (rate > 0 and rate < float("inf")):
            raise PlayError(f"rate must be a positive number, got {rate!r}")
        if clock_hz < 0:
            raise PlayError(f"clock rate must be >= 0 Hz, got {clock_hz!r}")
        self.node, self.bag, self.rate, self.fast, self.loop, self.clock_hz = node, bag, rate, fast, loop, clock_hz
        names = list(bag.topics)
        self.missing: list[str] = []
        """Topics asked for (``topics``) that the bag does not hold: warned about, not played."""
        if topics is not None:
            wanted = {"/" + t.lstrip("/") for t in topics}
            self.missing = sorted(wanted - set(names))
            if self.missing == sorted(wanted):
                raise PlayError(f"none of the topics {self.missing} is in the bag (it has {sorted(names)})")
            if self.missing:  # as ros2 bag play does: play the others
                node.get_logger().warning(f"not in the bag, not played: {', '.join(self.missing)} "
                                          f"(it has {', '.join(sorted(names))})")
            names = [n for n in names if n in wanted]
        if exclude:
            try:
                rx = re.compile(exclude)
            except re.error as exc:
                raise PlayError(f"invalid --exclude regex {exclude!r}: {exc}") from None
            names = [n for n in names if not rx.search(n)]
        names = [n for n in names if bag.topics[n].message_count > 0]
        if not names:
            raise PlayError(f"{bag.path}: no messages to play on the selected topics")
        self.remap = dict(remap or {})
        self.selected = names
        self._publishers: dict[str, Any] = {}
        self._clock_pub = None

    def prepare(self) -> None:
        """Resolve every type and create every publisher; raises before anything is published."""
        problems = []
        classes = {}
        for name in self.selected:
            try:
                classes[name] = message_class(self.bag.topics[name].type)
            except UnknownMessageTypeError as exc:
                problems.append(f"{name}: {exc}")
        if problems:
            raise PlayError("cannot play; unresolved message types:\n  " + "\n  ".join(problems))
        for name in self.selected:
            out = self.remap.get(name, name)
            self._publishers[name] = self.node.create_publisher(
                classes[name], out, publisher_qos(self.bag.topics[name].offered_qos_profiles))
        if self.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self._clock_cls = Clock
            self._clock_pub = self.node.create_publisher(Clock, CLOCK.name, contract_qos.profile(CLOCK))

    def wait_for_subscribers(self, timeout: float, ok: Callable[[], bool] = lambda: True) -> bool:
        """Wait up to ``timeout`` s until every publisher (``/clock``'s too, with a clock) has a subscriber; True
        if they all do. The clock's first value is the bag's start: a reader that matched after it would miss it."""
        pubs = [*self._publishers.values(), *([self._clock_pub] if self._clock_pub is not None else [])]

        def matched() -> bool:
            return all(p.get_subscription_count() > 0 for p in pubs)

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and ok() and not matched():
            time.sleep(0.02)
        return matched() and self._clock_start_acked(deadline)

    def _clock_start_acked(self, deadline: float) -> bool:
        """With a clock: publish the bag's start and wait (until ``deadline``, monotonic s) until every matched
        reader has acknowledged it. /clock keeps only its last value (KEEP_LAST 1), so a reader whose side of
        discovery completes after the next tick would otherwise never see the start; play then begins there."""
        if self._clock_pub is None:
            return True
        self._publish_clock(self.bag.start_ns)
        remaining = max(0.0, deadline - time.monotonic())
        return bool(self._clock_pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9))))

    def _publish_clock(self, bag_ns: int) -> None:
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self._clock_pub.publish(msg)

    def _wait_until(self, target: float, bag_of: Callable[[float], int], ok: Callable[[], bool]) -> None:
        """Sleep until perf_counter() >= target, publishing /clock ticks meanwhile."""
        period = 1.0 / self.clock_hz if self._clock_pub is not None else None
        while ok():
            now = time.perf_counter()
            if period is not None and now >= self._next_clock:
                self._publish_clock(bag_of(now))
                self._next_clock += period * max(1, int((now - self._next_clock) / period) + 1)
            remaining = target - now
            if remaining <= 0:
                return
            wake = min(remaining, (self._next_clock - now) if period is not None else remaining, 0.05)
            if wake > 0.0015:
                time.sleep(wake - 0.001)

    def play(self, ok: Callable[[], bool] = lambda: True) -> PlayStats:
        """Publish the selection (once, or looping until ``ok()`` is False); returns statistics."""
        if not self._publishers:
            self.prepare()
        stats = PlayStats(counts={self.remap.get(n, n): 0 for n in self.selected})
        out_names = {n: self.remap.get(n, n) for n in self.selected}
        t_begin = time.perf_counter()
        try:
            self._play_passes(stats, out_names, ok)
        except INTERRUPTIONS as exc:  # Ctrl-C: stop where we are, report what was published
            if not is_interruption(exc, self.node.context):
                raise
        for pub in self._publishers.values():
            if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                try:
                    pub.wait_for_all_acked(Duration(seconds=2))
                except Exception:  # context shut down by the signal: nothing left to wait for
                    break
        stats.wall_time = time.perf_counter() - t_begin
        return stats

    def _play_passes(self, stats: PlayStats, out_names: dict[str, str], ok: Callable[[], bool]) -> None:
        start_ns = self.bag.start_ns
        log = self.node.get_logger()
        while ok():
            # the first read (the file's summary, its first chunk) happens before the clock starts, so a big
            # first chunk does not make the first messages late; each later read comes right after a publish
            messages = _primed(self.bag.messages(self.selected))
            t0 = time.perf_counter()
            self._next_clock = t0

            def bag_of(now: float, t0: float = t0) -> int:
                return start_ns + int((now - t0) * self.rate * 1e9)

            if self._clock_pub is not None:
                self._publish_clock(start_ns)
            for k, msg in enumerate(messages):
                if not ok():
                    return
                if not self.fast:
                    target = t0 + (msg.log_time_ns - start_ns) / 1e9 / self.rate
                    self._wait_until(target, bag_of, ok)
                    late = time.perf_counter() - target
                    stats.lateness.append(late)
                if self._clock_pub is not None and self.fast:
                    self._publish_clock(msg.log_time_ns)
                self._publishers[msg.topic].publish(msg.data)
                stats.counts[out_names[msg.topic]] += 1
                if not self.fast and log.is_enabled_for(LoggingSeverity.DEBUG):
                    log.debug(f"published {out_names[msg.topic]} #{k} {late * 1e3:.3f} ms late")
            stats.loops += 1
            if not self.loop:
                return


def _primed(messages: Iterator[Any]) -> Iterator[Any]:
    """``messages`` (never None) with its first item already read (an empty iterator stays empty)."""
    first = next(messages, None)
    return iter(()) if first is None else itertools.chain((first,), messages)


def split_ros_args(args: list[str]) -> tuple[list[str], list[str]]:
    """Split ``args`` into own arguments and the ``--ros-args ... [--]`` sections (kept for rclpy).

    Unlike rclpy's ``remove_ros_args`` this keeps bare ``FROM:=TO`` tokens (``--remap`` values).
    """
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for token in args:
        if token == "--ros-args":
            inside = True
            ros.append(token)
        elif inside and token == "--":
            inside = False
        elif inside:
            ros.append(token)
        else:
            own.append(token)
    return own, ros


def build_parser() -> argparse.ArgumentParser:
    """The ``sst_play`` argument parser."""
    p = argparse.ArgumentParser(prog="sst_play", description="Replay a rosbag2 MCAP bag with its recorded timing.")
    p.add_argument("bag", help="bag directory or .mcap file")
    g = p.add_mutually_exclusive_group()
    g.add_argument("-r", "--rate", type=float, default=1.0, help="time scale factor (default 1.0)")
    g.add_argument("--fast", action="store_true", help="publish as fast as possible")
    p.add_argument("--topics", nargs="+", help="play only these topics")
    p.add_argument("--exclude", help="skip topics whose name matches this regex")
    p.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM under the name TO")
    p.add_argument("-l", "--loop", action="store_true", help="play again and again until stopped")
    p.add_argument("--clock", type=float, nargs="?", const=100.0, default=0.0, metavar="HZ",
                   help="publish /clock from the bag time at HZ (default 100 when given)")
    p.add_argument("-d", "--delay", type=float, default=0.0, help="wait this long (s) before playing")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds until every topic (/clock too, with --clock) has a subscriber")
    return p


@quiet_broken_pipe
def main(args: list[str] | None = None) -> int:
    """Console script ``sst_play``."""
    argv = sys.argv if args is None else ["sst_play", *args]
    own, ros = split_ros_args(argv[1:])
    ns = build_parser().parse_args(own)
    try:
        bag = BagReader(ns.bag)
        remap = parse_remaps(ns.remap)
    except BagError as exc:
        print(f"sst_play: error: {exc}", file=sys.stderr)
        return 1
    rclpy.init(args=["sst_play", *ros])
    node = None
    status = 0
    try:
        node = rclpy.create_node("sst_play")
        player = Player(node, bag, rate=ns.rate, fast=ns.fast, topics=ns.topics, exclude=ns.exclude,
                        remap=remap, loop=ns.loop, clock_hz=ns.clock)
        player.prepare()
        ok = node.context.ok
        if ns.wait_for_subscribers > 0 and not player.wait_for_subscribers(ns.wait_for_subscribers, ok):
            print(f"sst_play: warning: not every topic has a subscriber after {ns.wait_for_subscribers} s",
                  file=sys.stderr)
        end = time.monotonic() + ns.delay
        while ok() and time.monotonic() < end:
            time.sleep(0.01)
        stats = player.play(ok)
        late = stats.lateness_summary()
        print(f"sst_play: published {plural(stats.message_count, 'message')} on {plural(len(stats.counts), 'topic')} "
              f"in {stats.wall_time:.3f} s ({plural(stats.loops, 'pass', 'passes')})"
              f"{'; ' + late if late else ''}", flush=True)
    except BagError as exc:
        print(f"sst_play: error: {exc}", file=sys.stderr)
        status = 1
    except INTERRUPTIONS as exc:  # Ctrl-C, also while the node was being made or prepared
        if not is_interruption(exc):
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
