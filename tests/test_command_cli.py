"""sst_command against a running ik_node (separate processes, real DDS)."""

import json
import math
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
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


def _status_line(stdout: str) -> str:
    """The status line sst_command prints (``LEVEL: message``); other lines (a DDS log line) are skipped."""
    lines = [ln for ln in stdout.splitlines() if ln.split(":", 1)[0] in ("OK", "WARN", "ERROR", "STALE")]
    assert len(lines) == 1, stdout
    return lines[0]


def test_reachable_target_is_accepted(ik_node):
    res = _command("target", "--zyz", "45", "54.7356", "0")
    assert res.returncode == 0, res.stderr
    assert _status_line(res.stdout).startswith("OK: accepted"), res.stdout


def test_unreachable_target_is_rejected_with_reason(ik_node):
    res = _command("target", "--zyz", "45", "54.7356", "75")  # psi beyond +-60 deg: outside every stroke
    assert res.returncode == 1, res.stdout + res.stderr
    assert _status_line(res.stdout).startswith("WARN: rejected: unreachable"), res.stdout
    assert "above its stroke" in res.stdout and "violation:" in res.stdout


def test_zero_quaternion_is_rejected(ik_node):
    res = _command("target", "--quat", "0", "0", "0", "0")
    assert res.returncode == 1
    assert _status_line(res.stdout).startswith("WARN: rejected: zero_quaternion"), res.stdout


def _zyz_quaternion(theta: float, phi: float, psi: float) -> np.ndarray:
    """(x, y, z, w) of Rz(theta) Ry(phi) Rz(psi), degrees, by quaternion products (not the library's path)."""
    def qz(a):
        return np.array([0.0, 0.0, math.sin(a / 2), math.cos(a / 2)])

    def qy(a):
        return np.array([0.0, math.sin(a / 2), 0.0, math.cos(a / 2)])

    def mul(p, q):
        (x1, y1, z1, w1), (x2, y2, z2, w2) = p, q
        return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    q = mul(mul(qz(math.radians(theta)), qy(math.radians(phi))), qz(math.radians(psi)))
    return q if q[3] >= 0 else -q


def _same_rotation(a, b) -> bool:
    return abs(abs(float(np.dot(a, b))) - 1.0) < 1e-9


TRIALS = 6
"""Trials of the delivery test: the old sst_command (publish at the first full match, exit at the status) lost
the target to at least one reader in most trials."""


