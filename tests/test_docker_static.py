"""Static checks of docker/ (no Docker engine runs on these machines).

Every path the Dockerfile COPYs exists, every executable the compose file runs is a
declared entry point, the image's requirements carry no ros-jazzy wheel, and its pins
agree with the pip environment's constraints.
"""

import re
from pathlib import Path

import yaml
from sst_msgs_py.testing.ament_layout import console_scripts

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"


def _constraints() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements" / "constraints.txt").read_text().splitlines():
        name, _, version = line.partition("==")
        pins[name.strip().lower().replace("_", "-")] = version.strip()
    return pins


def test_copy_sources_exist():
    text = (DOCKER / "Dockerfile").read_text()
    copies = re.findall(r"^COPY\s+(?!--from)(\S+)\s+\S+", text, re.M)
    assert copies
    for src in copies:
        assert (ROOT / src).exists(), f"COPY source {src} does not exist"


def test_base_image_and_stages():
    text = (DOCKER / "Dockerfile").read_text()
    assert re.search(r"^FROM ros:jazzy-ros-base AS base", text, re.M)
    assert re.search(r"^FROM base AS test", text, re.M)
    assert "--system-site-packages" in text


def test_requirements_have_no_ros_wheels_and_match_constraints():
    pins = _constraints()
    lines = [ln.split("#")[0].strip() for ln in (DOCKER / "requirements.txt").read_text().splitlines()]
    reqs = [ln for ln in lines if ln]
    assert reqs
    for req in reqs:
        name, _, version = req.partition("==")
        name = re.sub(r"\[.*\]", "", name).lower()
        assert not name.startswith("ros-"), f"{name}: the image keeps its own ROS"
        assert name not in {"numpy", "scipy", "rclpy"}, f"{name} must come from apt in the image"
        assert version, f"{name} is not pinned"
        assert pins.get(name) == version, f"{name}=={version} differs from constraints ({pins.get(name)})"


def test_compose_commands_are_entry_points():
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    declared = {pkg: set(console_scripts(ROOT / pkg))
                for pkg in ("sst_msgs_py", "sst_kinematics", "sst_stiffness", "sst_bringup")}
    services = compose["services"]
    assert {"ik_node", "motor_driver_node", "fk_node", "demo"} <= set(services)
    for name, svc in services.items():
        cmd = svc["command"]
        assert cmd[:2] == ["ros2", "run"], f"{name}: expected ros2 run"
        pkg, exe = cmd[2], cmd[3]
        assert exe in declared[pkg], f"{name}: {pkg} declares no executable {exe}"
        for i, arg in enumerate(cmd):
            if arg == "--params-file":
                rel = Path(cmd[i + 1]).relative_to("/opt/sst")
                assert (ROOT / rel).is_file(), f"{name}: params file {rel} missing"


def test_entrypoint_sources_workspace():
    text = (DOCKER / "entrypoint.sh").read_text()
    assert "/opt/ros/jazzy/setup.bash" in text and "ros2_ws/install/setup.bash" in text
