"""The launch plan and the in-process selection start foxglove_bridge_node only when asked, with the mechanism."""

from pathlib import Path

import pytest
from sst_bringup.bringup import build_parser
from sst_bringup.suite import SuiteError, launch_plan, select_nodes

CONFIG = Path(__file__).resolve().parents[1] / "sst_bringup" / "config"


def _names(plan):
    return {e.name: e for e in plan}


def test_launch_plan_adds_the_bridge_only_with_foxglove_true():
    assert "foxglove_bridge_node" not in _names(launch_plan(CONFIG / "isotropic.yaml"))
    entry = _names(launch_plan(CONFIG / "isotropic.yaml", foxglove="true"))["foxglove_bridge_node"]
    assert (entry.package, entry.executable, entry.lifecycle) == ("sst_bringup", "foxglove_bridge_node", False)
    assert entry.parameters == (str(CONFIG / "isotropic.yaml"), {"mechanism": "sst"})
    rrr = _names(launch_plan(CONFIG / "agile_eye.yaml", foxglove="true"))["foxglove_bridge_node"]
    assert rrr.parameters[1] == {"mechanism": "rrr"}  # the bridge draws the 3-RRR
    with pytest.raises(SuiteError):
        launch_plan(CONFIG / "isotropic.yaml", foxglove="maybe")


def test_in_process_selection_and_flags():
    assert "foxglove_bridge_node" not in select_nodes("sst", False, True)
    assert select_nodes("rrr", False, False, foxglove=True)[-1] == "foxglove_bridge_node"
    ns = build_parser().parse_args(["--foxglove", "--foxglove-port", "9001"])
    assert (ns.foxglove, ns.foxglove_port, ns.foxglove_host) == (True, 9001, "127.0.0.1")
    assert build_parser().parse_args([]).foxglove is False
