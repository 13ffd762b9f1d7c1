"""The Foxglove layout of the suite (``sst_bringup/config/foxglove_layout.json``), built with ``foxglove.layouts``.

Left: a 3D panel in ``sst_base`` showing the bridge's ``/device_scene`` and
``/device_frames`` (live) and viz_node's ``/markers`` (live and in bags). Right, one
above the other: gamma commanded (``/actuator_commands``) vs measured
(``/joint_states``); the tracking error; the predicted deflection; the target_status
log (one state band per message text) with the latest status; the diagnostics.
Topic names are the bag's (no namespace), so the layout opens a committed bag too.

Regenerate with ``python -m sst_bringup.foxglove_layout [-o FILE]`` (the test checks the
committed file is what this module builds).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import foxglove.layouts as fl

from sst_msgs_py import topics

from .foxglove_bridge import FRAMES_TOPIC, SCENE_TOPIC

LAYOUT_FILE = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
COLOURS = ("#e6194b", "#3cb44b", "#4363d8")


def _t(spec: topics.TopicSpec) -> str:
    return "/" + spec.name.lstrip("/")


def _vector_plot(spec: topics.TopicSpec, what: str) -> fl.PlotPanel:
    return fl.PlotPanel(title=f"{spec.name} ({what})", config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{_t(spec)}.vector.{c}", label=f"{spec.name} {c}", color=col,
                             timestamp_method="headerStamp") for c, col in zip("xyz", COLOURS, strict=True)],
        show_legend=True, x_axis_val="timestamp"))


def build_layout(base_frame: str = topics.BASE_FRAME) -> fl.Layout:
    """The layout (see the module docstring)."""
    gamma = [fl.PlotSeries(value=f"{_t(topics.ACTUATOR_COMMANDS)}.position[{i}]", label=f"gamma_{i + 1} commanded",
                           color=COLOURS[i], line_style="dashed", timestamp_method="receiveTime")
             for i in range(3)]
    gamma += [fl.PlotSeries(value=f"{_t(topics.JOINT_STATES)}.position[{i}]", label=f"gamma_{i + 1} measured",
                            color=COLOURS[i], timestamp_method="receiveTime") for i in range(3)]
    three_d = fl.ThreeDeePanel(title="device", config=fl.ThreeDeeConfig(
        follow_tf=base_frame, fixed_frame=base_frame, follow_mode="follow-pose",
        camera_state=fl.ThreeDeeCameraState(distance=4.0, phi=60.0, theta_offset=45.0, perspective=True),
        scene=fl.BaseRendererSceneSettings(transforms=fl.BaseRendererTransforms(
            visible=True, show_label=True, axis_size=0.3)),
        topics={f"/{SCENE_TOPIC}": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                _t(topics.MARKERS): fl.BaseRendererRosMarkerTopicSettings(visible=True)},
        layers={"grid": fl.BaseRendererGridLayerSettings(instance_id="grid", visible=True, frame_id=base_frame,
                                                         size=4.0, divisions=8)},
    ))
    status = fl.StateTransitionsPanel(title="target_status", config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=f"{_t(topics.TARGET_STATUS)}.message", label="target_status")]))
    latest = fl.RawMessagesPanel(title="latest target_status",
                                 config=fl.RawMessagesConfig(topic_path=_t(topics.TARGET_STATUS), expansion="all"))
    diagnostics = fl.DiagnosticsSummaryPanel(config=fl.DiagnosticsSummaryConfig(
        topic_to_render=topics.DIAGNOSTICS.name, sort_by_level=True))
    right = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(content=fl.PlotPanel(title="gamma commanded vs measured (rad)",
                                          config=fl.PlotConfig(paths=gamma, show_legend=True, x_axis_val="timestamp"))),
        fl.SplitItem(content=_vector_plot(topics.TRACKING_ERROR, "rad, base frame")),
        fl.SplitItem(content=_vector_plot(topics.DEFLECTION, "rad, base frame")),
        fl.SplitItem(content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(proportion=2, content=status), fl.SplitItem(content=latest)])),
        fl.SplitItem(proportion=0.7, content=diagnostics),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.2, content=three_d), fl.SplitItem(content=right)]))


def layout_json(base_frame: str = topics.BASE_FRAME) -> str:
    """The layout as indented JSON (what the committed file holds)."""
    return json.dumps(json.loads(build_layout(base_frame).to_json()), indent=2) + "\n"


def layout_topics(layout: dict) -> set[str]:
    """Every topic a layout's panels read (the first path component of each expression, and 3D topic keys)."""
    found: set[str] = set()

    def walk(node: object, key: str = "") -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "topics" and isinstance(v, dict):
                    found.update(v)
                walk(v, k)
        elif isinstance(node, list):
            for v in node:
                walk(v, key)
        elif isinstance(node, str) and key in {"value", "topicPath", "topicToRender"} and node.startswith("/"):
            found.add(node.split(".", 1)[0])
    walk(layout)
    return found


__all__ = ["FRAMES_TOPIC", "LAYOUT_FILE", "build_layout", "layout_json", "layout_topics"]


def main(argv: list[str] | None = None) -> int:
    """Write the layout file."""
    p = argparse.ArgumentParser(description="Write the suite's Foxglove layout JSON.")
    p.add_argument("-o", "--output", type=Path, default=LAYOUT_FILE)
    p.add_argument("--base-frame", default=topics.BASE_FRAME)
    ns = p.parse_args(argv)
    ns.output.write_text(layout_json(ns.base_frame))
    print(ns.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
