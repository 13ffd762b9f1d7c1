"""Helpers for tests and scripts that talk to the nodes over real DDS.

:class:`RosHarness` owns a dedicated rclpy ``Context``, a probe node and a
single-threaded executor spun from the calling thread (``spin_until`` /
``spin_for``), so tests stay deterministic and clean up everything they create.
"""

from __future__ import annotations

import itertools
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from .. import qos
from ..topics import BY_NAME

_counter = itertools.count()
BIN = Path(sys.executable).parent
"""Where the console scripts of this environment are."""


def unique_name(prefix: str) -> str:
    """A node name unique to this process and call (``prefix_<pid>_<n>``)."""
    return f"{prefix}_{os.getpid()}_{next(_counter)}"


def _spec(topic: str) -> Any:
    """The contract's TopicSpec of ``topic``, also when namespaced (``/ns/wrench``), or None."""
    spec = BY_NAME.get(topic) or BY_NAME.get(topic.lstrip("/"))
    if spec is None:
        spec = next((s for name, s in BY_NAME.items() if topic.endswith("/" + name.lstrip("/"))), None)
    return spec


def contract_profile(topic: str) -> Any:
    """The contract's QoS profile of ``topic``, also when namespaced (``/ns/wrench``); RELIABLE if not a contract
    topic."""
    spec = _spec(topic)
    return qos.profile(spec) if spec is not None else qos.RELIABLE


def probe_profile(topic: str) -> Any:
    """A probe's subscription profile for ``topic``: the contract's, with the deep queue of a node input
    (:func:`sst_msgs_py.qos.input_profile`) on reliable topics, so a burst a loaded executor is slow to take
    is not dropped from a KEEP_LAST 10 history (matching is the same: depth is not part of it)."""
    spec = _spec(topic)
    return qos.input_profile(spec) if spec is not None else qos.RELIABLE_INPUT


def start_node(exe: str, ns: str, params_file: Any, *extra: str) -> subprocess.Popen:
    """A node's console script (beside this Python) in namespace ``/ns`` with ``--params-file`` and more
    ``--ros-args`` (``extra``); stdout and stderr piped as text."""
    cmd = [str(BIN / exe), "--ros-args", "--params-file", str(params_file), "-r", f"__ns:=/{ns}", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def _runqueue_wait_s(path: str) -> float:
    """Seconds a thread has waited for a CPU (the second field of ``/proc/.../schedstat``; 0 without it)."""
    try:
        with open(path) as f:
            return int(f.read().split()[1]) * 1e-9
    except (OSError, ValueError, IndexError):
        return 0.0


def stop_process(proc: subprocess.Popen, sig: int = signal.SIGINT, limit: float = 2.0,
                 hang: float = 60.0) -> tuple[float, str]:
    """Send ``sig``; returns (the process's own seconds to stop, what it wrote to stderr after the signal was
    sent, or to stdout when stderr goes there); callers assert their bound.

    Own seconds: the wall time from the signal to the exit less the time the process's main thread (which
    runs the shutdown) and this thread spent waiting for a CPU, from the kernel's run-queue accounting
    (``/proc/<pid>/schedstat``, read from the zombie before it is reaped). That is what a loaded host adds; a
    process that sleeps, or waits on a timeout, while stopping still shows it in full. A process still
    running ``max(hang, limit + 3)`` s of wall time after the signal is killed and the test fails."""
    import threading

    import pytest

    hang = max(hang, limit + 3.0)
    out: dict[str, str] = {}
    readers = [threading.Thread(target=lambda name=name, f=f: out.__setitem__(name, f.read()), daemon=True)
               for name, f in (("stdout", proc.stdout), ("stderr", proc.stderr)) if f is not None]
    for r in readers:
        r.start()
    me = f"/proc/self/task/{threading.get_native_id()}/schedstat"
    child = f"/proc/{proc.pid}/schedstat"
    mine0, t0, theirs0 = _runqueue_wait_s(me), time.monotonic(), _runqueue_wait_s(child)
    proc.send_signal(sig)
    exited, killed = threading.Event(), []

    def kill_if_hung() -> None:
        if not exited.wait(hang):
            killed.append(True)
            proc.kill()
    threading.Thread(target=kill_if_hung, daemon=True).start()
    os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOWAIT)  # exited, not yet reaped: its accounting is final
    theirs1, t1, mine1 = _runqueue_wait_s(child), time.monotonic(), _runqueue_wait_s(me)
    exited.set()
    proc.wait()
    for r in readers:
        r.join()
    if killed:
        pytest.fail(f"{Path(proc.args[0]).name} ignored signal {sig} for {hang:g} s")
    own = (t1 - t0) - (theirs1 - theirs0) - (mine1 - mine0)
    text = out.get("stderr", out.get("stdout", ""))  # (its stdout when stderr goes there)
    return max(0.0, own), text.decode(errors="replace") if isinstance(text, bytes) else text


