"""``sst_calibration_demo``: the accuracy gap encoders cannot see, and calibration closing it.

Three steps, all on simulated time with a simulated *built* device (``--real-geometry``) under nodes that
run the nominal ``--params-file``, for either mechanism, the params file's (``mechanism``, else the SST; as
``sst_bringup`` decides it):

1. record a calibration run: the D-optimal poses of the committed ``calibration`` scenario (SST) or
   ``calibration_rrr`` scenario (3-RRR);
2. ``sst-analyze calibrate`` it into a calibrated params file;
3. drive the same scripted targets (:data:`DEMOS`: the mechanism's check targets) twice, with the nominal and
   with the calibrated params, and print per target the tool error measured by the external sensor
   (``tool_imu``, mapped into the base frame with the calibrated sensor rotations) beside ``tracking_error``
   (encoders).

Command line::

    sst_calibration_demo [--params-file FILE] [--real-geometry FILE] [--seed N] [--out DIR] [--json]

``--params-file`` defaults to ``config/isotropic.yaml`` (the SST; give ``config/agile_eye.yaml`` for the 3-RRR),
``--real-geometry`` to the mechanism's example built device, ``config/as_built_example.yaml`` (SST) or
``config/as_built_rrr_example.yaml`` (3-RRR); a device of the other mechanism, or a file that holds none, is
refused (exit status 2). ``--seed`` seeds the simulated sensor's noise (default 7, the committed runs'). Several
devices checked with the same seed share one noise realisation (the same draws at the same poses), so their
parameter errors are correlated: give each device its own seed before pooling their |error| / std
(docs/calibration.md, "Are the standard errors right?").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sst_msgs_py.console import quiet_broken_pipe

ZYZ = tuple[float, float, float]


@dataclass(frozen=True)
class MechanismDemo:
    """What the demo does for one mechanism: its display name, its example nominal params (``config/<nominal>``),
    the scenario (``bag_scenarios.SCENARIOS``) whose poses it records, the default built device
    (``config/<device>``) and the closed-loop check's targets, ZYZ (theta, phi, psi) in deg: reachable and well
    conditioned on the nominal design, nearer home than the calibration poses."""

    name: str
    nominal: str
    scenario: str
    device: str
    targets_zyz_deg: tuple[ZYZ, ...]


DEMOS: dict[str, MechanismDemo] = {
    # the isotropic SST: home (45, 54.7, 0) and five tilts/twists 22-29 deg from it, KCI 0.72-0.83 (the
    # calibration poses lie 40-59 deg from home)
    "sst": MechanismDemo("SST", "isotropic.yaml", "calibration", "as_built_example.yaml",
                         ((60.0, 45.0, 10.0), (30.0, 65.0, -15.0), (50.0, 50.0, 25.0), (45.0, 54.7356103, 0.0),
                          (20.0, 60.0, 5.0), (70.0, 58.0, -20.0))),
    # the Agile Eye: home (R = I) and tilts of 20 deg at three azimuths, two of 15 deg with a +-10 deg twist,
    # 15-22 deg from home, KCI 0.70-0.73 (the calibration poses lie 33-44 deg from home at KCI 0.50-0.53)
    "rrr": MechanismDemo("3-RRR", "agile_eye.yaml", "calibration_rrr", "as_built_rrr_example.yaml",
                         ((0.0, 0.0, 0.0), (30.0, 20.0, -30.0), (150.0, 20.0, -150.0), (-90.0, 20.0, 90.0),
                          (90.0, 15.0, -80.0), (-150.0, 15.0, 140.0))),
}
"""The demo of each mechanism (``mechanism`` parameter value -> :class:`MechanismDemo`)."""
SENSOR_SEED = 7
"""Default seed of the simulated sensor's noise (the committed calibration runs')."""
HOLD = 1.2
"""s per target (the drive settles well within it); the last SETTLED s of each hold are evaluated."""
SETTLED = 0.4


@dataclass(frozen=True)
class TargetResult:
    """One target: tool error by the sensor (mean reading vs target) and the encoders' tracking error, rad."""

    zyz_deg: tuple[float, float, float]
    tool_error: float
    tracking_error: float
    readings: int


