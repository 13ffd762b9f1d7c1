"""The demo runs on a private ROS domain unless told otherwise, so another suite on this host
(here: a stray ik_node on the default domain 0, which answers every target with its own
commands) cannot corrupt the scripted run."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sst_bringup.demo import PRIVATE_DOMAINS, demo_domain

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PARAMS = ROOT / "sst_bringup" / "config" / "isotropic.yaml"


def test_domain_choice():
    assert demo_domain(None, {}) in PRIVATE_DOMAINS
    assert demo_domain(None, {"ROS_DOMAIN_ID": "42"}) == 42
    assert demo_domain(7, {"ROS_DOMAIN_ID": "42"}) == 7
    assert demo_domain(None, {"ROS_DOMAIN_ID": " "}) in PRIVATE_DOMAINS
    with pytest.raises(ValueError, match="0..232"):
        demo_domain(300, {})


def test_bad_domain_is_refused_without_traceback(tmp_path):
    res = subprocess.run([str(BIN / "sst_demo"), "--domain-id", "500", "--no-record"], capture_output=True,
                         text=True, timeout=60, cwd=tmp_path)
    assert res.returncode == 2 and "0..232" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.ros
def test_demo_is_not_disturbed_by_a_suite_on_the_default_domain(tmp_path):
    env0 = dict(os.environ, ROS_DOMAIN_ID="0")
    stray = subprocess.Popen([str(BIN / "ik_node"), "--ros-args", "--params-file", str(PARAMS)], env=env0,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        res = subprocess.run([str(BIN / "sst_demo"), "--quick", "--no-record"], capture_output=True, text=True,
                             timeout=120, cwd=tmp_path, env=env)
    finally:
        stray.terminate()
        stray.wait(timeout=10)
    assert res.returncode == 0, res.stdout + res.stderr
    domain = int(res.stdout.split("ROS domain ")[1].split()[0])
    assert domain in PRIVATE_DOMAINS
    assert "loop closed" in res.stdout
