# Iceberg overlay: a stationary berg (the preliminary result of NTNU SAMCoT
# 2016: "Iceberg SLAM is implemented and working for stationary iceberg"),
# mapped over two passes with USBL fixes from a ship. Use:
#   auvslam simulate --scenario iceberg --config datasets/sim/configs/iceberg-stationary.yaml --out DIR
# Keys and meanings: datasets/sim/simulator.h (IcebergOptions).
ice_initial_velocity: [0, 0, 0]
ice_noise_std: [0, 0, 0]
mission:
  passes: 2
sensors:
  fixes:
    usbl: true
