"""The scripts that judge other runs read structured results and fail loudly when what they look for is gone.

scripts/colcon-results reads colcon's JUnit files (not console text); scripts/reliability-report finds its
rows by pytest node ids, and a node id that matches nothing stops it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.machinery import SourceFileLoader
from importlib.util import module_from_spec, spec_from_loader
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_TESTS = '''
import pytest

def test_ok(record_property):
    record_property("detected_s", 0.25)

def test_bad():
    assert 1 == 2, "planted failure"

@pytest.mark.parametrize("k", [1, 2])
def test_param(k):
    pass

@pytest.mark.xfail(reason="known", strict=True)
def test_known():
    raise RuntimeError("known")

def test_skipped():
    pytest.skip("not here")
'''


def load_script(name: str):
    """A script of scripts/ (no .py suffix) imported as a module."""
    loader = SourceFileLoader(name.replace("-", "_"), str(ROOT / "scripts" / name))
    module = module_from_spec(spec_from_loader(loader.name, loader))
    sys.modules[loader.name] = module  # dataclasses look their module up there
    loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def report():
    return load_script("reliability-report")


@pytest.fixture(scope="module")
def colcon_results():
    return load_script("colcon-results")


def _pytest(tmp: Path, *args: str) -> None:
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly", *args],
                   cwd=tmp, check=False, capture_output=True, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})


def test_colcon_results_reads_the_junit_files(tmp_path, colcon_results):
    (tmp_path / "test_sample.py").write_text(SAMPLE_TESTS)
    (tmp_path / "test_green.py").write_text("def test_one():\n    pass\n")
    (tmp_path / "test_all_skipped.py").write_text("import pytest\n\ndef test_s():\n    pytest.skip('x')\n")
    build = tmp_path / "build"
    for pkg, file in (("red", "test_sample.py"), ("green", "test_green.py"), ("skipped", "test_all_skipped.py")):
        (build / pkg).mkdir(parents=True)
        _pytest(tmp_path, file, f"--junitxml={build / pkg / 'pytest.xml'}", "--rootdir", str(tmp_path))
    red = colcon_results.read_result(build, "red")
    assert (red.passed, red.failures, red.skipped) == (3, 1, 2)  # test_ok + 2 params; xfail counts as skipped
    assert "1 failed" in red.problem
    green = colcon_results.read_result(build, "green")
    assert (green.passed, green.problem) == (1, "")
    assert "no test passed" in colcon_results.read_result(build, "skipped").problem
    assert "no result file" in colcon_results.read_result(build, "never_ran").problem
    assert colcon_results.main([str(build), "green"]) == 0
    assert colcon_results.main([str(build), "green", "red"]) == 1
    assert colcon_results.main([str(build), "green", "never_ran"]) == 1


def test_report_plugin_records_outcomes_and_properties_by_node_id(tmp_path, report):
    (tmp_path / "test_sample.py").write_text(SAMPLE_TESTS)
    results = report.run_suite(dict(os.environ), ["test_sample.py", "-p", "no:randomly"], cwd=tmp_path)
    outcomes = {k: v["outcome"] for k, v in results.items()}
    assert outcomes == {"test_sample.py::test_ok": "passed", "test_sample.py::test_bad": "failed",
                        "test_sample.py::test_param[1]": "passed", "test_sample.py::test_param[2]": "passed",
                        "test_sample.py::test_known": "xfailed", "test_sample.py::test_skipped": "skipped"}
    assert results["test_sample.py::test_ok"]["props"] == {"detected_s": "0.25"}
    assert "planted failure" in results["test_sample.py::test_bad"]["message"]
    assert [k for k, _ in report.pick(results, "test_sample.py::test_param")] == \
        ["test_sample.py::test_param[1]", "test_sample.py::test_param[2]"]
    assert len(report.pick(results, "test_sample.py")) == 6
    with pytest.raises(report.MissingTestError, match="test_renamed"):
        report.pick(results, "test_sample.py::test_renamed")
    with pytest.raises(report.MissingTestError):
        report.pick(results, "test_sample.py::test_o")  # a prefix is not a node id


def test_report_fails_naming_a_row_whose_test_is_gone(report):
    results = {t if "::" in t else t + "::test_x": {"outcome": "passed", "props": {}, "message": ""}
               for t in report.ROW_TESTS}
    assert report.missing_tests(results) == []
    report.table(results, [], None)  # every row finds its tests
    del results[report.WATCHDOG]
    assert report.missing_tests(results) == [report.WATCHDOG]
    with pytest.raises(report.MissingTestError, match="test_watchdog"):
        report.table(results, [], None)


def test_every_row_of_the_report_names_a_collected_test(report):
    """A renamed or moved reliability test breaks this test, not only the (rarely run) report."""
    proc = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           *report.suite_files()], cwd=ROOT, capture_output=True, text=True, check=False)
    collected = {line.strip(): {} for line in proc.stdout.splitlines() if "::" in line}
    assert collected, proc.stdout + proc.stderr
    assert report.missing_tests(collected) == [], "rows of scripts/reliability-report name tests that do not exist"
