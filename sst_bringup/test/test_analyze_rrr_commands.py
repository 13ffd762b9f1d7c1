"""`sst-analyze rrr-atlas`, `rrr-map` and `compare`, run in-process on tiny grids."""

import io
import json
from contextlib import redirect_stdout

from sst_bringup.analyze import cli


def run_json(argv):
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(argv)
    return rc, (json.loads(buf.getvalue()) if rc == 0 else None)


def test_compare_json(tmp_path):
    png = tmp_path / "c.png"
    rc, data = run_json(["compare", "--grid", "16", "8", "16", "--json", "--out", str(png),
                         "--rrr", "90", "90", "54.7356103", "54.7356103", "--rrr", "70", "100", "40", "70"])
    assert rc == 0 and png.stat().st_size > 10_000
    sst, eye, other = data["compare"]
    # both isotropic designs are isotropic at home (SST paper section 5; Agile Eye: orthogonal axes)
    assert abs(sst["kci_home_2"] - 1) < 1e-9 and abs(eye["kci_home_2"] - 1) < 1e-6 and abs(eye["kci_home_w"] - 1) < 1e-6
    assert eye["fraction"] == 1.0 and 0 < sst["fraction"] < 0.2 and 0 < other["fraction"] < 1
    for r in data["compare"]:
        assert r["gsi_2"] <= r["gci_2"] <= r["gci_w"] + 1e-12 and r["gsi_w"] <= r["gci_w"]


def test_atlas_and_map_json(tmp_path):
    rc, data = run_json(["rrr-atlas", "--n", "4", "--grid", "6", "3", "6", "--jobs", "1", "--json", "--no-progress",
                         "--out", str(tmp_path / "a.png")])
    assert rc == 0 and len(data["rrr_atlas"]["gci"]) == 4 and data["best"]["gci"]["value"] <= 1
    rc, data = run_json(["rrr-map", "--grid", "8", "4", "6", "--json", "--out", str(tmp_path / "m.png")])
    assert rc == 0 and data["rrr_map"]["lsi"]["max"] <= data["rrr_map"]["lci"]["max"]


def test_bad_design_is_a_clean_error(capsys):
    assert cli.main(["rrr-map", "--alpha1", "10", "--alpha2", "170", "--beta1", "30", "--beta2", "30",
                     "--out", "unused.png"]) == 2
    assert "cannot be assembled" in capsys.readouterr().err