def run_targets(params_file: str | Path, real_geometry: str | Path, world: np.ndarray, mount: np.ndarray,
                *, noise_std: float | None = None, domain_id: int | None = None, seed: int = SENSOR_SEED
                ) -> list[TargetResult]:
    """Drive the check targets of the params file's mechanism (:data:`DEMOS`) with the nodes on ``params_file``
    and the device ``real_geometry`` (a device of that mechanism).

    ``world``, ``mount``: (3, 3) the sensor's rotations as identified (the tool in the base frame is
    W^T R_s M^T). Returns one :class:`TargetResult` per target.

    Raises:
        BringupError: ``real_geometry`` holds no device of the mechanism; SuiteError: a bad ``mechanism`` in
            ``params_file``.
    """
    from geometry_msgs.msg import Quaternion, Vector3Stamped
    from sensor_msgs.msg import Imu
    from sst_kinematics.so3.quaternions import matrix_from_quaternion, quaternion_from_matrix
    from sst_kinematics.so3.rotations import matrix_from_zyz, rotation_mean
    from sst_kinematics.so3.rotvec import rotvec_from_matrix

    from sst_msgs_py import qos, topics

    from .bringup import Bringup
    from .calibration_run import sensor_overrides
    from .suite import resolve_mechanism

    mechanism = resolve_mechanism(params_file, None)  # as the bringup decides it
    zyz_targets = DEMOS[mechanism].targets_zyz_deg
    sensor = sensor_overrides(real_geometry, noise_std=noise_std, seed=seed, mechanism=mechanism)
    bringup = Bringup(params_file, sim_time=True, sim_step=0.01, real_time_factor=0.0, tool_sensor=True,
                      without=("viz_node", "stiffness_node"), domain_id=domain_id, start_paused=True,
                      overrides={"tool_sensor_node": sensor, "motor_driver_node": {"rate_hz": 100.0}})
    imu: list[tuple[float, np.ndarray]] = []
    track: list[tuple[float, float]] = []
    with bringup:
        probe = bringup.create_node("sst_calibration_check")
        pub = probe.create_publisher(Quaternion, topics.TARGET_ORIENTATION.name, qos.profile(topics.TARGET_ORIENTATION))

        def on_imu(m: Imu) -> None:
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            imu.append((t, np.array([m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w])))

        def on_track(m: Vector3Stamped) -> None:
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            track.append((t, math.sqrt(m.vector.x**2 + m.vector.y**2 + m.vector.z**2)))

        probe.create_subscription(Imu, topics.TOOL_IMU.name, on_imu, qos.profile(topics.TOOL_IMU))
        probe.create_subscription(Vector3Stamped, topics.TRACKING_ERROR.name, on_track,
                                  qos.profile(topics.TRACKING_ERROR))
        bringup.wait_matched(20.0)
        t0 = bringup.now_s
        rotations = []
        for k, zyz in enumerate(zyz_targets):
            R = matrix_from_zyz(*np.radians(zyz))
            rotations.append(R)
            x, y, z, w = (float(c) for c in quaternion_from_matrix(R))
            bringup.call_at(t0 + 0.1 + HOLD * k, lambda x=x, y=y, z=z, w=w: pub.publish(Quaternion(x=x, y=y, z=z, w=w)))
        bringup.resume()
        bringup.wait_until(t0 + 0.1 + HOLD * len(rotations) + 0.05, wall_timeout=120.0)
    out = []
    for k, (zyz, R) in enumerate(zip(zyz_targets, rotations)):
        end = t0 + 0.1 + HOLD * (k + 1)
        qs = [q for t, q in imu if end - SETTLED <= t < end]
        te = [e for t, e in track if end - SETTLED <= t < end]
        if not qs or not te:
            raise RuntimeError(f"no tool_imu or tracking_error received while holding target {k + 1}")
        R_s = rotation_mean(matrix_from_quaternion(np.array(qs)))
        tool = world.T @ R_s @ mount.T
        err = float(np.linalg.norm(rotvec_from_matrix(tool @ R.T)))
        out.append(TargetResult(tuple(zyz), err, float(np.mean(te)), len(qs)))
    return out


