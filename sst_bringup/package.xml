<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sst_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the SST suite: the sst-analyze report CLI, the in-process bringup, the closed-loop demo, launch and params files.</description>
  <maintainer email="maintainers@sst-robotics.org">SST maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sst_msgs_py</exec_depend>
  <exec_depend>sst_kinematics</exec_depend>
  <exec_depend>sst_stiffness</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
