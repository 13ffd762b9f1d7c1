"""Launch the whole SST suite under a full ROS 2 Jazzy install.

    ros2 launch sst_bringup sst.launch.py
    ros2 launch sst_bringup sst.launch.py namespace:=wrist mechanism:=rrr record:=false
    ros2 launch sst_bringup sst.launch.py compensate:=true params_file:=/path/to/params.yaml

Arguments:
    namespace     ROS namespace for every node (default: none)
    mechanism     sst (default) or rrr (e.g. with params_file:=.../config/agile_eye.yaml); passed to
                  every node; the stiffness and compensator nodes are SST-only and left out for rrr
    params_file   parameters for all nodes (default: share/sst_bringup/config/isotropic.yaml)
    compensate    true: run compensator_node and feed ik_node the compensated target
    record        true (default): record every topic of the suite with sst_record
    bag_dir       where sst_record writes (default: runs/<UTC timestamp>)
    tool_sensor   true: run tool_sensor_node, the simulated tool IMU on tool_imu (SST only; its true
                  geometry from the params file's tool_sensor_node real.* parameters, docs/calibration.md)

Plain launch_ros usage only; the pip environment has no launch, so this file is
checked statically by tests/test_launch_static.py.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    namespace = LaunchConfiguration("namespace")
    mechanism = LaunchConfiguration("mechanism")
    params_file = LaunchConfiguration("params_file")
    compensate = LaunchConfiguration("compensate")
    record = LaunchConfiguration("record")
    bag_dir = LaunchConfiguration("bag_dir")
    tool_sensor = LaunchConfiguration("tool_sensor")
    is_sst = PythonExpression(["'", mechanism, "' == 'sst'"])
    sensing = PythonExpression(["'", tool_sensor, "'.lower() == 'true' and '", mechanism, "' == 'sst'"])
    compensating = PythonExpression(["'", compensate, "'.lower() == 'true' and '", mechanism, "' == 'sst'"])

    common = {"namespace": namespace, "output": "screen", "emulate_tty": True}
    mech = {"mechanism": mechanism}

    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="", description="namespace of every node"),
        DeclareLaunchArgument("mechanism", default_value="sst", choices=["sst", "rrr"],
                              description="which manipulator the kinematics nodes model"),
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare("sst_bringup"), "config", "isotropic.yaml"]),
            description="parameters file for all nodes"),
        DeclareLaunchArgument("compensate", default_value="false",
                              description="pre-correct targets for the predicted deflection"),
        DeclareLaunchArgument("record", default_value="true", description="record the run as an MCAP bag"),
        DeclareLaunchArgument("bag_dir", default_value="", description="bag directory (default runs/<UTC time>)"),
        DeclareLaunchArgument("tool_sensor", default_value="false",
                              description="run the simulated tool orientation sensor (tool_imu)"),

        # ik_node reads the raw target, or the compensated one when compensating.
        Node(package="sst_kinematics", executable="ik_node", name="ik_node",
             parameters=[params_file, mech], condition=UnlessCondition(compensating), **common),
        Node(package="sst_kinematics", executable="ik_node", name="ik_node",
             parameters=[params_file, mech], remappings=[("target_orientation", "compensated_target"),
                         # stamped targets go through the compensator too, never around it
                         ("target_orientation_stamped", "compensated_target_stamped")],
             condition=IfCondition(compensating), **common),
        Node(package="sst_kinematics", executable="motor_driver_node", name="motor_driver_node",
             parameters=[params_file, mech], **common),
        Node(package="sst_kinematics", executable="fk_node", name="fk_node",
             parameters=[params_file, mech], **common),
        Node(package="sst_kinematics", executable="viz_node", name="viz_node",
             parameters=[params_file, mech], **common),
        Node(package="sst_stiffness", executable="stiffness_node", name="stiffness_node",
             parameters=[params_file, mech], condition=IfCondition(is_sst), **common),
        Node(package="sst_stiffness", executable="compensator_node", name="compensator_node",
             parameters=[params_file, mech], condition=IfCondition(compensating), **common),
        Node(package="sst_kinematics", executable="tool_sensor_node", name="tool_sensor_node",
             parameters=[params_file], condition=IfCondition(sensing), **common),
        Node(package="sst_msgs_py", executable="sst_record", name="sst_record",
             parameters=[params_file, {"bag_dir": bag_dir}], condition=IfCondition(record), **common),
    ])
