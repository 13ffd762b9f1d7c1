"""Scripted calibration runs: the committed calibration bag's scenario and the closed-loop check.

:func:`calibration_scenario`: the simulated *built* device (``config/as_built_example.yaml`` as the
tool sensor's true geometry, an IMU mounted at an arbitrary rotation, 0.02 deg noise) driven by the
nominal nodes through D-optimal poses (:func:`sst_kinematics.calibration.pose_selection.select_poses`),
each held :data:`SETTLE` s after its move so the drive settles, recording ``joint_states`` and ``tool_imu``.
:func:`rrr_calibration_scenario`: the same for the 3-RRR (``config/agile_eye.yaml`` nodes,
``config/as_built_rrr_example.yaml`` the true device), through the same pose schedule and sensor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sst_kinematics.drive.limits import DEFAULT_MAX_VELOCITY

CALIBRATION_POSES = 30
"""Poses of the committed calibration run."""
SETTLE = 0.6
"""s each pose is held after the move's nominal duration (|d gamma|_max / MAX_VELOCITY)."""
MAX_VELOCITY = DEFAULT_MAX_VELOCITY
"""The drive's velocity limit (the ``limits.max_velocity`` default), rad/s."""
SENSOR_RATE_HZ = 25.0
"""tool_imu rate of the committed run, Hz."""
MOUNT_ROTATION = (0.3, -1.2, 0.5)
"""Rotation vector (rad) of the simulated IMU's mounting on the platform (sideways, tilted)."""
WORLD_ROTATION = (0.0, 0.0, 0.7)
"""Rotation vector (rad) of the simulated IMU's reference frame (its 'north') relative to the base."""
AS_BUILT = Path(__file__).resolve().parents[1] / "config" / "as_built_example.yaml"
"""The example built device (source tree; installed as share/sst_bringup/config/as_built_example.yaml)."""
RRR_CALIBRATION_POSES = 30
"""Poses of the committed 3-RRR calibration run (21 identified parameters)."""


def as_built_file(name: str = "as_built_example.yaml") -> Path:
    """``config/<name>`` of the ament install, else the source tree's."""
    from .bringup import default_params_file

    path = default_params_file().parent / name
    return path if path.is_file() else AS_BUILT.parent / name


def sensor_overrides(real_geometry: str | Path | None = None, *, noise_std: float | None = None, seed: int = 7,
                     rate_hz: float = SENSOR_RATE_HZ, mechanism: str = "sst") -> dict:
    """tool_sensor_node parameters of the simulated built device (true geometry, mounting, noise)."""
    from .bringup import real_geometry_overrides

    out = real_geometry_overrides(real_geometry or as_built_file(), mechanism)
    out.update({"mount_rotation": list(MOUNT_ROTATION), "world_rotation": list(WORLD_ROTATION), "seed": seed,
                "rate_hz": rate_hz})
    if noise_std is not None:
        out["noise_std"] = float(noise_std)
    return out


def pose_schedule(n: int = CALIBRATION_POSES, seed: int = 0, start: float = 0.1, settle: float = SETTLE,
                  nominal: object = None) -> tuple[list[tuple[float, tuple[float, float, float, float]]], float]:
    """([(t s, quaternion (x, y, z, w))], end s): ``n`` D-optimal poses of the nominal Mechanism (default the
    isotropic SST) in a short-move order from home, each sent when the previous one has been held ``settle`` s
    after its move (a continuous 3-RRR joint moves the short way round)."""
    from sst_kinematics.calibration.pose_selection import select_poses, tour
    from sst_kinematics.so3.quaternions import quaternion_from_matrix
    from sst_kinematics.sst.mechanism import SSTMechanism

    mech = SSTMechanism() if nominal is None else nominal
    poses = select_poses(mech, n, seed=seed)
    here = mech.ik(mech.home()).q
    order = tour(poses.gamma, here)
    out, t = [], start
    for k in order:
        out.append((round(t, 3), tuple(float(x) for x in quaternion_from_matrix(poses.R[k]))))
        d = poses.gamma[k] - here
        d = np.where(np.abs(d) > np.pi, np.remainder(d + np.pi, 2 * np.pi) - np.pi, d)
        t += float(np.max(np.abs(d))) / MAX_VELOCITY + settle
        here = poses.gamma[k]
    return out, round(t, 3)


def calibration_scenario(scenario_cls: type, target_cls: type):
    """The committed ``calibration`` run (module docstring), built of bag_scenarios' Scenario and TargetInput."""
    from sst_msgs_py import topics

    schedule, end = pose_schedule()
    inputs = tuple(target_cls(t, q, f"calibration pose {k + 1}") for k, (t, q) in enumerate(schedule))
    return scenario_cls("calibration", f"calibration run: {len(inputs)} D-optimal poses, each held {SETTLE:g} s after "
                    "its move, on the example built device (config/as_built_example.yaml); tool IMU at 25 Hz, "
                    "0.02 deg noise, mounted at rotation vector (0.3, -1.2, 0.5) rad", inputs, duration=end, seed=44,
                    overrides={"tool_sensor_node": sensor_overrides()}, tool_sensor=True,
                    recorded=(topics.TARGET_ORIENTATION, topics.ACTUATOR_COMMANDS, topics.TARGET_STATUS,
                              topics.JOINT_STATES, topics.MEASURED_ORIENTATION, topics.TOOL_IMU))


def rrr_calibration_scenario(scenario_cls: type, target_cls: type):
    """The committed ``calibration_rrr`` run: the 3-RRR's calibration (module docstring)."""
    from sst_kinematics.params_file import mechanism_from_params, read_params_file

    from sst_msgs_py import topics

    nominal_file = as_built_file("agile_eye.yaml")
    nominal = mechanism_from_params(read_params_file(nominal_file), "rrr")
    schedule, end = pose_schedule(RRR_CALIBRATION_POSES, nominal=nominal)
    inputs = tuple(target_cls(t, q, f"calibration pose {k + 1}") for k, (t, q) in enumerate(schedule))
    return scenario_cls("calibration_rrr", f"3-RRR calibration run: {len(inputs)} D-optimal poses (KCI >= 0.5), each "
                        f"held {SETTLE:g} s after its move, on the example built Agile Eye "
                        "(config/as_built_rrr_example.yaml) under the nominal agile_eye.yaml nodes; tool IMU at 25 Hz, "
                        "0.02 deg noise, mounted at rotation vector (0.3, -1.2, 0.5) rad", inputs, duration=end,
                        seed=45, overrides={"tool_sensor_node": sensor_overrides(
                            as_built_file("as_built_rrr_example.yaml"), mechanism="rrr")},
                        tool_sensor=True, params_file=str(nominal_file),
                        recorded=(topics.TARGET_ORIENTATION, topics.ACTUATOR_COMMANDS, topics.TARGET_STATUS,
                                  topics.JOINT_STATES, topics.MEASURED_ORIENTATION, topics.TOOL_IMU))
