"""Static checks of the launch file (launch is not installable in the pip environment).

The launch file is parsed with ``ast``: every (package, executable) pair it starts must be a
console script declared by that package, every launch argument it reads must be declared,
and every file it names under the package share directory must be installed there.
"""

import ast
from pathlib import Path

import pytest
from sst_msgs_py.testing.ament_layout import console_scripts

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "sst_bringup" / "launch" / "sst.launch.py"
PACKAGES = ("sst_msgs_py", "sst_kinematics", "sst_stiffness", "sst_bringup")


def _calls(tree: ast.AST, func_name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == func_name]


def _kw(call: ast.Call, name: str):
    for kw in call.keywords:
        if kw.arg == name:
            return kw.value
    return None


@pytest.fixture(scope="module")
def tree() -> ast.AST:
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def test_every_node_is_an_entry_point(tree):
    nodes = _calls(tree, "Node")
    assert len(nodes) >= 7
    declared = {pkg: set(console_scripts(ROOT / pkg)) for pkg in PACKAGES}
    started = set()
    for call in nodes:
        pkg = ast.literal_eval(_kw(call, "package"))
        exe = ast.literal_eval(_kw(call, "executable"))
        assert pkg in declared, f"unknown package {pkg}"
        assert exe in declared[pkg], f"{pkg} declares no executable {exe}"
        name = _kw(call, "name")
        assert name is not None and ast.literal_eval(name) == exe, "node name must equal its executable"
        started.add((pkg, exe))
    for exe in ("ik_node", "fk_node", "motor_driver_node", "viz_node"):
        assert ("sst_kinematics", exe) in started
    for exe in ("stiffness_node", "compensator_node"):
        assert ("sst_stiffness", exe) in started
    assert ("sst_msgs_py", "sst_record") in started


def test_launch_arguments_declared_and_used(tree):
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")}
    used = {ast.literal_eval(c.args[0]) for c in _calls(tree, "LaunchConfiguration")}
    assert {"namespace", "mechanism", "params_file", "compensate", "record"} <= declared
    assert used <= declared, f"undeclared launch arguments: {used - declared}"
    assert declared <= used, f"declared but unused: {declared - used}"


def test_named_share_files_are_installed(tree):
    joins = _calls(tree, "PathJoinSubstitution")
    assert joins, "the default params file must be found in the package share directory"
    setup_py = (ROOT / "sst_bringup" / "setup.py").read_text()
    for call in joins:
        parts = call.args[0].elts
        share = parts[0]
        assert _calls(share, "FindPackageShare")
        pkg = ast.literal_eval(_calls(share, "FindPackageShare")[0].args[0])
        rel = Path(*(ast.literal_eval(p) for p in parts[1:]))
        assert (ROOT / pkg / rel).is_file(), f"{pkg}/{rel} does not exist"
        assert f'glob("{rel.parent}/*")' in setup_py, f"{rel.parent}/ is not installed to share/{pkg}"


def test_launch_file_is_installed():
    setup_py = (ROOT / "sst_bringup" / "setup.py").read_text()
    assert 'glob("launch/*")' in setup_py
