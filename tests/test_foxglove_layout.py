"""The committed Foxglove layout: what foxglove.layouts builds, on the bridge's and the contract's topics,
and every plotted field exists in the committed bags' own schemas (so the layout opens a bag too)."""

import json
import re
from pathlib import Path

from mcap.reader import make_reader
from sst_bringup.foxglove_bridge import FRAMES_TOPIC, SCENE_TOPIC
from sst_bringup.foxglove_layout import LAYOUT_FILE, layout_json, layout_topics

from sst_msgs_py import topics

ROOT = Path(__file__).resolve().parents[1]
BAGS = sorted(p for p in (ROOT / "bags").iterdir() if p.is_dir())


def _layout() -> dict:
    return json.loads(LAYOUT_FILE.read_text())


def _panels(node, out=None):
    out = [] if out is None else out
    if isinstance(node, dict):
        if node.get("type") == "panel":
            out.append(node)
        for v in node.values():
            _panels(v, out)
    elif isinstance(node, list):
        for v in node:
            _panels(v, out)
    return out


def test_committed_layout_is_the_generated_one_and_installed():
    assert LAYOUT_FILE == ROOT / "sst_bringup" / "config" / "foxglove_layout.json"
    assert LAYOUT_FILE.read_text() == layout_json(), "regenerate: python -m sst_bringup.foxglove_layout"
    assert 'glob("config/*")' in (ROOT / "sst_bringup" / "setup.py").read_text()


def test_layout_panels_and_frames():
    layout = _layout()
    assert layout["version"] == 1
    kinds = [p["panelType"] for p in _panels(layout)]
    assert kinds.count("ThreeDee") == 1 and kinds.count("Plot") == 3
    assert {"StateTransitions", "RawMessages", "DiagnosticsSummary"} <= set(kinds)
    three_d = next(p for p in _panels(layout) if p["panelType"] == "ThreeDee")["config"]
    assert three_d["followTf"] == three_d["fixedFrame"] == topics.BASE_FRAME
    assert f"/{SCENE_TOPIC}" in three_d["topics"]


def test_layout_reads_only_bridge_and_contract_topics():
    contract = {"/" + s.name.lstrip("/") for s in topics.ALL_TOPICS}
    used = layout_topics(_layout())
    assert used <= contract | {f"/{SCENE_TOPIC}", f"/{FRAMES_TOPIC}"}
    assert {"/actuator_commands", "/joint_states", "/tracking_error", "/deflection", "/target_status"} <= used


def _bag_schemas(bag: Path) -> dict[str, str]:
    with open(bag / f"{bag.name}_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    return {ch.topic: summary.schemas[ch.schema_id].data.decode() for ch in summary.channels.values()}


def _own_fields(definition: str) -> set[str]:
    own = definition.split("=" * 80, 1)[0]
    fields = set()
    for line in own.splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) >= 2 and "=" not in words[1]:  # "type name", not a constant "type NAME=value"
            fields.add(words[1])
    return fields


def test_every_plotted_field_exists_in_the_committed_bags():
    paths = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k in {"value", "topicPath"} and isinstance(v, str):
                    paths.append(v)
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(_layout())
    assert paths
    checked = set()
    for bag in BAGS:
        schemas = _bag_schemas(bag)
        for path in paths:
            topic, _, rest = path.partition(".")
            if topic not in schemas or not rest:
                continue
            field = re.split(r"[.\[]", rest, maxsplit=1)[0]
            assert field in _own_fields(schemas[topic]), f"{bag.name}: {topic} has no field {field}"
            checked.add(topic)
    # the plots and the status log all open on a bag (loaded_compensated has the deflection)
    assert {"/actuator_commands", "/joint_states", "/tracking_error", "/deflection", "/target_status"} <= checked
