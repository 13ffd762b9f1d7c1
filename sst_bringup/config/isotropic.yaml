# Parameters of the SST node suite for the paper's isotropic design
# (Enferadi & Akbarzadeh, "Accuracy and stiffness analysis of a 3-RRP spherical
# parallel manipulator": v1, v2, v3 = x, y, z; alpha_i = 120 deg; unit sphere).
# Load with:  <node> --ros-args --params-file sst_bringup/config/isotropic.yaml
# Doubles must be written with a decimal point (500.0, not 500): parameters are
# statically typed and an integer is refused for a double.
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
    design:
      # v1, v2, v3 one after the other (the 3x3 base matrix, column-major), unit vectors
      base: [1.0, 0.0, 0.0,  0.0, 1.0, 0.0,  0.0, 0.0, 1.0]
      # star angles alpha_1..alpha_3 in rad (2 pi / 3 each; they must sum to 2 pi)
      alpha: [2.0943951023931953, 2.0943951023931953, 2.0943951023931953]
      # actuator strokes lo_1, hi_1, lo_2, hi_2, lo_3, hi_3 in rad (the base arcs, [0, pi/2])
      strokes: [0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0, 1.5707963267948966]
      # sphere radius in m
      radius: 1.0
    # Material and sections of the compliance model (stiffness_node, compensator_node), section 7.1
    # of the paper: steel, solid circular members d = 0.02 m, motor stiffness 2e6 N m/rad.
    material:
      youngs_modulus: 207.0e9     # Pa
      poisson_ratio: 0.27
      branch_diameter: 0.02       # m, moving-star branches
      link_diameter: 0.02         # m, motor links
      motor_stiffness: [2.0e6, 2.0e6, 2.0e6]   # N m/rad, motors 1..3
      link_length: 0.0            # m, 0 = the sphere radius
    # The tool wrench (stiffness_node and compensator_node read it the same way)
    tool_frame: sst_tool
    wrench:
      tool_point: [0.0, 0.0, 0.0]   # m, tool frame: where the force acts (its moment about O is added)
      max_force: 10000.0            # N, larger wrenches are rejected
      max_torque: 10000.0           # N m
      timeout: 0.0                  # s, older wrenches are stale (0 = hold the last one)

/**/ik_node:
  ros__parameters:
    publish_forward_commands: false
    interpolate: false
    max_angular_velocity: 1.0   # rad/s
    rate_hz: 100.0              # Hz, interpolation stream
    republish_on_match: true    # re-send the set-point to a (re)connecting drive

/**/motor_driver_node:
  ros__parameters:
    # the drive backend: sim (the default: the simulated servos below), or a real bus (dynamixel, canopen),
    # whose own section (dynamixel: / canopen:) goes here beside servo: (docs/hardware.md). Left unset here
    # so that -p drive:=... on the command line picks it (a value in this node section would win over -p)
    # drive: sim
    # torque_on_deactivate: hold  # hold: torque on at the stopped pose; release: limp (a loaded wrist sags)
    rate_hz: 500.0              # Hz, joint_states
    command_timeout: 0.0        # s, 0 = off
    start_at_home: true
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
    fk_tolerance: 1.0e-12       # rad
    max_iterations: 20

/**/viz_node:
  ros__parameters:
    rate_hz: 30.0
    line_width: 0.01
    star_scale: 1.05

/**/stiffness_node:
  ros__parameters:
    publish_on_orientation: true   # also publish on each measured orientation once a wrench is held
    orientation_rate_hz: 0.0       # Hz, cap on those (0 = every orientation)

/**/compensator_node:
  ros__parameters:
    enabled: true
    update_threshold: 1.0e-6       # rad

# Read by sst_bringup itself (not a node): start compensator_node and feed ik_node the
# compensated target (sst_bringup --compensate / --no-compensate override it).
sst_bringup:
  ros__parameters:
    compensate_deflection: false
