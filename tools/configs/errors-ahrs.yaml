# Run config: dr, fused-dr, ekf-delayed, posegraph and rbpf-grid with the
# navigation-error states of the ahrs grade
# (datasets/sim/configs/nav-ahrs.yaml): the constant heading error
# (the sensor bias and the DVL yaw misalignment together: their RSS), the
# compass-deviation coefficients and the DVL scale factor, each with the
# preset's std. dr and fused-dr leave the slowly varying heading error out;
# ekf-delayed and posegraph carry it too (heading_gm_*: the preset's std and
# correlation time), ekf-delayed as a Gauss-Markov state read with every
# heading (the loop closures estimate the scale and the heading-dependent
# terms; the bias shifts every heading alike and keeps its prior), posegraph
# as one shared block for the constant errors with their priors and one
# value of the slow error per node (the fixes estimate the bias as well),
# with marginal covariances on graphs of up to 20 000 nodes (for its NEES;
# about 40 s on butts-survey). The same runs without the states:
# errors-none.yaml. rbpf-grid carries them as the shared covariance of
# its Gaussian kernels (fix_update: kernel, the slowly varying error too),
# with the fixes and ranges and tempered bathymetric weights.
backends:
  dr: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003}
  fused-dr: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003}
  ekf-delayed: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
                heading_gm_std_deg: 0.2, heading_gm_tau_s: 600}
  posegraph: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
              heading_gm_std_deg: 0.2, heading_gm_tau_s: 600,
              covariance_max_nodes: 20000}
  rbpf-grid: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
              heading_gm_std_deg: 0.2, heading_gm_tau_s: 600,
              use_fixes: true, fix_update: kernel, likelihood_exponent: 0.02}