def _record_until(proc: subprocess.Popen, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if text in line:
            return
        if not line and proc.poll() is not None:
            break
    pytest.fail(f"{proc.args[0]} did not print {text!r}")


def test_every_reader_present_at_the_command_gets_the_target(ik_node, tmp_path):
    """Readers appear at random moments around the command (each its own participant), and a recorder is
    started just before it: every reader that existed when sst_command started, and the recorder, gets the
    target exactly once (DDS discovery is asynchronous on both sides; the topic is volatile)."""
    rng = random.Random(25)
    failures = []
    for trial in range(TRIALS):
        psi = 5.0 * trial - 10.0
        expected = _zyz_quaternion(45.0, 54.7356, psi)
        bag = tmp_path / f"rec{trial}"
        recorder = subprocess.Popen([str(BIN / "sst_record"), "-o", str(bag), "target_orientation"],
                                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        farm = subprocess.Popen([sys.executable, str(ROOT / "tests" / "command_reader_farm.py")],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        offsets = sorted(rng.uniform(0.0, 1.5) for _ in range(4))
        farm.stdin.write(json.dumps(offsets) + "\n")
        farm.stdin.flush()
        try:
            _record_until(farm, "ready", 60)
            _record_until(recorder, "recording into", 60)  # its subscription exists: started just before
            farm.stdin.write("go\n")
            farm.stdin.flush()
            time.sleep(rng.uniform(0.2, 1.2))  # readers appear before, during and after the command
            t_command = time.monotonic()
            res = _command("target", "--zyz", "45", "54.7356", f"{psi:g}")
            assert res.returncode == 0, res.stdout + res.stderr
            assert _status_line(res.stdout).startswith("OK: accepted"), res.stdout
            farm.stdin.write("stop\n")
            farm.stdin.flush()
            readers = json.loads(farm.stdout.readline())
            farm.wait(timeout=30)
        finally:
            farm.kill() if farm.poll() is None else None
            recorder.send_signal(signal.SIGINT)
            recorder.wait(timeout=30)
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
        store = get_typestore(Stores.ROS2_JAZZY)
        with Reader(bag) as reader:
            recorded = [store.deserialize_cdr(raw, c.msgtype) for c, _t, raw in reader.messages()
                        if c.topic == "/target_orientation"]
        got = [np.array([m.x, m.y, m.z, m.w]) for m in recorded]
        if len(got) != 1 or not _same_rotation(got[0], expected):
            failures.append(f"trial {trial}: the recorder got {len(got)} targets")
        present = [r for r in readers if r["created"] < t_command]
        for k, r in enumerate(present):
            if len(r["got"]) != 1 or not _same_rotation(r["got"][0], expected):
                failures.append(f"trial {trial}: reader {k} (created {t_command - r['created']:.2f} s before the "
                                f"command) got {len(r['got'])} targets")
    assert not failures, "; ".join(failures)


def test_no_ik_node_is_reported_not_hung():
    res = subprocess.run([str(BIN / "sst_command"), "--namespace", "nobody_here", "--timeout", "1",
                          "target", "--zyz", "45", "54.7", "0"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 3
    assert "no subscriber" in res.stderr


def test_bad_arguments_exit_nonzero_without_traceback():
    res = _command("wrench", "--repeat", "0")
    assert res.returncode == 2 and "Traceback" not in res.stderr


def test_help_is_plain_text():
    for args in ([], ["target"], ["wrench"]):
        res = subprocess.run([str(BIN / "sst_command"), *args, "--help"], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "usage: sst_command" in res.stdout
        assert "``" not in res.stdout, res.stdout  # no reStructuredText literals from the module docstring


def test_repeated_wrench_reports_progress_and_keeps_its_schedule():
    """--repeat says what it does before it starts and sums up; the wrenches are stamped on the schedule."""
    from geometry_msgs.msg import WrenchStamped
    from sst_msgs_py.testing.ros import RosHarness

    with RosHarness() as ros:
        got = ros.collect(WrenchStamped, "/cmd_wrench_test/wrench")
        proc = subprocess.Popen([str(BIN / "sst_command"), "--namespace", "cmd_wrench_test", "--timeout", "20",
                                 "wrench", "--torque", "0", "0", "10", "--repeat", "5", "--rate", "10"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ros.spin_until(lambda: proc.poll() is not None, timeout=60)
        ros.spin_for(0.3)
        out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert "waiting until every reader of /cmd_wrench_test/wrench has matched" in err, err  # not silent meanwhile
    assert "publishing 5 wrenches on /cmd_wrench_test/wrench at 10 Hz (0.4 s) to 1 reader" in err, err
    assert "published 5 wrenches on /cmd_wrench_test/wrench in frame sst_base over" in out and "(1 reader)" in out
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
    # best effort (sensor-data QoS): a loaded host may drop one, so the received ones are checked against the
    # schedule, not counted: in order, and the j-th received never ahead of start + j / rate (j <= its slot)
    assert 3 <= len(stamps) <= 5, stamps
    for j in range(1, len(stamps)):
        assert stamps[j] - stamps[0] >= j * 0.1 - 5e-3, stamps


# ---- trajectories and twists (issue 23)

HOME_ZYZ = (45.0, 54.7356103172, 0.0)  # the isotropic design's home pose (ZYZ, deg)


def test_trajectory_file_formats_agree(tmp_path):
    from scipy.spatial.transform import Rotation
    from sst_bringup.trajectory_file import read_trajectory_file
    rows = [(0.5, 45.0, 50.0, 5.0), (1.0, 40.0, 55.0, -5.0)]
    (tmp_path / "a.csv").write_text("t,theta,phi,psi\n" + "".join(f"{t},{a},{b},{c}\n" for t, a, b, c in rows))
    quats = Rotation.from_euler("ZYZ", [r[1:] for r in rows], degrees=True).as_quat()  # intrinsic z-y'-z''
    (tmp_path / "b.yaml").write_text("points:\n" + "".join(f"  - {{t: {r[0]}, quat: {q.tolist()}}}\n"
                                                          for r, q in zip(rows, quats)))
    (tmp_path / "c.csv").write_text("t,x,y,z,w\n" + "".join(f"{r[0]},{q[0]},{q[1]},{q[2]},{q[3]}\n"
                                                            for r, q in zip(rows, quats)))
    for name in ("a.csv", "b.yaml", "c.csv"):
        q, t = read_trajectory_file(tmp_path / name)
        assert np.allclose(t, [0.5, 1.0])
        assert np.allclose(np.abs(np.sum(q * quats, axis=1)), 1.0, atol=1e-9), name  # same rotations (+-q)
    (tmp_path / "bad.csv").write_text("t,x,y\n0,1,2\n")
    with pytest.raises(ValueError, match="header"):
        read_trajectory_file(tmp_path / "bad.csv")
    (tmp_path / "bad.yaml").write_text("- {t: 1.0, quat: [0, 0, 1]}\n")
    with pytest.raises(ValueError, match="point 0"):
        read_trajectory_file(tmp_path / "bad.yaml")


def test_trajectory_command_runs_to_done(ik_node, tmp_path):
    f = tmp_path / "sweep.csv"
    th, ph, ps = HOME_ZYZ
    f.write_text(f"t,theta,phi,psi\n0.4,{th + 5},{ph},{ps}\n0.8,{th},{ph - 5},{ps + 3}\n")
    r = _command("trajectory", str(f), "--wait")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "accepted: trajectory of 2 points" in r.stdout and "OK: done" in r.stdout


def test_trajectory_command_reports_a_refusal_and_a_bad_file(ik_node, tmp_path):
    f = tmp_path / "far.yaml"
    f.write_text("- {t: 1.0, zyz_deg: [45.0, 54.7356, 0.0]}\n- {t: 2.0, zyz_deg: [45.0, 140.0, 0.0]}\n")
    r = _command("trajectory", str(f))
    assert r.returncode == 1 and "rejected: unreachable: point 1" in r.stdout, r.stdout + r.stderr
    g = tmp_path / "bad.txt"
    g.write_text("nothing")
    r = _command("trajectory", str(g))
    assert r.returncode == 2 and "unknown format" in r.stderr and "Traceback" not in r.stderr


def test_twist_command_streams(ik_node):
    r = _command("twist", "--angular", "0", "0", "0.1", "--duration", "0.3")
    assert r.returncode == 0 and "published 15 twist(s)" in r.stdout, r.stdout + r.stderr
    r = _command("twist", "--angular", "0", "0", "0.1", "--duration", "0")
    assert r.returncode == 2
