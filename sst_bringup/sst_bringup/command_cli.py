"""``sst_command``: command the device from the pip environment (no ``ros2`` CLI there).

    sst_command target --zyz 45 54.7356 0          # ZYZ Euler angles in degrees
    sst_command target --quat 0.1 0.2 0.3 0.927    # (x, y, z, w)
    sst_command wrench --torque 0 0 10 --frame sst_base
    sst_command wrench --torque 0 0 10 --repeat 50 --rate 10
    sst_command trajectory sweep.csv --wait       # timed orientations (CSV or YAML), see docs/motion.md
    sst_command twist --angular 0 0 0.2 --duration 2 --frame sst_tool

``target`` publishes one target so that no reader of ``target_orientation`` misses it, then waits
for its ``target_status`` (accepted, or the rejection reason) and prints it; exit status 0 when
accepted, 1 when rejected, 3 when no ik_node answered in time or the target could not be delivered
to every reader. DDS discovery is asynchronous on both sides, so before publishing it waits until
its publisher has matched every subscription of the topic that the graph shows (ik_node or
compensator_node, fk_node, a recorder, a Foxglove bridge with a client on the channel) and the
graph has shown nothing new for ``--settle`` s (default 3.5: Fast DDS announces a participant every 3 s, and
one that missed this one's first announcements is discovered only then); after publishing it waits until every reliable
reader has acknowledged the target (``Publisher.wait_for_all_acked``: a reader acknowledges only
once it has matched the writer and holds the sample) before the publisher goes away.
``wrench`` publishes a tool wrench (WrenchStamped) once or repeatedly, with progress.
``trajectory`` publishes a file's timed orientations as one MultiDOFJointTrajectory on
``target_trajectory`` the same way and prints its status (accepted or the refusal; with ``--wait`` it
waits for "done" or a stop, printing the progress); exit 0 / 1 / 3 as ``target``, 2 for a file it cannot
read. ``twist`` streams one angular velocity on ``target_twist`` for ``--duration`` s at ``--rate`` Hz
(the servo brings the set-point to rest after the stream stops).
``--namespace`` addresses a namespaced device. Under a full ROS install see the README for
``ros2 topic pub`` lines that cannot lose a target.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import rclpy
from builtin_interfaces.msg import Duration as DurationMsg
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion, Transform, TwistStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from sst_msgs_py.console import plural, quiet_broken_pipe
from sst_msgs_py.conversions import array_to_quaternion, array_to_vector3
from sst_msgs_py.interruption import INTERRUPTIONS, is_interruption
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from sst_kinematics import matrix_from_zyz, quaternion_from_matrix
from sst_msgs_py import qos, topics

from .trajectory_file import read_trajectory_file

_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def _topic(namespace: str, spec: topics.TopicSpec) -> str:
    ns = namespace.strip("/")
    return f"/{ns}/{spec.name}" if ns else spec.name


SETTLE_S = 3.5
"""Default ``--settle``, s: how long the graph must show no new reader or node before a target is published.

Longer than Fast DDS's participant announcement period (3 s): a participant that missed this one's initial
announcements (with several on one host, measured: up to 3.4 s) is discovered only at its next one."""


def _graph_signature(node, pub, status_sub=None) -> tuple:
    """What discovery has shown so far: matches, the topic's subscriptions, the answering publisher, the nodes."""
    return (pub.get_subscription_count(), len(node.get_subscriptions_info_by_topic(pub.topic_name)),
            status_sub.get_publisher_count() if status_sub is not None else 0,
            tuple(sorted(node.get_node_names_and_namespaces())))


