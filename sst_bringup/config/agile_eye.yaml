# Parameters of the node suite driving the 3-RRR spherical parallel manipulator instead of
# the SST: the isotropic Agile Eye of Liu, Jin, Gao, "Optimum design of 3-DOF spherical
# parallel manipulators with respect to the conditioning and stiffness indices"
# (alpha1 = alpha2 = 90 deg; beta1 = beta2 = atan(sqrt 2) = 54.7356 deg, so at the home
# pose R = I the three base axes u_i, and the three platform axes v_i, are mutually
# orthogonal and J is a rotation: KCI = 1).
# Load with:  <node> --ros-args --params-file sst_bringup/config/agile_eye.yaml
#        or:  sst_bringup --params-file sst_bringup/config/agile_eye.yaml   (reads mechanism: rrr)
# Joint names stay gamma_1..gamma_3; with mechanism rrr they carry the actuated angles theta_i
# (rad, in (-pi, pi]). The 3-RRR has no strokes: its actuators are continuous joints, so
# design.strokes is not used (the simulated drive takes the shortest way round, see
# docs/ros_interface.md, "Mechanisms"). stiffness_node and compensator_node model the SST
# only and refuse to start with this file.
# Doubles must be written with a decimal point (500.0, not 500).
/**:
  ros__parameters:
    # Target acceptance, one decision for ik_node (refuses) and fk_node (keeps only accepted targets as
    # the tracking reference); stiffness_node and compensator_node read norm_tolerance too.
    norm_tolerance: 0.001       # largest abs(norm - 1) of a target quaternion normalised, not refused
    min_kci: 0.05               # targets with a KCI below it are refused
    # The actuator limits, one definition read by both ik_node (it plans trajectories and step moves under
    # them) and motor_driver_node (its drive enforces them: the simulated servos, the Dynamixel profile, the
    # CANopen profile objects). Per actuator gamma_1..gamma_3.
    limits:
      max_velocity: [3.0, 3.0, 3.0]           # rad/s
      max_acceleration: [60.0, 60.0, 60.0]    # rad/s^2
      max_jerk: [1200.0, 1200.0, 1200.0]      # rad/s^3 (stops, velocity servoing)
    base_frame: sst_base
    mechanism: rrr                # read at start by ik_node, fk_node, viz_node, motor_driver_node
    rrr:
      alpha1: 1.5707963267948966  # rad, proximal link angle(u_i, w_i) = 90 deg
      alpha2: 1.5707963267948966  # rad, distal link angle(w_i, v_i) = 90 deg
      beta1: 0.9553166181245093   # rad, base cone half-angle = atan(sqrt 2)
      beta2: 0.9553166181245093   # rad, platform cone half-angle = atan(sqrt 2)
      mode: "+++"                 # working mode, one sign per leg (quoted: a YAML string)
    design:
      radius: 1.0                 # m, size of the drawing (viz_node)

/**/ik_node:
  ros__parameters:
    publish_forward_commands: false
    interpolate: false
    max_angular_velocity: 1.0   # rad/s
    rate_hz: 100.0              # Hz, interpolation stream
    republish_on_match: true

/**/motor_driver_node:
  ros__parameters:
    # the drive backend: sim (the default: the simulated servos below), or a real bus (dynamixel, canopen),
    # whose own section (dynamixel: / canopen:) goes here beside servo: (docs/hardware.md). Left unset here
    # so that -p drive:=... on the command line picks it (a value in this node section would win over -p)
    # drive: sim
    # torque_on_deactivate: hold  # hold: torque on at the stopped pose; release: limp (a loaded wrist sags)
    rate_hz: 500.0              # Hz, joint_states
    command_timeout: 0.0        # s, 0 = off
    start_at_home: true         # theta at R = I (3 pi / 4 on every leg for the Agile Eye)
    servo:
      natural_frequency: 60.0   # rad/s
      damping: 1.0
      inertia: 0.01             # kg m^2
      max_effort: 5.0           # N m
      encoder_resolution: 5.992112452678286e-06   # rad per count (20-bit)
      noise_std: 0.0            # rad
      seed: 0
    fault:
      stall: [false, false, false]
      encoder_dropout: [false, false, false]

/**/fk_node:
  ros__parameters:
    stale_timeout: 0.5          # s
    fk_tolerance: 1.0e-12       # constraint residual abs(w_i . v_i - cos alpha2)
    max_iterations: 20

/**/viz_node:
  ros__parameters:
    rate_hz: 30.0
    line_width: 0.01
    star_scale: 1.05            # radius of the platform axis arrow relative to the sphere

# Read by sst_bringup itself: deflection compensation is SST-only.
sst_bringup:
  ros__parameters:
    compensate_deflection: false
