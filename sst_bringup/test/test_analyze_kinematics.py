"""``sst-analyze`` kinematics: ``paper --json`` keys/values and the ik/fk/workspace/kci-map subcommands."""

import json
import math

import numpy as np
import pytest
from sst_bringup.analyze import cli, paper_kinematics


def _run_json(capsys, argv):
    rc = cli.main(argv)
    out = capsys.readouterr().out
    return rc, json.loads(out)  # exactly one JSON object (json.loads fails on trailing text)


def _no_nan(obj):
    if isinstance(obj, float):
        assert math.isfinite(obj)
    elif isinstance(obj, dict):
        for v in obj.values():
            _no_nan(v)
    elif isinstance(obj, list):
        for v in obj:
            _no_nan(v)


def test_paper_kinematics_section(monkeypatch, capsys):
    # only the kinematics section, so this test does not depend on the other sections' run time
    monkeypatch.setattr(cli, "PAPER_SECTIONS", ["sst_bringup.analyze.paper_kinematics"])
    rc, res = _run_json(capsys, ["paper", "--json", "--no-progress"])
    assert rc == 0
    assert set(res["workspace_area"]) == {"-60", "-30", "0", "30", "60"}
    area = res["workspace_area"]
    assert area["0"] == pytest.approx(math.pi / 2, abs=2e-3)
    assert area["60"] == pytest.approx(math.pi / 6, abs=2e-3)
    assert area["-60"] == pytest.approx(area["60"], rel=1e-9)
    assert res["kci_max"] == pytest.approx(1.0, abs=1e-9)
    assert 0.40 < res["kci_min"] < 0.42
    assert 0.66 < res["gci_psi0"] < 0.69
    assert 0.62 < res["gci_volume"] < 0.66
    _no_nan(res)
    text = paper_kinematics.render(res)
    assert "0.412" in text and "1.57" in text


def test_render_handles_nulls():
    assert "null" in paper_kinematics.render({"workspace_area": {}, "kci_min": None})


def test_ik_json(capsys):
    rc, res = _run_json(capsys, ["ik", "--zyz", "45", "54.7356103", "0", "--json"])
    assert rc == 0
    np.testing.assert_allclose(res["gamma"], [math.pi / 4] * 3, atol=1e-6)
    assert res["kci"] == pytest.approx(1.0, abs=1e-9) and res["feasible"]


def test_fk_json_roundtrip(capsys):
    rc, res = _run_json(capsys, ["fk", "--gamma", "40", "50", "45", "--json"])
    assert rc == 0 and res["converged"]
    rc, back = _run_json(capsys, ["ik", "--quat", *map(str, res["quaternion"]), "--json"])
    np.testing.assert_allclose(np.degrees(back["gamma"]), [40, 50, 45], atol=1e-8)


def test_ik_rejects_bad_quaternion(capsys):
    assert cli.main(["ik", "--quat", "0", "0", "0", "0"]) == 2
    assert "error" in capsys.readouterr().err


def test_workspace_and_kci_map_plots(tmp_path, capsys):
    ws = tmp_path / "ws.png"
    rc, res = _run_json(capsys, ["workspace", "--psi", "0", "60", "--resolution", "3", "--profile-step", "15",
                                 "--json", "--no-progress", "--plot", str(ws)])
    assert rc == 0 and ws.stat().st_size > 10000
    assert res["area"]["0"] == pytest.approx(math.pi / 2, abs=0.02)
    km = tmp_path / "kci.png"
    rc, res = _run_json(capsys, ["kci-map", "--psi", "0", "--resolution", "3", "--profile-step", "15", "--json",
                                 "--no-progress", "--plot", str(km)])
    assert rc == 0 and km.stat().st_size > 10000
    assert 0.4 < res["slices"]["0"]["kci_min"] < res["slices"]["0"]["kci_max"] <= 1.0