class RosHarness:
    """A private rclpy context with a probe node; add nodes under test with :meth:`add`.

    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, args: list[str] | None = None) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = rclpy.create_node(unique_name("probe"), context=self.context)
        self.executor.add_node(self.probe)
        self._nodes: list[Node] = [self.probe]

    def __enter__(self) -> RosHarness:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def add(self, node: Node) -> Node:
        """Spin ``node`` on the harness executor (and destroy it on close)."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def remove(self, node: Node) -> None:
        """Stop spinning and destroy ``node``."""
        self.executor.remove_node(node)
        self._nodes.remove(node)
        node.destroy_node()

    def collect(self, msg_type: Any, topic: str, profile: Any = None) -> list:
        """Subscribe the probe to ``topic`` (:func:`probe_profile` unless ``profile``: it drops nothing reliable);
        returns the list messages land in."""
        out: list = []
        self.probe.create_subscription(msg_type, topic, out.append, profile or probe_profile(topic))
        return out

    def publisher(self, msg_type: Any, topic: str, profile: Any = None) -> Any:
        """A probe publisher on ``topic`` with the contract's QoS (unless ``profile``)."""
        return self.probe.create_publisher(msg_type, topic, profile or contract_profile(topic))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` s pass; returns the predicate's last value."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` s, dispatching whatever arrives."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))

    def burst(self, publish: Callable[[Any], None], items: list, n: int) -> None:
        """Call ``publish`` n times round-robin over ``items`` as fast as it goes, dispatching once every 50
        (so the harness's own subscriptions keep up); no wait at the end."""
        for k in range(n):
            publish(items[k % len(items)])
            if k % 50 == 0:
                self.executor.spin_once(timeout_sec=0.0)

    def wait_for_subscribers(self, publisher: Any, count: int = 1, timeout: float = 5.0) -> bool:
        """Spin until ``publisher`` has ``count`` matched subscriptions."""
        return self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout)

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 5.0) -> bool:
        """Spin until ``topic`` has ``count`` publishers (as seen by the probe)."""
        return self.spin_until(lambda: self.probe.count_publishers(topic) >= count, timeout)

    def close(self) -> None:
        """Destroy every node, the executor and the context."""
        for node in reversed(self._nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self._nodes.clear()
        self.executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=self.context)


def latest_status(diags: list, node_name: str) -> Any:
    """The newest DiagnosticStatus of ``node_name`` (named ``<node>: ...``) in a list of DiagnosticArray, or None."""
    found = [s for d in diags for s in d.status if s.name.startswith(node_name + ":")]
    return found[-1] if found else None


def status_values(status: Any) -> dict[str, str]:
    """The key-values of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in status.values}


def quat_angle(a: Any, b: Any) -> float:
    """Rotation angle in rad between two unit quaternions (x, y, z, w), by the chord formula.

    Independent of the libraries under test: tests compare orientations with it.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if np.dot(a, b) < 0:
        b = -b
    return 4.0 * math.asin(min(1.0, float(np.linalg.norm(a - b)) / 2.0))


def q_of(msg: Any) -> np.ndarray:
    """(x, y, z, w) array of a QuaternionStamped message."""
    q = msg.quaternion
    return np.array([q.x, q.y, q.z, q.w])
