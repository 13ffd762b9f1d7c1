"""Checks of an ament_python package's source and installed layout (used by each package's packaging test).

Pure Python (no rclpy): parses package.xml with catkin_pkg and, when an ament
prefix is active (``AMENT_PREFIX_PATH``, e.g. under ``colcon test``), checks
that the installed package has its index marker, share directory and every
console script under ``lib/<package>/``.
"""

from __future__ import annotations

import configparser
import os
import re
from pathlib import Path


def console_scripts(package_dir: Path) -> list[str]:
    """Names of the console scripts declared in ``package_dir/setup.py``."""
    text = (package_dir / "setup.py").read_text()
    block = re.search(r'"console_scripts":\s*\[(.*?)\]', text, re.S)
    if not block:
        return []
    return re.findall(r'"\s*([\w.-]+)\s*=', block.group(1))


def check_source_layout(package_dir: Path) -> list[str]:
    """Problems with the package's source layout (empty list when it is valid)."""
    from catkin_pkg.package import parse_package

    problems = []
    name = package_dir.name
    pkg = parse_package(str(package_dir / "package.xml"))
    if pkg.package_format != 3:
        problems.append(f"package.xml format is {pkg.package_format}, expected 3")
    if pkg.name != name:
        problems.append(f"package.xml name {pkg.name!r} != directory {name!r}")
    if pkg.get_build_type() != "ament_python":
        problems.append(f"build_type {pkg.get_build_type()!r} != 'ament_python'")
    if not (package_dir / "resource" / name).is_file():
        problems.append(f"resource marker resource/{name} is missing")
    if not (package_dir / name / "__init__.py").is_file():
        problems.append(f"python package {name}/__init__.py is missing")
    setup_py = (package_dir / "setup.py").read_text()
    version = re.search(r'version="([^"]+)"', setup_py)
    if not version or version.group(1) != pkg.version:
        problems.append("setup.py version differs from package.xml")
    cfg = configparser.ConfigParser()
    cfg.read(package_dir / "setup.cfg")
    for section, key in (("develop", "script_dir"), ("install", "install_scripts")):
        if cfg.get(section, key, fallback=None) != f"$base/lib/{name}":
            problems.append(f"setup.cfg [{section}] {key} must be $base/lib/{name}")
    return problems


def installed_prefix(name: str) -> Path | None:
    """The ament prefix in ``AMENT_PREFIX_PATH`` that holds package ``name``, if any."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / name).exists():
            return Path(prefix)
    return None


def check_installed_layout(package_dir: Path, prefix: Path) -> list[str]:
    """Problems with the package as installed under ament prefix ``prefix``."""
    name = package_dir.name
    problems = []
    if not (prefix / "share" / name / "package.xml").is_file():
        problems.append(f"share/{name}/package.xml is not installed")
    for exe in console_scripts(package_dir):
        path = prefix / "lib" / name / exe
        if not (path.is_file() and os.access(path, os.X_OK)):
            problems.append(f"executable lib/{name}/{exe} is not installed")
    return problems