def device_refusal(real_geometry: str | Path, mechanism: str, params_file: str | Path) -> str | None:
    """None if ``real_geometry`` holds a built device of ``mechanism`` (the ``params_file``'s), else why not, in
    one line; a device of the other mechanism (by its ``mechanism`` key or its layout) is named as such."""
    from sst_kinematics.mechanism import MECHANISMS

    from .suite import SuiteError, params_file_mechanism

    try:
        declared = params_file_mechanism(real_geometry)
    except (SuiteError, ValueError) as exc:  # (ParamsFileError is a ValueError)
        return f"--real-geometry: {exc}"
    if declared not in (None, mechanism):
        other = declared
    else:
        error = _device_error(real_geometry, mechanism)
        if error is None:
            return None
        other = next((m for m in MECHANISMS if m != mechanism and _device_error(real_geometry, m) is None), None)
        if other is None:
            return f"--real-geometry: {error}"
    want, got = DEMOS[mechanism], DEMOS[other]
    return (f"--real-geometry {real_geometry} is for the {got.name}, but --params-file {params_file} runs the "
            f"{want.name}: give a built {want.name} (e.g. config/{want.device}) or a {got.name} params file "
            f"(e.g. config/{got.nominal})")


def _device_error(path: str | Path, mechanism: str) -> str | None:
    """None if ``path`` holds a built device of ``mechanism`` (``real_geometry_overrides``), else its error."""
    from .bringup import BringupError, real_geometry_overrides

    try:
        real_geometry_overrides(path, mechanism)
    except BringupError as exc:
        return str(exc)
    return None