def wait_for_readers(node, pub, executor, *, timeout_s: float, settle_s: float,
                     status_sub=None) -> tuple[int, int, bool]:
    """Spin until ``pub`` has matched every subscription of its topic the graph shows (at least one; and
    ``status_sub`` a publisher) and the graph has stayed unchanged for ``settle_s``.

    Returns (matched, known, settled); at ``timeout_s`` it returns whatever the state, ``settled`` False.
    The graph is what this participant has discovered: a reader whose participant has not been discovered
    yet is not in it, so matching the readers known at the first match is not enough (one discovered a
    moment later would miss the message: the topics are volatile).
    """
    print(f"sst_command: waiting until every reader of {pub.topic_name} has matched (discovery quiet for "
          f"{settle_s:g} s, at most {timeout_s:g} s)", file=sys.stderr, flush=True)
    start = time.monotonic()
    deadline = start + timeout_s
    last, stable_since = None, start
    while True:
        now = time.monotonic()
        signature = _graph_signature(node, pub, status_sub)
        if signature != last:
            last, stable_since = signature, now
        matched, known, answering = signature[0], signature[1], signature[2]
        ready = matched >= 1 and matched >= known and (status_sub is None or answering >= 1)
        if ready and now - stable_since >= settle_s:
            return matched, known, True
        if now >= deadline:
            return matched, known, False
        executor.spin_once(timeout_sec=0.02)


def _delivery_problem(topic: str, matched: int, known: int, what: str) -> str | None:
    if matched == 0:
        return f"sst_command: no subscriber on {topic} (is {what} running?)"
    if matched < known:
        return (f"sst_command: {topic}: matched {matched} of the {known} subscriptions the graph shows "
                "(incompatible QoS, or discovery still under way: try a longer --timeout); nothing published")
    return None


def _publish_for_status(args: argparse.Namespace, node, executor, spec: topics.TopicSpec, msg_type, msg,
                        statuses: list[DiagnosticStatus]) -> int | None:
    """Publish ``msg`` on ``spec`` so that no reader misses it and wait for its first ``target_status`` (into
    ``statuses``, printed): None when it came and every reader acknowledged, else the exit status 3."""
    status_sub = node.create_subscription(DiagnosticStatus, _topic(args.namespace, topics.TARGET_STATUS),
                                          statuses.append, qos.profile(topics.TARGET_STATUS))
    pub = node.create_publisher(msg_type, _topic(args.namespace, spec), qos.profile(spec))
    matched, known, settled = wait_for_readers(node, pub, executor, timeout_s=args.timeout, settle_s=args.settle,
                                               status_sub=status_sub)
    problem = _delivery_problem(pub.topic_name, matched, known, "ik_node")
    if problem:
        print(problem, file=sys.stderr)
        return 3
    if not settled:
        print(f"sst_command: the graph was still changing after {args.timeout:g} s; publishing to the "
              f"{plural(matched, 'reader')} matched", file=sys.stderr)
    if status_sub.get_publisher_count() == 0:
        print(f"sst_command: nothing publishes {status_sub.topic_name} (is ik_node running?)", file=sys.stderr)
        return 3
    pub.publish(msg)
    # every reliable reader acknowledges the sample once it has matched this writer and holds it; until then
    # the writer must stay (a reader that matches late is repaired from the writer's history)
    acked = pub.wait_for_all_acked(Duration(nanoseconds=int(args.timeout * 1e9)))
    deadline = time.monotonic() + args.timeout
    while not statuses and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    if not acked:
        print(f"sst_command: not every reader of {pub.topic_name} acknowledged the message within "
              f"{args.timeout:g} s", file=sys.stderr)
    if not statuses:
        print(f"sst_command: published on {pub.topic_name} but no target_status came back", file=sys.stderr)
        return 3
    _print_status(statuses[0])
    return None if acked else 3


def _print_status(status: DiagnosticStatus) -> int:
    """Print one status; its level as an int."""
    level = int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)
    print(f"{_LEVELS.get(level, level)}: {status.message}")
    for kv in status.values:
        print(f"  {kv.key}: {kv.value}")
    return level


def _level(status: DiagnosticStatus) -> int:
    return int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)


def _cmd_target(args: argparse.Namespace, node, executor) -> int:
    if args.zyz is not None:
        q = quaternion_from_matrix(matrix_from_zyz(*(math.radians(a) for a in args.zyz)))
    else:
        q = args.quat  # sent as given: ik_node validates and reports
    statuses: list[DiagnosticStatus] = []
    failed = _publish_for_status(args, node, executor, topics.TARGET_ORIENTATION, Quaternion,
                                 array_to_quaternion(q), statuses)
    if failed is not None:
        return failed
    return 0 if _level(statuses[0]) == 0 else 1


