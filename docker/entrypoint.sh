#!/usr/bin/env bash
# Source ROS 2 Jazzy, the SST venv and workspace, then run the given command.
set -e
source /opt/ros/jazzy/setup.bash
source /opt/sst-venv/bin/activate
source /opt/sst/ros2_ws/install/setup.bash
exec "$@"
