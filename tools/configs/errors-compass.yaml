# Run config: dr and fused-dr with the navigation-error states of the
# compass grade (datasets/sim/configs/nav-compass.yaml): the constant heading error
# (the sensor bias and the DVL yaw misalignment together: their RSS), the
# compass-deviation coefficients and the DVL scale factor, each with the
# preset's std. The slowly varying errors are not states.
backends:
  dr: {heading_bias_std_deg: 0.58, compass_deviation_std_deg: 0.5, dvl_scale_std: 0.004}
  fused-dr: {heading_bias_std_deg: 0.58, compass_deviation_std_deg: 0.5, dvl_scale_std: 0.004}
