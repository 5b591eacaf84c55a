# Iceberg overlay: a berg drifting at about 0.2 m/s without rotating (the
# drift of NTNU SAMCoT 2016's model, slide "Propagate", with the yaw rate
# held at 0), mapped over two passes with USBL fixes from a ship. Use:
#   auvslam simulate --scenario iceberg --config datasets/sim/configs/iceberg-drift.yaml --out DIR
# Keys and meanings: datasets/sim/simulator.h (IcebergOptions).
ice_initial_velocity: [0.18, -0.09, 0]
# Time constant 10^4 s: the drift holds through the mission (it decays
# by about 12 % over its 22 min) instead of the default's 1800 s.
ice_time_constant_s: [10000, 10000, 10000]
ice_noise_std: [2e-04, 2e-04, 0]
mission:
  passes: 2
sensors:
  fixes:
    usbl: true