def _cmd_wrench(args: argparse.Namespace, node, executor) -> int:
    from tqdm import tqdm

    pub = node.create_publisher(WrenchStamped, _topic(args.namespace, topics.WRENCH), qos.profile(topics.WRENCH))
    matched, known, _settled = wait_for_readers(node, pub, executor, timeout_s=args.timeout, settle_s=args.settle)
    problem = _delivery_problem(pub.topic_name, matched, known, "stiffness_node")
    if problem:
        print(problem, file=sys.stderr)
        return 3
    span = (args.repeat - 1) / args.rate
    if args.repeat > 1:
        print(f"sst_command: publishing {plural(args.repeat, 'wrench', 'wrenches')} on {pub.topic_name} at "
              f"{args.rate:g} Hz ({span:.1f} s) to {plural(matched, 'reader')}", file=sys.stderr, flush=True)
    with tqdm(total=args.repeat, unit="wrench", disable=args.repeat == 1 or None, file=sys.stderr,
              leave=False) as bar:
        start = time.monotonic()  # wrench k is due at start + k / rate
        for i in range(args.repeat):
            msg = WrenchStamped()
            msg.header.frame_id = args.frame
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.wrench.force = array_to_vector3(args.force)
            msg.wrench.torque = array_to_vector3(args.torque)
            pub.publish(msg)
            bar.update()
            if i + 1 < args.repeat:
                end = start + (i + 1) / args.rate
                while time.monotonic() < end:
                    executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
    took = time.monotonic() - start
    print(f"published {plural(args.repeat, 'wrench', 'wrenches')} on {pub.topic_name} in frame {args.frame}"
          + (f" over {took:.1f} s" if args.repeat > 1 else "") + f" ({plural(matched, 'reader')})")
    return 0


def trajectory_message(quats, times, frame: str) -> MultiDOFJointTrajectory:
    """The MultiDOFJointTrajectory of timed orientations (n, 4) (x, y, z, w) at times (n,) s, one joint."""
    msg = MultiDOFJointTrajectory(joint_names=["platform"])
    msg.header.frame_id = frame
    for q, t in zip(quats, times):
        sec = math.floor(t)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(rotation=array_to_quaternion(q))],
            time_from_start=DurationMsg(sec=int(sec), nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))))
    return msg


def _cmd_trajectory(args: argparse.Namespace, node, executor) -> int:
    try:
        quats, times = read_trajectory_file(args.file)
    except (OSError, ValueError) as exc:
        print(f"sst_command: {exc}", file=sys.stderr)
        return 2
    statuses: list[DiagnosticStatus] = []
    failed = _publish_for_status(args, node, executor, topics.TARGET_TRAJECTORY, MultiDOFJointTrajectory,
                                 trajectory_message(quats, times, args.frame), statuses)
    if failed is not None:
        return failed
    if _level(statuses[0]) != 0:
        return 1
    if not args.wait:
        return 0
    deadline = time.monotonic() + float(times.max(initial=0.0)) + args.timeout
    seen = 1
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        for status in statuses[seen:]:
            if status.message == "executing":
                vals = {kv.key: kv.value for kv in status.values}
                print(f"executing: point {vals.get('point')}, {float(vals.get('fraction', 0)):.0%} of the way to the"
                      f" next, {float(vals.get('time_left', 0)):.2f} s left")
            else:
                level = _print_status(status)
                if status.message == "done" or status.message.startswith("stopped"):
                    return 0 if level == 0 and status.message == "done" else 1
        seen = len(statuses)
    print("sst_command: the trajectory did not finish in time", file=sys.stderr)
    return 3


