"""bench/soak_loop.py (the 1 kHz x 60 s figure) run short and slow, and its row in scripts/reliability-report.

The soak is the acceptance tool of the load figure, so its own accounting is checked here against the bag
it leaves, read independently (rosbags' reader and a CDR decode of each command's stamp).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def soak(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("soak") / "soak.json"
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "soak_loop.py"), "--rate", "100", "--duration", "3",
                           "--warmup", "1", "--no-progress", "--json", str(out)], capture_output=True, text=True,
                          timeout=240, env=os.environ.copy())
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "latency target -> command" in proc.stdout and "joint_states rate" in proc.stdout
    return json.loads(out.read_text())


def test_soak_counts_agree_with_its_bag(soak):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    assert soak["exit_status"] == [0] and soak["wrench_sent"] == 400  # (1 s warm-up + 3 s) x 100 Hz
    assert all(v == 0 for v in soak["lost"].values()), soak["lost"]
    assert soak["targets_without_status"] == 0 and soak["targets_not_received_by_ik_node"] == 0
    counts, lat = {}, []
    with AnyReader([Path(soak["bag_dir"])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, t, raw in reader.messages():
            name = conn.topic.rsplit("/", 1)[-1]
            counts[name] = counts.get(name, 0) + 1
            if name == "actuator_commands":
                s = reader.deserialize(raw, conn.msgtype).header.stamp
                lat.append(t - (s.sec * 10**9 + s.nanosec))
    for name, n in soak["in_bag"].items():
        assert counts.get(name, 0) == n == soak["published"][name]
    assert counts["actuator_commands"] == soak["wrench_sent"]  # one command per target (each a new one)
    assert min(lat) > 0  # every command logged after its target was sent
    # the soak's latency percentiles lie within the bag's own range of target -> command latencies
    assert min(lat) * 1e-6 <= soak["latency_ms"]["p50"] <= max(lat) * 1e-6
    # at 100 Hz the drive keeps its rate (a starved timer would show here)
    assert soak["joint_states_rate_hz"] == pytest.approx(soak["driver_rate_hz"], rel=0.2)
    assert soak["rss_end_mb"] - soak["rss_after_warmup_mb"] < 20


def test_report_row_names_the_drive_rate_and_the_loss(soak):
    loader = importlib.machinery.SourceFileLoader("reliability_report", str(ROOT / "scripts" / "reliability-report"))
    spec = importlib.util.spec_from_loader("reliability_report", loader)
    report = importlib.util.module_from_spec(spec)
    loader.exec_module(report)
    row = report.soak_row(soak)
    assert row.startswith("| load (soak) | 100 Hz × 3 s") and row.count("|") == 6
    assert f"drive's joint_states {soak['joint_states_rate_hz']:.0f} Hz of 500 Hz" in row
    assert "0 lost on every reliable topic" in row and "0 of 400 targets dropped" in row
