"""sst_command against a running ik_node (separate processes, real DDS)."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "sst_bringup" / "config" / "isotropic.yaml"

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def ik_node():
    proc = subprocess.Popen([str(BIN / "ik_node"), "--ros-args", "--params-file", str(PARAMS)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    yield proc
    proc.terminate()
    proc.wait(timeout=10)


def _command(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "sst_command"), "--timeout", "10", *args],
                          capture_output=True, text=True, timeout=60)


def test_reachable_target_is_accepted(ik_node):
    res = _command("target", "--zyz", "45", "54.7356", "0")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("OK"), res.stdout


def test_unreachable_target_is_rejected_with_reason(ik_node):
    res = _command("target", "--zyz", "45", "54.7356", "75")  # psi beyond +-60 deg: outside every stroke
    assert res.returncode == 1, res.stdout + res.stderr
    assert res.stdout.startswith("WARN: rejected: unreachable"), res.stdout
    assert "above its stroke" in res.stdout and "violation:" in res.stdout


def test_zero_quaternion_is_rejected(ik_node):
    res = _command("target", "--quat", "0", "0", "0", "0")
    assert res.returncode == 1
    assert res.stdout.startswith("WARN: rejected: zero_quaternion"), res.stdout


def test_no_ik_node_is_reported_not_hung():
    res = subprocess.run([str(BIN / "sst_command"), "--namespace", "nobody_here", "--timeout", "1",
                          "target", "--zyz", "45", "54.7", "0"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 3
    assert "no subscriber" in res.stderr


def test_bad_arguments_exit_nonzero_without_traceback():
    res = _command("wrench", "--repeat", "0")
    assert res.returncode == 2 and "Traceback" not in res.stderr
