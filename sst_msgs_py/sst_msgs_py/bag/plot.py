"""``sst_bag plot``: one PNG of a run: actuator angles commanded vs measured, tracking error, deflection.

Panels (time in s from the bag start, log time):

1. gamma_i commanded (``actuator_commands``, dashed) and measured (``joint_states``, solid), rad;
2. tracking error norm ``|tracking_error|`` (rotation vector, rad);
3. deflection ``delta_phi`` components and norm (``deflection``, rad).

Topics are found by their last name component (any namespace) and type; a panel
whose topics are missing from the bag says so, and the note is returned.
Messages are decoded from the bag's own schemas (mcap-ros2-support), no rclpy.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import numpy as np

from ..topics import ACTUATOR_COMMANDS, DEFLECTION, JOINT_NAMES, JOINT_STATES, TRACKING_ERROR, TopicSpec
from .reader import BagReader


def find_topic(bag: BagReader, spec: TopicSpec) -> str | None:
    """The bag topic for contract topic ``spec``: same last name component(s) and type; None if absent."""
    suffix = "/" + spec.name.lstrip("/")
    matches = [t.name for t in bag.topics.values() if t.name.endswith(suffix) and t.type == spec.type]
    return min(matches, key=len) if matches else None


def joint_series(bag: BagReader, topic: str, names: Iterable[str] = JOINT_NAMES) -> tuple[np.ndarray, np.ndarray]:
    """``(t, q)``: log times (ns, shape (N,)) and positions (rad, shape (N, 3)) of a JointState topic.

    Positions are ordered by ``names`` when the message names them; else taken in
    message order; missing values are NaN.
    """
    names = list(names)
    times, rows = [], []
    for _topic, t, msg in bag.decoded_messages([topic]):
        row = np.full(len(names), np.nan)
        index = {n: k for k, n in enumerate(msg.name)}
        for j, n in enumerate(names):
            k = index.get(n, j if not msg.name else None)
            if k is not None and k < len(msg.position):
                row[j] = msg.position[k]
        times.append(t)
        rows.append(row)
    return np.asarray(times, dtype=np.int64), np.asarray(rows, dtype=float).reshape(-1, len(names))


def vector_series(bag: BagReader, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, v)``: log times (ns, (N,)) and vectors ((N, 3)) of a Vector3Stamped topic."""
    times, rows = [], []
    for _topic, t, msg in bag.decoded_messages([topic]):
        times.append(t)
        rows.append((msg.vector.x, msg.vector.y, msg.vector.z))
    return np.asarray(times, dtype=np.int64), np.asarray(rows, dtype=float).reshape(-1, 3)


def plot_bag(bag: BagReader, output: str | os.PathLike[str]) -> list[str]:
    """Write the PNG ``output``; returns notes about topics that were missing (and skipped)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    notes: list[str] = []
    t0 = bag.start_ns
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True, constrained_layout=True)
    colors = ("tab:blue", "tab:orange", "tab:green")

    ax = axes[0]
    cmd, meas = find_topic(bag, ACTUATOR_COMMANDS), find_topic(bag, JOINT_STATES)
    for label, topic, style in (("commanded", cmd, "--"), ("measured", meas, "-")):
        if topic is None:
            notes.append(f"no {label} joint topic ({'actuator_commands' if label == 'commanded' else 'joint_states'})"
                         " in the bag: skipped")
            continue
        t, q = joint_series(bag, topic)
        for j in range(3):
            ax.plot((t - t0) / 1e9, q[:, j], style, color=colors[j], lw=1.2 if style == "-" else 1.0,
                    label=f"{JOINT_NAMES[j]} {label}")
    ax.set_ylabel("actuator angle γ (rad)")
    ax.set_title("γ commanded (dashed) vs measured (solid)")
    _finish(ax, cmd or meas, "actuator_commands / joint_states")

    ax = axes[1]
    topic = find_topic(bag, TRACKING_ERROR)
    if topic is None:
        notes.append("no tracking_error in the bag: skipped")
    else:
        t, v = vector_series(bag, topic)
        ax.plot((t - t0) / 1e9, np.linalg.norm(v, axis=1), color="tab:red", lw=1.2, label="|tracking error|")
    ax.set_ylabel("tracking error (rad)")
    ax.set_title("tracking error: norm of the rotation vector from measured to target")
    _finish(ax, topic, "tracking_error")

    ax = axes[2]
    topic = find_topic(bag, DEFLECTION)
    if topic is None:
        notes.append("no deflection in the bag: skipped")
    else:
        t, v = vector_series(bag, topic)
        s = (t - t0) / 1e9
        for j, axis in enumerate("xyz"):
            ax.plot(s, v[:, j], color=colors[j], lw=1.0, label=f"δφ_{axis}")
        ax.plot(s, np.linalg.norm(v, axis=1), color="k", lw=1.4, label="|δφ|")
    ax.set_ylabel("deflection δφ (rad)")
    ax.set_title("deflection under load (stiffness model)")
    ax.set_xlabel("time since bag start (s)")
    _finish(ax, topic, "deflection")

    fig.suptitle(f"{bag.path.name}: {bag.message_count} messages, {bag.duration_ns / 1e9:.2f} s")
    fig.savefig(output, dpi=110)
    plt.close(fig)
    return notes


def _finish(ax, present: str | None, what: str) -> None:
    if present is None:
        ax.text(0.5, 0.5, f"no {what} in this bag", ha="center", va="center", transform=ax.transAxes,
                color="0.4")
    else:
        ax.legend(loc="best", fontsize=8, ncol=2, framealpha=0.8)
    ax.grid(True, alpha=0.3)
