# SST suite on a full ROS 2 Jazzy install (Ubuntu 24.04, Python 3.12).
#   docker build -f docker/Dockerfile -t sst .          # builds and runs the tests (stage `test`)
#   docker run --rm -it sst ros2 launch sst_bringup sst.launch.py
# The image keeps its own rclpy and message packages (apt) and adds only the
# non-ROS Python dependencies, in a venv that sees the system site-packages.
FROM ros:jazzy-ros-base AS base
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-venv python3-pip python3-numpy python3-scipy python3-matplotlib python3-yaml \
      python3-pytest python3-colcon-common-extensions python3-catkin-pkg \
      ros-jazzy-launch-ros ros-jazzy-diagnostic-msgs ros-jazzy-visualization-msgs \
      libblas3 liblapack3 \
    && rm -rf /var/lib/apt/lists/*
RUN python3 -m venv --system-site-packages /opt/sst-venv
COPY docker/requirements.txt /tmp/sst-requirements.txt
RUN /opt/sst-venv/bin/pip install --no-cache-dir -r /tmp/sst-requirements.txt \
      pytest-timeout==2.4.0 hypothesis==6.173.2
COPY . /opt/sst
# Editable installs put the console scripts on the venv's PATH as well (as in the pip path).
RUN /opt/sst-venv/bin/pip install --no-cache-dir --no-deps --no-build-isolation \
      -e /opt/sst/sst_msgs_py -e /opt/sst/sst_kinematics -e /opt/sst/sst_stiffness -e /opt/sst/sst_bringup
WORKDIR /opt/sst/ros2_ws
# colcon run by the venv's python, so installed executables use the venv.
RUN source /opt/ros/jazzy/setup.bash \
    && /opt/sst-venv/bin/python -m colcon build --symlink-install

FROM base AS test
WORKDIR /opt/sst
RUN source /opt/ros/jazzy/setup.bash && source ros2_ws/install/setup.bash \
    && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=42 \
       /opt/sst-venv/bin/python -m pytest -q -p no:cacheprovider

FROM base AS runtime
COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "sst_bringup", "sst.launch.py"]
