"""Invalid params files against every executable: exit status 2, a message naming the parameter, no traceback.

(tests/test_ros_processes.py covers ik_node with out-of-range / int-for-double / YAML syntax / missing
file, tests/test_ros_bringup.py the bringup; this covers the other nodes and the other kinds of mistake.)
All processes are started at once and then awaited, so the whole set costs about one start-up.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent

CASES = {
    "ik_node string for a double": ("ik_node", "min_kci: 'high'", "min_kci"),
    "ik_node degenerate base": ("ik_node", "design:\n      base: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]",
                                "design"),
    "fk_node NaN": ("fk_node", "stale_timeout: .nan", "stale_timeout"),
    "fk_node double for an int": ("fk_node", "max_iterations: 2.5", "max_iterations"),
    "driver wrong-length array": ("motor_driver_node", "design:\n      alpha: [3.0, 3.3]", "design.alpha"),
    "driver out of range": ("motor_driver_node", "rate_hz: -5.0", "rate_hz"),
    "driver wrong-length bools": ("motor_driver_node", "fault:\n      stall: [true, false]", "fault.stall"),
    "viz_node out of range": ("viz_node", "line_width: 5.0", "line_width"),
    "stiffness wrong-length array": ("stiffness_node", "material:\n      motor_stiffness: [1.0e6, 2.0e6]",
                                     "material.motor_stiffness"),
    "compensator string for a double": ("compensator_node", "material:\n      poisson_ratio: steel",
                                        "material.poisson_ratio"),
    "recorder bad choice": ("sst_record", "compression: rar", "compression"),
}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("params")
    procs = {}
    for k, (case, (exe, body, _)) in enumerate(CASES.items()):
        path = root / f"case{k}.yaml"
        path.write_text(f"/**:\n  ros__parameters:\n    {body}\n")
        extra = ["-o", str(root / f"bag{k}")] if exe == "sst_record" else []
        procs[case] = subprocess.Popen([str(BIN / exe), *extra, "--ros-args", "--params-file", str(path)],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                       env=os.environ.copy())
    out = {}
    for case, proc in procs.items():
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            err = "TIMEOUT: the node started with an invalid params file\n" + err
        out[case] = (proc.returncode, err)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_invalid_params_file_exits_2_naming_the_parameter(results, case):
    status, err = results[case]
    needle = CASES[case][2]
    assert status == 2, (status, err)
    assert "error" in err and needle in err, err
    assert "Traceback" not in err, err


def test_a_string_for_a_double_is_not_told_to_add_a_decimal_point(results):
    _, err = results["compensator string for a double"]
    assert "'STRING'" in err and "decimal point" not in err, err