@quiet_broken_pipe
def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``sst_calibration_demo``: 0 when calibration brings the tool error to the noise level."""
    from sst_kinematics.params_file import ParamsFileError

    from .analyze import cli as analyze
    from .bag_scenarios import SCENARIOS, generate
    from .bringup import default_params_file, keep_discovery_local
    from .calibration_run import as_built_file, sensor_overrides
    from .suite import SuiteError, resolve_mechanism

    p = argparse.ArgumentParser(prog="sst_calibration_demo", description=__doc__.split("\n\n")[0])
    p.add_argument("--params-file", type=Path, default=None, help="nominal params, of either mechanism (default "
                   "isotropic.yaml, the SST; agile_eye.yaml for the 3-RRR)")
    p.add_argument("--real-geometry", type=Path, default=None, help="the simulated built device, of the params "
                   "file's mechanism (default config/as_built_example.yaml, 3-RRR config/as_built_rrr_example.yaml)")
    p.add_argument("--seed", type=int, default=SENSOR_SEED,
                   help=f"seed of the simulated sensor's noise (default {SENSOR_SEED}; one per device when pooling devices)")
    p.add_argument("--out", type=Path, default=None, help="keep the bag, the params file and the plot here")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    ns = p.parse_args(argv)
    if not 0 <= ns.seed <= 2**31 - 1:
        p.error(f"--seed must lie in [0, 2^31 - 1], got {ns.seed}")
    params = ns.params_file or default_params_file()
    try:
        mechanism = resolve_mechanism(params, None)  # as the bringup decides it
    except (SuiteError, ParamsFileError) as exc:
        p.exit(2, f"sst_calibration_demo: error: {exc}\n")
    demo = DEMOS[mechanism]
    real = ns.real_geometry or as_built_file(demo.device)
    refused = device_refusal(real, mechanism, params)
    if refused:
        p.exit(2, f"sst_calibration_demo: error: {refused}\n")
    keep_discovery_local()
    with tempfile.TemporaryDirectory(prefix="sst_calibration_demo.") as tmp:
        out = Path(ns.out) if ns.out is not None else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        bag = out / "calibration"
        if bag.exists():
            raise SystemExit(f"sst_calibration_demo: {bag} exists; choose another --out")
        say = (lambda *a: print(*a, file=sys.stderr, flush=True)) if ns.json else (lambda *a: print(*a, flush=True))
        # the mechanism's committed scenario's poses, under the --params-file nodes, on the --real-geometry device
        scenario = dataclasses.replace(SCENARIOS[demo.scenario], params_file=str(params), overrides={
            **SCENARIOS[demo.scenario].overrides,
            "tool_sensor_node": sensor_overrides(real, seed=ns.seed, mechanism=mechanism)})
        say(f"1/3 recording the {demo.name} calibration run ({len(scenario.targets)} D-optimal poses, simulated "
            "built device) ...")
        generate(scenario, bag, progress=False)
        say("2/3 sst-analyze calibrate ...")
        calibrated = out / "calibrated.yaml"
        import contextlib
        import io

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = analyze.main(["calibrate", str(bag), "--params-file", str(params), "--json", "--params-out",
                               str(calibrated), "--plot", str(out / "calibration_residuals.png")])
        if rc != 0:
            say("sst_calibration_demo: calibration failed")
            return 1
        cal = json.loads(buf.getvalue())
        from sst_kinematics.so3.rotvec import matrix_from_rotvec

        P = cal["parameters"]
        W = matrix_from_rotvec([P[f"world_{a}"]["value"] for a in "xyz"])
        M = matrix_from_rotvec([P[f"mount_{a}"]["value"] for a in "xyz"])
        say("3/3 the same targets with the nominal and with the calibrated params ...")
        before = run_targets(params, real, W, M, seed=ns.seed)
        after = run_targets(calibrated, real, W, M, seed=ns.seed)
    sigma = cal["sensor_noise_rad"]
    noise = math.sqrt(3.0) * sigma / math.sqrt(min(r.readings for r in after))
    ok = max(r.tool_error for r in after) <= 4.0 * noise
    result = {"mechanism": mechanism, "calibration": {k: cal[k] for k in ("residual_before_rad", "residual_after_rad", "identifiable",
                                                   "params_file")},
              "targets": [{"zyz_deg": b.zyz_deg, "tool_error_nominal_rad": b.tool_error,
                           "tool_error_calibrated_rad": a.tool_error, "tracking_error_nominal_rad": b.tracking_error,
                           "tracking_error_calibrated_rad": a.tracking_error} for b, a in zip(before, after)],
              "noise_level_rad": noise, "ok": ok}
    if ns.json:
        from .analyze.cli import emit_json

        emit_json(result)
        return 0 if ok else 1
    print(f"\n{demo.name} calibration demo: tool orientation vs target, by the external sensor (tool_imu), beside the"
          " encoders' tracking_error\n")
    print(f"{'target zyz [deg]':<24}{'nominal params':>30}{'calibrated params':>30}")
    print(f"{'':<24}{'tool err   tracking err':>30}{'tool err   tracking err':>30}")
    for b, a in zip(before, after):
        z = "(" + ", ".join(f"{v:g}" for v in b.zyz_deg) + ")"
        print(f"{z:<24}{math.degrees(b.tool_error):>11.4f} deg {b.tracking_error:>10.1e} rad"
              f"{math.degrees(a.tool_error):>11.4f} deg {a.tracking_error:>10.1e} rad")
    tb = np.array([r.tool_error for r in before])
    ta = np.array([r.tool_error for r in after])
    print(f"\ntool error rms: {math.degrees(np.sqrt(np.mean(tb**2))):.4f} deg before, "
          f"{math.degrees(np.sqrt(np.mean(ta**2))):.4f} deg after calibration; sensor noise level "
          f"{math.degrees(noise):.4f} deg. The encoders' tracking error is ~0 in both: they cannot see the gap.")
    print("result: " + ("calibrated targets land on target at the sensor-noise level" if ok else
                        "FAILED: calibrated tool error above 4x the sensor-noise level"))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
