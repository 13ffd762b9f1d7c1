# One container per node on one network: a real multi-host DDS layout.
#   docker compose -f docker/compose.yaml up --build
# Discovery is opened to the subnet here (the pip-environment default is LOCALHOST).
x-sst: &sst
  build:
    context: ..
    dockerfile: docker/Dockerfile
    target: runtime
  image: sst:latest
  networks: [sst]
  environment:
    ROS_DOMAIN_ID: "7"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
  volumes:
    - ../runs:/opt/sst/runs

services:
  ik_node:
    <<: *sst
    command: [ros2, run, sst_kinematics, ik_node, --ros-args, --params-file, /opt/sst/sst_bringup/config/isotropic.yaml]
  motor_driver_node:
    <<: *sst
    # a lifecycle node; with no lifecycle manager in this compose file, autostart configures and activates it
    command: [ros2, run, sst_kinematics, motor_driver_node, --ros-args, --params-file, /opt/sst/sst_bringup/config/isotropic.yaml, -p, autostart:=true]
  fk_node:
    <<: *sst
    command: [ros2, run, sst_kinematics, fk_node, --ros-args, --params-file, /opt/sst/sst_bringup/config/isotropic.yaml]
  stiffness_node:
    <<: *sst
    command: [ros2, run, sst_stiffness, stiffness_node, --ros-args, --params-file, /opt/sst/sst_bringup/config/isotropic.yaml]
  recorder:
    <<: *sst
    working_dir: /opt/sst
    command: [ros2, run, sst_msgs_py, sst_record, --ros-args, --params-file, /opt/sst/sst_bringup/config/isotropic.yaml]
  demo:
    <<: *sst
    depends_on: [ik_node, motor_driver_node, fk_node, stiffness_node, recorder]
    command: [ros2, run, sst_bringup, sst_demo, --external]

networks:
  sst: {}
