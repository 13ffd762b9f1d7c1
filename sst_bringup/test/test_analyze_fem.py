"""`sst-analyze paper` FEM section (Table II) and the `fem` / `fem-map` subcommands."""

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest
from sst_bringup.analyze import cli, paper_fem
from sst_stiffness.fem import fem_available

pytestmark = pytest.mark.skipif(not fem_available(), reason="openseespy / libblas3 / liblapack3 missing")

PAPER_FEM_NORMS = [0.00258, 0.00272, 0.00223]  # Table II, FEM column


@pytest.fixture(scope="module")
def results():
    return paper_fem.compute(progress=False)


def test_table2_fem_layout_and_reproduction(results):
    rows = results["table2_fem"]
    assert len(rows) == 3
    for row, paper in zip(rows, PAPER_FEM_NORMS, strict=True):
        assert set(row) == {"theta", "phi", "psi", "deflection", "norm"}
        assert row["norm"] == pytest.approx(np.linalg.norm(row["deflection"]), rel=1e-12)
        assert row["norm"] == pytest.approx(paper, rel=0.05)  # the 5 % target
    assert rows[2]["psi"] == pytest.approx(np.pi / 6)
    assert rows[1]["phi"] == pytest.approx(44.74 * np.pi / 180)
    # case 1 is the isotropic pose: the three components are equal (symmetry)
    d = np.asarray(rows[0]["deflection"])
    assert np.ptp(d) < 1e-3 * d.mean()


def test_render_shows_paper_ours_and_closed_form(results):
    text = paper_fem.render(results)
    assert "2.58" in text and "2.72" in text and "2.23" in text
    assert "closed form" in text and "within 5 %" in text


def test_render_when_openseespy_is_missing():
    text = paper_fem.render({"table2_fem": None, "table2_fem_model": {"unavailable": "no libblas3"}})
    assert "unavailable" in text and "libblas3" in text


def _run(argv):
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(argv)
    return rc, buf.getvalue()


def test_cli_paper_json_has_table2_fem(monkeypatch):
    monkeypatch.setattr(cli, "PAPER_SECTIONS", ["sst_bringup.analyze.paper_fem"])
    rc, out = _run(["paper", "--json", "--no-progress"])
    assert rc == 0
    data = json.loads(out)
    assert len(data["table2_fem"]) == 3 and data["table2_fem_model"]["n_elements_per_branch"] == 64


def test_fem_command_json():
    rc, out = _run(["fem", "--theta", "45", "--phi", "50", "--psi", "10", "--deg", "--elements", "16", "--json"])
    assert rc == 0
    data = json.loads(out)
    assert data["rel_diff"] < 2e-3
    assert len(data["motor_torques"]) == 3 and data["n_elements_per_branch"] == 16
    # statics: the moments of the joint forces balance M_e (Eq. 26) -> the torques are finite, nonzero
    assert np.all(np.abs(data["force_t"]) > 0)


def test_fem_command_bad_pose_is_exit_2(capsys):
    rc, _ = _run(["fem", "--theta", "0", "--phi", "90", "--deg"])  # E at a base vertex: singular
    assert rc == 2
    assert "singular" in capsys.readouterr().err


def test_fem_map_png_and_json(tmp_path):
    png = tmp_path / "map.png"
    rc, out = _run(["fem-map", "--grid", "3", "--theta-range", "30", "60", "--phi-range", "40", "60",
                    "--psi", "0,20", "--elements", "8", "--no-progress", "--plot", str(png), "--json"])
    assert rc == 0
    data = json.loads(out)
    assert np.array(data["rel_diff"], dtype=float).shape == (2, 3, 3)
    assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG"
    assert [s["points"] for s in data["summary"]] == [9, 9]


def test_fem_map_needs_an_output():
    rc, _ = _run(["fem-map", "--grid", "3"])
    assert rc == 2
