# An example *built* device: the isotropic design (isotropic.yaml) as a workshop might deliver it,
# base vertices off by 0.2-0.8 deg, star angles by up to 0.3 deg, actuator zeros by up to 0.2 deg
# (drawn once with numpy's default_rng(2026), 0.4 deg sigma). It is the simulated device's TRUE
# geometry in the calibration demo and the committed calibration bag:
#   sst_bringup --sim-time --tool-sensor --real-geometry sst_bringup/config/as_built_example.yaml
# The nodes still run the nominal isotropic.yaml; `sst-analyze calibrate` identifies this.
/**:
  ros__parameters:
    design:
      base: [0.9999109575353438, -0.013243044467219332, -0.0016427945675752125, 0.002060546462159366, 0.999950446050747, 0.009739588861413108, 0.00212320127459923, 0.0021758306977706994, 0.9999953788778837]
      alpha: [2.09094522204916, 2.0928179610185036, 2.099422124111922]
      strokes: [0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0, 1.5707963267948966]
      radius: 1.0
      joint_offset: [0.003593320207162885, -0.00044769744772939684, -0.0005967389843529059]
