"""tool_sensor_node (the simulated tool IMU) in the bringup, and calibration closing the loop.

The expected readings are computed here from the joint states the drive published, by the library's
forward kinematics of an SSTDesign built in the test and W R M, independently of the node's model code; on the
3-RRR (agile_eye.yaml, ``--tool-sensor --real-geometry FILE`` with the built device's rrr.deviation /
rrr.joint_offset) by the 3-RRR FK of the real device, and the refusals of bad device files. sst_calibration_demo
end to end on either mechanism: its measured tool errors against the ones predicted from the true device's FK.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState
from sst_bringup.bringup import Bringup, BringupError, real_geometry_overrides
from sst_kinematics.rrr.design import RRRDesign
from sst_kinematics.rrr.mechanism import RRRMechanism
from sst_kinematics.so3.quaternions import matrix_from_quaternion
from sst_kinematics.so3.rotvec import matrix_from_rotvec, rotvec_from_matrix
from sst_kinematics.sst.mechanism import SSTMechanism

from sst_kinematics import SSTDesign, forward_kinematics
from sst_msgs_py import qos, topics

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
AS_BUILT = ROOT / "sst_bringup" / "config" / "as_built_example.yaml"
AGILE = ROOT / "sst_bringup" / "config" / "agile_eye.yaml"
NODES = ["motor_driver_node", "tool_sensor_node"]


def _stamp(m) -> int:
    return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec


SST_REFUSED = ((Parameter("real.alpha", value=[2.0, 2.0, 2.0]), "2*pi"),  # sum != 2 pi
               (Parameter("rate_hz", value=0.0), ""))


def _run(overrides: dict, seconds: float = 0.6, initial=(0.4, 0.9, 0.6), refused=SST_REFUSED,
         **bringup) -> tuple[dict, dict, Bringup]:
    """The drive and the sensor in a paused sim-time bringup (``bringup``: more Bringup arguments): the joint
    states and IMU readings of ``seconds`` of sim time by stamp, and each ``(parameter, reason)`` refused."""
    js, imu = {}, {}
    drive = {"start_at_home": False, "initial_position": list(initial)}
    b = Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, nodes=NODES, tool_sensor=True,
                overrides={"tool_sensor_node": overrides, "motor_driver_node": drive}, **bringup)
    with b:
        probe = b.create_node("probe")
        probe.create_subscription(JointState, topics.JOINT_STATES.name, lambda m: js.__setitem__(_stamp(m), m),
                                  qos.profile(topics.JOINT_STATES))
        deep = QoSProfile(**{**{k: getattr(qos.profile(topics.TOOL_IMU), k) for k in ("reliability", "durability",
                                                                                     "history")}, "depth": 1000})
        probe.create_subscription(Imu, topics.TOOL_IMU.name, lambda m: imu.__setitem__(_stamp(m), m), deep)
        b.wait_matched(10.0)
        b.resume()
        b.wait_sim(seconds)
        node = b.nodes["tool_sensor_node"]
        for parameter, reason in refused:
            result = node.set_parameters([parameter])[0]
            assert not result.successful and reason in result.reason, (parameter.name, result.reason)
    return js, imu, b


def test_default_sensor_sees_what_the_encoders_fk_sees():
    js, imu, _ = _run({"noise_std": 0.0})
    assert len(imu) >= 50
    stamps = sorted(imu)
    assert set(np.diff(stamps)) == {10**7}  # rate_hz 100 on the joint states' stamps
    iso = SSTDesign.isotropic()
    for t in stamps:
        m = imu[t]
        assert m.header.frame_id == "sst_tool_imu"
        assert m.angular_velocity_covariance[0] == -1.0 and m.linear_acceleration_covariance[0] == -1.0
        R = forward_kinematics(iso, np.array(js[t].position))
        q = np.array([m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w])
        assert np.linalg.norm(rotvec_from_matrix(matrix_from_quaternion(q) @ R.T)) < 1e-9


def test_real_geometry_mounting_and_noise():
    sigma = math.radians(0.05)
    real = real_geometry_overrides(AS_BUILT)
    world, mount = [0.1, -0.2, 0.7], [0.3, -1.2, 0.5]
    js, imu, _ = _run({**real, "noise_std": sigma, "seed": 3, "world_rotation": world, "mount_rotation": mount},
                      seconds=2.0)
    d = yaml.safe_load(AS_BUILT.read_text())["/**"]["ros__parameters"]["design"]
    device = SSTDesign(base=np.array(d["base"]).reshape(3, 3).T, alpha=d["alpha"])  # offsets added by hand below
    W, M = matrix_from_rotvec(world), matrix_from_rotvec(mount)
    errs = []
    for t, m in imu.items():
        R = forward_kinematics(device, np.array(js[t].position) + np.array(d["joint_offset"]))
        q = np.array([m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w])
        errs.append(rotvec_from_matrix(matrix_from_quaternion(q) @ (W @ R @ M).T))
        np.testing.assert_allclose(np.array(m.orientation_covariance).reshape(3, 3), np.eye(3) * sigma**2)
    errs = np.array(errs)
    assert len(errs) >= 150
    assert abs(np.sqrt(np.mean(errs**2)) / sigma - 1.0) < 0.15  # the stated noise, per axis
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * sigma / np.sqrt(len(errs)))  # no bias: the geometry is right


def test_a_bad_real_geometry_file_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    design:\n      base: [1.0, 0.0, 0.0]\n      alpha: [2.0, 2.0, 2.0]\n")
    with pytest.raises(BringupError, match="invalid design"):
        Bringup(tool_sensor=True, real_geometry=bad)
    with pytest.raises(BringupError, match="no /"):
        (tmp_path / "empty.yaml").write_text("a: 1\n")
        Bringup(tool_sensor=True, real_geometry=tmp_path / "empty.yaml")


def test_calibrated_params_land_the_targets_on_target(tmp_path):
    """Closing the loop: calibrate the committed bag, then the same targets with nominal vs calibrated params."""
    import contextlib
    import io
    import json

    from sst_bringup.analyze import cli
    from sst_bringup.calibration_demo import run_targets

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["calibrate", str(ROOT / "bags" / "calibration"), "--json", "--params-out",
                         str(tmp_path / "cal.yaml")]) == 0
    cal = json.loads(buf.getvalue())
    P = cal["parameters"]
    W = matrix_from_rotvec([P[f"world_{a}"]["value"] for a in "xyz"])
    M = matrix_from_rotvec([P[f"mount_{a}"]["value"] for a in "xyz"])
    before = run_targets(ROOT / "sst_bringup" / "config" / "isotropic.yaml", AS_BUILT, W, M)
    after = run_targets(tmp_path / "cal.yaml", AS_BUILT, W, M)
    noise = math.sqrt(3) * cal["sensor_noise_rad"] / math.sqrt(min(r.readings for r in after))
    assert min(r.tool_error for r in before) > math.radians(0.1)       # the gap the encoders do not see ...
    assert max(r.tracking_error for r in before) < 1e-4                 # ... (they say: on target)
    assert max(r.tool_error for r in after) < 4 * noise                 # calibrated: at the sensor-noise level
    assert max(r.tracking_error for r in after) < 1e-4
    # every node loads the calibrated file, the stiffness and compensator nodes included
    from sst_kinematics.params_file import design_from_values

    d = yaml.safe_load((tmp_path / "cal.yaml").read_text())["/**"]["ros__parameters"]["design"]
    expected = design_from_values({f"design.{k}": v for k, v in d.items()})
    b = Bringup(tmp_path / "cal.yaml", compensate=True, tool_sensor=True)
    b.start()
    try:
        assert {"ik_node", "fk_node", "stiffness_node", "compensator_node", "tool_sensor_node"} <= set(b.nodes)
        for name, node in b.nodes.items():
            if name != "sst_record":  # (the recorder has no design)
                assert node.design_params.design == expected, name
    finally:
        b.stop()


def test_nodes_honour_the_joint_offset():
    """ik_node commands joint = model - offset; the drive starts at home in joint angles; fk_node adds it back."""
    from geometry_msgs.msg import Quaternion, QuaternionStamped
    from sst_kinematics.so3.quaternions import quaternion_from_matrix
    from sst_kinematics.so3.rotations import matrix_from_zyz

    from sst_kinematics import inverse_kinematics

    offset = [0.02, -0.01, 0.015]
    R = matrix_from_zyz(1.0, 0.9, 0.1)
    over = {n: {"design.joint_offset": offset} for n in ("ik_node", "motor_driver_node", "fk_node")}
    cmds, meas = [], []
    with Bringup(sim_time=True, real_time_factor=0.0, start_paused=True, nodes=["ik_node", "motor_driver_node",
                                                                                  "fk_node"], overrides=over) as b:
        probe = b.create_node("probe")
        probe.create_subscription(JointState, topics.ACTUATOR_COMMANDS.name, cmds.append, qos.RELIABLE)
        probe.create_subscription(QuaternionStamped, topics.MEASURED_ORIENTATION.name, meas.append, qos.RELIABLE)
        pub = probe.create_publisher(Quaternion, topics.TARGET_ORIENTATION.name, qos.RELIABLE)
        b.wait_matched(10.0)
        b.resume()
        b.wait_sim(0.1)
        home = meas[-1].quaternion  # the drive started at home: fk_node sees the home pose
        from sst_kinematics import home_pose
        assert np.linalg.norm(rotvec_from_matrix(matrix_from_quaternion([home.x, home.y, home.z, home.w])
                                               @ home_pose(SSTDesign.isotropic()).T)) < 1e-5
        x, y, z, w = (float(c) for c in quaternion_from_matrix(R))
        pub.publish(Quaternion(x=x, y=y, z=z, w=w))
        b.wait_sim(1.0)
    gamma = inverse_kinematics(SSTDesign.isotropic(), R).gamma
    np.testing.assert_allclose(cmds[-1].position, gamma - np.array(offset), atol=1e-12)
    q = meas[-1].quaternion
    assert np.linalg.norm(rotvec_from_matrix(matrix_from_quaternion([q.x, q.y, q.z, q.w]) @ R.T)) < 1e-4


def test_drive_a_running_device_through_the_poses_and_calibrate_its_bag(tmp_path):
    """The real-rig flow on wall time: calibration-poses -> sst_calibration_drive (its own process) beside a
    running, recording suite on the built device -> sst-analyze calibrate of that bag."""
    import contextlib
    import io
    import json
    import subprocess
    import sys

    from sst_bringup.analyze import cli

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["calibration-poses", "-n", "10", "--json"]) == 0
    (tmp_path / "poses.json").write_text(buf.getvalue())
    exe = Path(sys.executable).parent / "sst_calibration_drive"
    bag = tmp_path / "bag"
    with Bringup(record=True, bag_dir=bag, tool_sensor=True, real_geometry=AS_BUILT, without=("viz_node",),
                 overrides={"tool_sensor_node": {"rate_hz": 50.0, "mount_rotation": [0.3, -1.2, 0.5]}}):
        proc = subprocess.run([str(exe), str(tmp_path / "poses.json"), "--hold", "0.3"], capture_output=True,
                              text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "10 of 10 poses reached" in proc.stdout
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["calibrate", str(bag), "--json"]) == 0
    res = json.loads(buf.getvalue())
    assert res["poses"] >= 10 and res["identifiable"]  # (the resting start pose counts too)
    assert res["residual_after_rad"] < 0.2 * res["residual_before_rad"]
    bad = tmp_path / "bad.json"
    bad.write_text('{"poses": [{"quaternion": [0, 0, 0, 2]}]}')
    proc = subprocess.run([str(exe), str(bad)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "not a unit quaternion" in proc.stderr


def test_the_drive_holds_each_pose_on_the_recording_clock_under_slow_sim_time(tmp_path):
    """Sim time at a quarter of real time: sst_calibration_drive must hold --hold s of *simulated* time (the
    clock the bag is stamped with), so the bag holds at least hold x rate settled readings at every pose.
    (A hold timed on the wall clock gives a quarter of that: 5 readings, not 20.)"""
    import contextlib
    import io
    import subprocess
    import sys

    from sst_bringup.analyze import cli
    from sst_bringup.analyze.calibration_data import read_recording, settled_poses

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["calibration-poses", "-n", "4", "--json"]) == 0
    (tmp_path / "poses.json").write_text(buf.getvalue())
    exe = Path(sys.executable).parent / "sst_calibration_drive"
    bag = tmp_path / "bag"
    rate, hold = 50.0, 0.4
    with Bringup(sim_time=True, real_time_factor=0.25, sim_step=0.01, record=True, bag_dir=bag, tool_sensor=True,
                 real_geometry=AS_BUILT, without=("viz_node", "stiffness_node"),
                 overrides={"tool_sensor_node": {"rate_hz": rate}, "motor_driver_node": {"rate_hz": 100.0}}):
        proc = subprocess.run([str(exe), str(tmp_path / "poses.json"), "--hold", str(hold)], capture_output=True,
                              text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "4 of 4 poses reached and held" in proc.stdout
    data = settled_poses(read_recording(bag), min_samples=1)
    # each commanded pose: settled over the 0.2 s window, then held 0.4 s of stamps -> >= 20 readings at 50 Hz
    long_holds = int(np.sum(data.counts >= int(hold * rate)))
    assert long_holds >= 4, data.counts.tolist()


# ------------------------------------------------------------------ the 3-RRR (agile_eye.yaml, --real-geometry FILE)
def _device_file(tmp_path: Path) -> tuple[Path, RRRDesign]:
    rng = np.random.default_rng(4)
    dev, off = rng.normal(0, math.radians(1.0), 18), rng.normal(0, math.radians(1.0), 3)
    path = tmp_path / "built_rrr.yaml"
    path.write_text("/**:\n  ros__parameters:\n    rrr:\n"
                    f"      deviation: [{', '.join(repr(float(x)) for x in dev)}]\n"
                    f"      joint_offset: [{', '.join(repr(float(x)) for x in off)}]\n")
    a = RRRDesign.agile_eye()
    return path, RRRDesign(a.alpha1, a.alpha2, a.beta1, a.beta2, deviation=dev, joint_offset=off)


def test_rrr_sensor_reads_the_real_device(tmp_path):
    path, real = _device_file(tmp_path)
    over = real_geometry_overrides(path, "rrr")
    np.testing.assert_allclose(over["real.rrr.deviation"], real.deviation, atol=0)
    world, mount = [0.2, 0.1, -0.4], [1.0, -0.3, 0.2]
    js, imu, b = _run({"noise_std": 0.0, "world_rotation": world, "mount_rotation": mount}, seconds=0.5,
                      initial=(0.3, -0.2, 0.4),
                      refused=((Parameter("real.rrr.deviation", value=[0.0] * 6 + [3.0] + [0.0] * 11), ""),),
                      params_file=AGILE, real_geometry=path)
    assert b.mechanism == "rrr" and "tool_sensor_node" in b.node_names
    assert len(imu) >= 30
    W, M = matrix_from_rotvec(world), matrix_from_rotvec(mount)
    true_mech, nominal = RRRMechanism(real), RRRMechanism()
    R_prev = np.eye(3)
    for t in sorted(imu):
        q_joint = np.array(js[t].position)
        sol = true_mech.fk(q_joint, R_prev)
        assert sol.converged
        R_prev = sol.R
        m = imu[t]
        R_s = matrix_from_quaternion(np.array([m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]))
        assert np.linalg.norm(rotvec_from_matrix(R_s @ (W @ sol.R @ M).T)) < 1e-9
    R_nom = nominal.fk(q_joint, R_prev).R  # the nominal model at the same joints is degrees away
    assert np.degrees(np.linalg.norm(rotvec_from_matrix(R_nom @ sol.R.T))) > 0.5


def test_a_bad_rrr_real_geometry_file_is_refused(tmp_path):
    none = tmp_path / "none.yaml"
    none.write_text("/**:\n  ros__parameters:\n    rrr:\n      alpha1: 1.5\n")
    with pytest.raises(BringupError, match="no /"):
        Bringup(params_file=AGILE, tool_sensor=True, real_geometry=none)
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    rrr:\n      deviation: [1.0, 2.0]\n")
    with pytest.raises(BringupError, match="invalid 3-RRR device"):
        Bringup(params_file=AGILE, tool_sensor=True, real_geometry=bad)



def _built(mechanism: str, path: Path):
    """The Mechanism of a params file's built device (SST: design.base/alpha/joint_offset; 3-RRR: rrr.deviation /
    rrr.joint_offset on the Agile Eye), built here from the YAML."""
    values = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    if mechanism == "sst":
        d = values["design"]
        return SSTMechanism(SSTDesign(base=np.array(d["base"]).reshape(3, 3).T, alpha=d["alpha"],
                                      joint_offset=d["joint_offset"]))
    r, a = values["rrr"], RRRDesign.agile_eye()
    return RRRMechanism(RRRDesign(a.alpha1, a.alpha2, a.beta1, a.beta2, deviation=tuple(r["deviation"]),
                                  joint_offset=tuple(r["joint_offset"])))


@pytest.mark.parametrize(("mechanism", "params", "device", "least_before_deg"), [
    ("sst", None, AS_BUILT, 0.1),
    ("rrr", AGILE, ROOT / "sst_bringup" / "config" / "as_built_rrr_example.yaml", 0.5)])
def test_calibration_demo_lands_the_targets_on_target(tmp_path, capfd, mechanism, params, device, least_before_deg):
    """sst_calibration_demo (default: the SST; --params-file agile_eye.yaml: the 3-RRR) end to end: the
    mechanism's calibration poses on its example built device, calibrated, then its check targets. Each tool
    error the sensor measures is the one predicted here from the true device's FK at the joints the nominal (then
    the calibrated) model commands, seen through the simulated sensor's true W, M and the identified ones:
    tenths of a degree (SST) or degrees (3-RRR) before, the noise level after."""
    import contextlib
    import io
    import json

    from sst_bringup.analyze import cli
    from sst_bringup.calibration_demo import DEMOS
    from sst_bringup.calibration_demo import main as demo
    from sst_bringup.calibration_run import MOUNT_ROTATION, WORLD_ROTATION
    from sst_kinematics.so3.quaternions import quaternion_from_matrix
    from sst_kinematics.so3.rotations import matrix_from_zyz

    out = tmp_path / "demo"
    assert demo((["--params-file", str(params)] if params else []) + ["--out", str(out), "--json"]) == 0
    res = json.loads(capfd.readouterr().out)
    assert res["mechanism"] == mechanism and res["ok"]
    buf = io.StringIO()  # the recording: the mechanism's 30 poses, every one accepted by the nominal nodes
    with contextlib.redirect_stdout(buf):
        assert cli.main(["calibrate", str(out / "calibration"), "--params-file", str(params or ROOT / "sst_bringup"
                                                                                     / "config" / "isotropic.yaml"),
                         "--json"]) == 0
    cal = json.loads(buf.getvalue())
    assert cal["targets"]["accepted"] == 30 and cal["poses"] >= 30 and cal["identifiable"]
    P = cal["parameters"]
    W = matrix_from_rotvec([P[f"world_{a}"]["value"] for a in "xyz"])
    M = matrix_from_rotvec([P[f"mount_{a}"]["value"] for a in "xyz"])
    W0, M0 = matrix_from_rotvec(WORLD_ROTATION), matrix_from_rotvec(MOUNT_ROTATION)
    true = _built(mechanism, device)
    models = {"nominal": SSTMechanism() if mechanism == "sst" else RRRMechanism(),
              "calibrated": _built(mechanism, out / "calibrated.yaml")}
    noise = res["noise_level_rad"]  # sqrt(3) x 0.02 deg / sqrt(10 readings) at the sensor's 25 Hz
    assert noise == pytest.approx(math.sqrt(3) * math.radians(0.02) / math.sqrt(10), rel=0.3)
    targets = DEMOS[mechanism].targets_zyz_deg
    assert [tuple(t["zyz_deg"]) for t in res["targets"]] == list(targets)
    for zyz, got in zip(targets, res["targets"]):
        R = matrix_from_zyz(*np.radians(zyz))
        for which, model in models.items():
            sol = model.solve(tuple(quaternion_from_matrix(R)), 0.5)
            assert sol.feasible, (zyz, sol.message)  # reachable, KCI >= 0.5 on either model
            fk = true.fk(np.array(sol.joints), R)
            assert fk.converged
            tool = W.T @ (W0 @ fk.R @ M0) @ M.T  # what the sensor reads, mapped back with the identified W, M
            predicted = float(np.linalg.norm(rotvec_from_matrix(tool @ R.T)))
            assert abs(got[f"tool_error_{which}_rad"] - predicted) < 4 * noise, (zyz, which)
        assert got["tool_error_nominal_rad"] > math.radians(least_before_deg)  # the built device is off ...
        assert got["tracking_error_nominal_rad"] < 1e-4  # ... and the encoders say: on target
        assert got["tool_error_calibrated_rad"] < 4 * noise
