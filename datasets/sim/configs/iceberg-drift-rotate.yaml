# Iceberg overlay: a berg drifting at about 0.2 m/s and turning at about
# 4 deg/h (2e-5 rad/s; "test on drifting and rotating iceberg", the
# future work of NTNU SAMCoT 2016), mapped over two passes with USBL fixes
# from a ship. Use:
#   auvslam simulate --scenario iceberg --config datasets/sim/configs/iceberg-drift-rotate.yaml --out DIR
# Keys and meanings: datasets/sim/simulator.h (IcebergOptions).
ice_initial_velocity: [0.18, -0.09, 2e-05]
# Time constant 10^4 s: the drift holds through the mission (it decays
# by about 12 % over its 22 min) instead of the default's 1800 s.
ice_time_constant_s: [10000, 10000, 10000]
ice_noise_std: [2e-04, 2e-04, 1e-08]
mission:
  passes: 2
sensors:
  fixes:
    usbl: true
