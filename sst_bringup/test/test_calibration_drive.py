"""sst_calibration_drive's settle and hold rule on the joint_states stamps (StampClock), without ROS."""

import math
from pathlib import Path

import pytest
from sst_bringup.calibration_drive import StampClock, main


def _feed(clock: StampClock, t0: float, t1: float, dt: float, speed: float) -> None:
    n = round((t1 - t0) / dt)
    for k in range(n):
        clock.add(t0 + k * dt, [0.1, 0.2, 0.3], [speed, 0.0, 0.0])


def test_still_and_moved_are_judged_by_the_stamps_not_by_arrival():
    c = StampClock()
    assert math.isnan(c.now) and not c.still(0.0, 1.0, 1e-3)
    _feed(c, 0.0, 1.0, 0.01, 0.5)  # moving until t = 1 s (stamps)
    _feed(c, 1.0, 1.3, 0.01, 0.0)  # at rest from t = 1 s
    assert c.now == pytest.approx(1.29)
    assert c.still(c.now - 0.2, c.now, 1e-3)  # 0.2 s of stamps at rest
    assert not c.still(c.now - 0.35, c.now, 1e-3)  # the window reaches back into the move
    assert not c.still(c.now - 0.2, c.now + 0.05, 1e-3)  # no stamp yet at the window's end: not judged
    assert not c.moved(1.0, 1e-3) and c.moved(0.95, 1e-3)
    c.add(1.29, [0.1, 0.2, 0.3], [1.0, 0.0, 0.0])  # a repeated stamp carries no time (and no speed)
    assert not c.moved(1.0, 1e-3)
    c.add(1.40, [0.1, 0.2, 0.3], [2e-3, 0.0, 0.0])  # moved during a hold begun at 1.2
    assert c.moved(1.2, 1e-3)


def test_speed_from_positions_when_the_drive_reports_none():
    c = StampClock()
    c.add(0.0, [0.0, 0.0, 0.0], [])
    c.add(0.5, [0.0, 0.001, 0.0], [])  # 1e-3 rad in 0.5 s of stamps: 2e-3 rad/s
    assert c.speed[0] == math.inf and c.speed[1] == pytest.approx(2e-3)


@pytest.mark.parametrize("opt", ["--hold", "--settle-window", "--timeout", "--stall", "--velocity-threshold"])
def test_non_positive_durations_are_refused(tmp_path, capsys, opt):
    poses = tmp_path / "p.json"
    poses.write_text('{"poses": [{"quaternion": [0, 0, 0, 1]}]}')
    assert main([str(poses), opt, "0"]) == 2
    assert f"{opt} must be positive" in capsys.readouterr().err


def test_calibration_demo_refuses_a_bad_sensor_seed(capsys):
    from sst_bringup.calibration_demo import main as demo

    with pytest.raises(SystemExit) as exc:
        demo(["--seed", "-1"])
    assert exc.value.code == 2 and "--seed must lie in [0, 2^31 - 1]" in capsys.readouterr().err


CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.mark.parametrize(("params", "real", "says"), [
    ("agile_eye.yaml", "as_built_example.yaml", "is for the SST, but --params-file"),  # by its layout
    ("agile_eye.yaml", "isotropic.yaml", "runs the 3-RRR: give a built 3-RRR (e.g. config/as_built_rrr_example.yaml)"),
    (None, "as_built_rrr_example.yaml", "is for the 3-RRR, but --params-file"),  # by its mechanism: rrr
    (None, "agile_eye.yaml", "runs the SST: give a built SST (e.g. config/as_built_example.yaml)"),
    ("agile_eye.yaml", "empty.yaml", "has no /**: ros__parameters: rrr: deviation or joint_offset"),
    (None, "missing.yaml", "--real-geometry: cannot read params file"),
    ("missing.yaml", None, "cannot read params file"),
])
def test_calibration_demo_refuses_a_device_of_the_other_mechanism(tmp_path, capsys, params, real, says):
    """--real-geometry for the other mechanism than --params-file (or no device at all): one line, exit 2."""
    from sst_bringup.calibration_demo import main as demo

    (tmp_path / "empty.yaml").write_text("/**:\n  ros__parameters:\n    norm_tolerance: 0.001\n")

    def where(name: str) -> Path:
        return CONFIG / name if (CONFIG / name).is_file() else tmp_path / name

    argv = (["--params-file", str(where(params))] if params else []) + (["--real-geometry", str(where(real))]
                                                                        if real else [])
    with pytest.raises(SystemExit) as exc:
        demo(argv + ["--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and says in err, err
    assert err.startswith("sst_calibration_demo: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # refused before anything ran
