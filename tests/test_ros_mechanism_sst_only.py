"""stiffness_node and compensator_node model the SST only: started for the 3-RRR they refuse clearly."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from sst_kinematics.ros_params import UnsupportedMechanismError
from sst_msgs_py.testing.ros import RosHarness, unique_name
from sst_stiffness.nodes.compensator_node import CompensatorNode
from sst_stiffness.nodes.stiffness_node import StiffnessNode

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
AGILE_EYE = ROOT / "sst_bringup" / "config" / "agile_eye.yaml"


@pytest.mark.parametrize("exe,args", [
    ("stiffness_node", ("-p", "mechanism:=rrr")),
    ("stiffness_node", ("--params-file", str(AGILE_EYE))),
    ("compensator_node", ("--params-file", str(AGILE_EYE))),
], ids=["stiffness-param", "stiffness-agile-eye", "compensator-agile-eye"])
def test_sst_only_node_refuses_rrr_with_status_2(exe, args):
    res = subprocess.run([str(BIN / exe), "--ros-args", *args], capture_output=True, text=True, timeout=20,
                         env=os.environ.copy())
    assert res.returncode == 2, res.stderr
    assert f"{exe} supports only mechanism 'sst'" in res.stderr and "'rrr'" in res.stderr, res.stderr
    assert "[ERROR]" in res.stderr  # logged, not only printed
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("cls", [StiffnessNode, CompensatorNode])
def test_sst_only_node_classes_refuse_rrr_and_accept_sst(cls):
    with RosHarness() as h:
        with pytest.raises(UnsupportedMechanismError, match="supports only mechanism 'sst'"):
            cls(unique_name("sst_only"), context=h.context, parameter_overrides=[Parameter("mechanism", value="rrr")])
        node = h.add(cls(unique_name("sst_only"), context=h.context,
                         parameter_overrides=[Parameter("mechanism", value="sst")]))
        assert node.get_parameter("mechanism").value == "sst"
