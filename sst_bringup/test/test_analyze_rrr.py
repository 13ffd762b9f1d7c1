"""`sst-analyze paper` 3-RRR section: Table 1 of Liu, Jin, Gao and the JSON keys."""

import io
import json
from contextlib import redirect_stdout

import pytest
from sst_bringup.analyze import cli, paper_rrr


@pytest.fixture(scope="module")
def results():
    return paper_rrr.compute(progress=False)


def test_table1_rows(results):
    rows = results["rrr_table1"]
    assert [(r["beta2_deg"], r["paper_gci"]) for r in rows] == [(45.0, 0.58), (60.0, 0.61), (90.0, 0.65)]
    for r in rows:
        assert {"alpha1_deg", "alpha2_deg", "beta1_deg", "beta2_deg", "gci", "gsi", "gci_haar", "gsi_haar"} <= r.keys()
        assert 0 < r["gsi"] < r["gci"] < 1 and 0 < r["gsi_haar"] < r["gci_haar"] < 1
        assert r["reachable_fraction"] == pytest.approx(1.0)
    # the published rows 1 and 3 (the paper's numbers, two digits)
    assert rows[0]["gci"] == pytest.approx(0.58, abs=0.01)
    assert rows[2]["gci"] == pytest.approx(0.65, abs=0.01)
    text = paper_rrr.render(results)
    assert "0.61" in text and "Table 1" in text


def test_cli_paper_json_has_rrr_keys(monkeypatch):
    monkeypatch.setattr(cli, "PAPER_SECTIONS", ["sst_bringup.analyze.paper_rrr"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli.main(["paper", "--json", "--no-progress"]) == 0
    data = json.loads(buf.getvalue())
    assert len(data["rrr_table1"]) == 3 and data["rrr_table1"][1]["alpha1_deg"] == 90.0