def _cmd_twist(args: argparse.Namespace, node, executor) -> int:
    pub = node.create_publisher(TwistStamped, _topic(args.namespace, topics.TARGET_TWIST), qos.profile(topics.TARGET_TWIST))
    matched, known, _settled = wait_for_readers(node, pub, executor, timeout_s=args.timeout, settle_s=args.settle)
    problem = _delivery_problem(pub.topic_name, matched, known, "ik_node")
    if problem:
        print(problem, file=sys.stderr)
        return 3
    n = max(1, round(args.duration * args.rate))
    for _ in range(n):
        msg = TwistStamped()
        msg.header.frame_id = args.frame
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.twist.angular = array_to_vector3(args.angular)
        pub.publish(msg)
        end = time.monotonic() + 1.0 / args.rate
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
    print(f"published {n} twist(s) on {pub.topic_name} in frame {args.frame}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sst_command",
        description="Command the device: publish a target orientation and print its target_status, or "
                    "publish a tool wrench. Waits until every reader of the topic has matched, so none misses it.")
    parser.add_argument("--namespace", default="", help="namespace of the device (default: none)")
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="seconds to wait for the nodes and for discovery to settle (default 10)")
    parser.add_argument("--settle", type=float, default=SETTLE_S,
                        help=f"seconds the graph must show no new reader or node before publishing "
                             f"(default {SETTLE_S:g}: longer than Fast DDS's 3 s participant announcement period)")
    sub = parser.add_subparsers(dest="command", required=True)
    t = sub.add_parser("target", help="publish one target orientation and print its status",
                       description="Publish one target orientation and print its target_status "
                                   "(exit 0 accepted, 1 rejected, 3 not answered or not delivered).")
    g = t.add_mutually_exclusive_group(required=True)
    g.add_argument("--zyz", type=float, nargs=3, metavar=("THETA", "PHI", "PSI"), help="ZYZ Euler angles, deg")
    g.add_argument("--quat", type=float, nargs=4, metavar=("X", "Y", "Z", "W"), help="quaternion (x, y, z, w)")
    t.set_defaults(func=_cmd_target)
    w = sub.add_parser("wrench", help="publish a tool wrench", description="Publish a tool wrench once or repeatedly.")
    w.add_argument("--torque", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"), help="N m")
    w.add_argument("--force", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"), help="N")
    w.add_argument("--frame", default=topics.BASE_FRAME, help=f"frame id ({topics.BASE_FRAME} or {topics.TOOL_FRAME})")
    w.add_argument("--repeat", type=int, default=1, help="how many times to publish (default 1)")
    w.add_argument("--rate", type=float, default=10.0, help="Hz when repeating (default 10)")
    w.set_defaults(func=_cmd_wrench)
    tr = sub.add_parser("trajectory", help="publish timed orientations from a CSV/YAML file and print the status")
    tr.add_argument("file", help="CSV (t,x,y,z,w or t,theta,phi,psi in deg) or YAML (see docs/motion.md)")
    tr.add_argument("--frame", default=topics.BASE_FRAME, help=f"header frame id (default {topics.BASE_FRAME})")
    tr.add_argument("--wait", action="store_true", help="wait until done (or stopped), printing the progress")
    tr.set_defaults(func=_cmd_trajectory)
    tw = sub.add_parser("twist", help="stream an angular velocity (velocity servoing)")
    tw.add_argument("--angular", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"), help="rad/s")
    tw.add_argument("--frame", default=topics.BASE_FRAME, help=f"{topics.BASE_FRAME} or {topics.TOOL_FRAME}")
    tw.add_argument("--duration", type=float, default=1.0, help="seconds to stream (default 1)")
    tw.add_argument("--rate", type=float, default=50.0, help="Hz (default 50)")
    tw.set_defaults(func=_cmd_twist)
    return parser


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if (getattr(args, "repeat", 1) < 1 or getattr(args, "rate", 1.0) <= 0.0 or args.timeout <= 0.0 or args.settle < 0
            or getattr(args, "duration", 1.0) <= 0.0):
        print("sst_command: --repeat must be >= 1, --rate, --duration and --timeout > 0, --settle >= 0",
              file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node("sst_command")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        return args.func(args, node, executor)
    except INTERRUPTIONS as exc:  # Ctrl-C, also as an RCLError of a publish or wait the signal's shutdown cut short
        if not is_interruption(exc):
            raise
        return 130
    finally:
        executor.shutdown(timeout_sec=0.5)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
