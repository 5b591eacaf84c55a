# Run config for a gyro-integrated heading that drifts with time (Mu et al. 2022's
# IMU; datasets/sim/configs/drifting-imu.yaml simulates one): every backend
# that can model the gyro's bias does, with the gyro's bias spec (1 sigma,
# deg/h). For `run`, `constraints` and `compare`:
#   auvslam compare --dataset DIR --out OUT --config tools/configs/gyro-heading.yaml \
#       --backends dr,ekf,ekf-delayed,posegraph --runs 3
# With a compass-like heading (an AHRS with magnetometer, or a FOG
# reference) keep the defaults: docs/BENCHMARKS.md, "`ekf` on a gyro-integrated heading".
loop_closure:
  # The DR prior of the constraint search: the chained heading with the
  # bias, so revisits whose heading has drifted by degrees pass its gates.
  heading: increments
  gyro_bias_std_degph: 100
backends:
  ekf: {heading: increments, gyro_bias_std_degph: 100}
  ekf-delayed: {heading: increments, gyro_bias_std_degph: 100}
  # No heading factors: they would hold the graph to the drifting heading.
  posegraph: {use_heading: false}
