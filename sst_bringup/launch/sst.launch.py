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
    foxglove      true: serve the suite to the Foxglove app (foxglove_bridge_node, ws://127.0.0.1:8765;
                  its host and port parameters change that, docs/foxglove.md)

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
    foxglove = LaunchConfiguration("foxglove")
    is_sst = PythonExpression(["'", mechanism, "' == 'sst'"])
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
        DeclareLaunchArgument("foxglove", default_value="false",
                              description="serve a Foxglove WebSocket (ws://127.0.0.1:8765) with frames and a 3D scene"),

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
        Node(package="sst_msgs_py", executable="sst_record", name="sst_record",
             parameters=[params_file, {"bag_dir": bag_dir}], condition=IfCondition(record), **common),
        Node(package="sst_bringup", executable="foxglove_bridge_node", name="foxglove_bridge_node",
             parameters=[params_file, mech], condition=IfCondition(foxglove), **common),
    ])
