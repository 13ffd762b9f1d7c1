"""The nodes as separate processes (their console scripts): talk over DDS, stop on SIGINT/SIGTERM."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Quaternion, QuaternionStamped
from sensor_msgs.msg import JointState
from sst_msgs_py.testing.ros import RosHarness, latest_status, start_node, stop_process

from sst_kinematics import SSTDesign, inverse_kinematics, matrix_from_zyz, quaternion_from_matrix

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PARAMS = ROOT / "sst_bringup" / "config" / "isotropic.yaml"


def start(exe: str, ns: str, *extra: str) -> subprocess.Popen:
    return start_node(exe, ns, PARAMS, *extra)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ik_node_process_commands_and_stops_on_signal(sig):
    ns = f"proc_ik_{os.getpid()}_{int(sig)}"
    proc = start("ik_node", ns)
    try:
        with RosHarness() as h:
            cmds = h.collect(JointState, f"/{ns}/actuator_commands")
            pub = h.publisher(Quaternion, f"/{ns}/target_orientation")
            assert h.wait_for_subscribers(pub, timeout=15.0), proc.stderr.read() if proc.poll() is not None else ""
            assert h.wait_for_publishers(f"/{ns}/actuator_commands", timeout=5.0)
            # handshake: we see ik_node's writer, but ik_node may not yet have handled its own match of our
            # reader; handled after a target, that match re-sends the set-point (republish_on_match) and a
            # second command arrives. A first target answered proves the match was made before that
            # command went out, so its event is queued ahead of the next target (one FIFO executor queue)
            R0 = matrix_from_zyz(0.7, 0.8, 0.0)
            q0 = quaternion_from_matrix(R0)
            pub.publish(Quaternion(x=q0[0], y=q0[1], z=q0[2], w=q0[3]))
            assert h.spin_until(lambda: len(cmds) >= 1, 10.0), "ik_node never answered the first target"
            design = SSTDesign.isotropic()
            first = inverse_kinematics(design, R0).gamma
            R = matrix_from_zyz(0.8, 0.9, 0.05)
            q = quaternion_from_matrix(R)
            pub.publish(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
            expected = inverse_kinematics(design, R).gamma
            assert h.spin_until(lambda: any(np.max(np.abs(np.array(c.position) - expected)) < 1e-12 for c in cmds),
                                5.0)
            h.spin_for(0.2)
            is_new = [np.max(np.abs(np.array(c.position) - expected)) < 1e-12 for c in cmds]
            k = is_new.index(True)
            assert is_new[k:] == [True], "the target gave more than one command, or a stale one came after it"
            assert all(np.max(np.abs(np.array(c.position) - first)) < 1e-12 for c in cmds[:k])
    finally:
        elapsed, err = stop_process(proc, sig)
    assert proc.returncode == 0, err
    assert elapsed < 2.0
    assert "Traceback" not in err


@pytest.mark.parametrize(("exe", "sig"), [("motor_driver_node", signal.SIGINT), ("motor_driver_node", signal.SIGTERM),
                                          ("fk_node", signal.SIGTERM), ("viz_node", signal.SIGINT)],
                         ids=["motor_driver_node-SIGINT", "motor_driver_node-SIGTERM", "fk_node-SIGTERM",
                              "viz_node-SIGINT"])
def test_other_nodes_run_as_processes_and_stop_on_signal(exe, sig):
    """The 500 Hz driver is stopped while it publishes: no callback may run on a dead context."""
    ns = f"proc_{exe}_{os.getpid()}_{int(sig)}"
    proc = start(exe, ns, *(("-p", "autostart:=true") if exe == "motor_driver_node" else ()))
    try:
        with RosHarness() as h:
            if exe == "motor_driver_node":
                js = h.collect(JointState, f"/{ns}/joint_states")
                assert h.spin_until(lambda: len(js) >= 20, 15.0), "no joint_states from the driver process"
                home = inverse_kinematics(SSTDesign.isotropic(),
                                          matrix_from_zyz(*SSTDesign.isotropic().home_orientation_zyz)).gamma
                assert np.max(np.abs(np.array(js[-1].position) - home)) < 1e-5
            elif exe == "fk_node":
                meas = h.collect(QuaternionStamped, f"/{ns}/measured_orientation")
                pub = h.publisher(JointState, f"/{ns}/joint_states")
                assert h.wait_for_subscribers(pub, timeout=15.0)
                h.spin_for(0.3)
                R = matrix_from_zyz(0.7, 0.8, 0.0)
                gamma = inverse_kinematics(SSTDesign.isotropic(), R).gamma
                pub.publish(JointState(name=["gamma_1", "gamma_2", "gamma_3"], position=gamma.tolist()))
                assert h.spin_until(lambda: len(meas) == 1, 5.0)
                q = meas[0].quaternion
                qe = quaternion_from_matrix(R)
                assert abs(abs(np.dot([q.x, q.y, q.z, q.w], qe)) - 1.0) < 1e-12
            else:
                assert h.wait_for_publishers(f"/{ns}/markers", timeout=15.0)
    finally:
        elapsed, err = stop_process(proc, sig)
    assert proc.returncode == 0, err
    assert elapsed < 2.0
    assert "Traceback" not in err


BAD_PARAMS = {  # text, the reason's prefix, a needle from the reason
    "out_of_range": ("/**:\n  ros__parameters:\n    min_kci: 1.5\n", "error: invalid parameters", "min_kci"),
    "bad_design": ("/**:\n  ros__parameters:\n    design:\n      alpha: [1.0, 1.0, 1.0]\n",
                   "error: invalid parameters", "sum to 2*pi"),
    "int_for_double": ("/**:\n  ros__parameters:\n    min_kci: 1\n", "error: invalid parameters", "decimal point"),
    "yaml_syntax": ("/**:\n  ros__parameters:\n    min_kci: [1.0\n", "error: cannot start", "params file"),
    "missing_file": (None, "error: cannot start", "params file"),
}


@pytest.mark.parametrize("case", list(BAD_PARAMS))
def test_invalid_params_file_is_refused_with_the_reason(tmp_path, case):
    text, prefix, needle = BAD_PARAMS[case]
    path = tmp_path / "bad.yaml"
    if text is not None:
        path.write_text(text)
    proc = subprocess.run([str(BIN / "ik_node"), "--ros-args", "--params-file", str(path)], capture_output=True,
                          text=True, timeout=20, env=os.environ.copy())
    assert proc.returncode == 2
    assert prefix in proc.stderr and needle in proc.stderr
    assert "Traceback" not in proc.stderr


def test_sigkilled_driver_process_is_reported_stale_and_a_restart_resumes_the_loop():
    """ik_node and fk_node in this process, the drive in another: SIGKILL it, then start a new one."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.parameter import Parameter
    from rclpy.time import Time
    from sst_kinematics.nodes.fk_node import FKNode
    from sst_kinematics.nodes.ik_node import IKNode
    from sst_msgs_py.testing.ros import unique_name

    ns = f"proc_kill_{os.getpid()}"
    design = SSTDesign.isotropic()
    R = matrix_from_zyz(0.7, 0.9, 0.1)
    q = quaternion_from_matrix(R)
    gamma = inverse_kinematics(design, R).gamma
    with RosHarness() as h:
        ik = h.add(IKNode(unique_name("ik_node"), namespace=ns, context=h.context))
        fk = h.add(FKNode(unique_name("fk_node"), namespace=ns, context=h.context,
                          parameter_overrides=[Parameter("stale_timeout", value=0.3)]))
        js = h.collect(JointState, f"/{ns}/joint_states")
        diags = h.collect(DiagnosticArray, "/diagnostics")
        pub = h.publisher(Quaternion, f"/{ns}/target_orientation")

        def fk_level():
            s = latest_status(diags, fk.get_name())
            return s.level if s is not None else None

        def fk_values() -> dict[str, str]:
            s = latest_status(diags, fk.get_name())
            return {kv.key: kv.value for kv in s.values} if s is not None else {}

        drv = start("motor_driver_node", ns, "-p", "autostart:=true")
        try:
            assert h.spin_until(lambda: len(js) > 10, 15.0)
            pub.publish(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
            assert h.spin_until(lambda: np.max(np.abs(np.array(js[-1].position) - gamma)) < 1e-5, 5.0)
            drv.kill()  # SIGKILL: no clean-up at all
            drv.wait(timeout=5.0)
            # STALE for the kill, not fk_node's first status (no joint_states yet: it may still be the latest when
            # the loop ran within one diagnostics period): one that reports the age of the last joint_states
            assert h.spin_until(lambda: fk_level() == DiagnosticStatus.STALE and "joint_states_age_s" in fk_values(),
                                10.0)
            age = float(fk_values()["joint_states_age_s"])
            assert age > 0.3, age  # for the reason it gives: joint_states older than stale_timeout
            # the new drive's own messages, by their stamps (the drive's clock is this host's system clock): a
            # loaded host may still deliver the dead drive's last joint_states (at gamma) after this point
            restarted_ns = time.time_ns()
            drv = start("motor_driver_node", ns, "-p", "autostart:=true")

            def new_drive():
                return [m for m in js if Time.from_msg(m.header.stamp).nanoseconds > restarted_ns]

            assert h.spin_until(lambda: len(new_drive()) > 10
                                and np.max(np.abs(np.array(new_drive()[-1].position) - gamma)) < 1e-5, 20.0), \
                "the restarted drive did not resume the loop"
            assert ik.diagnostics.counters["commands_republished"] >= 1  # the only way it learnt the set-point
            assert h.spin_until(lambda: fk_level() == DiagnosticStatus.OK, 3.0)
        finally:
            if drv.poll() is None:
                stop_process(drv, signal.SIGTERM)
