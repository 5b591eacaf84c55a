# Run config: dr, fused-dr, ekf-delayed, posegraph and rbpf-grid with the
# navigation-error states of the ahrs grade
# (datasets/sim/configs/nav-ahrs.yaml): the constant heading error
# (the sensor bias and the DVL yaw misalignment together: their RSS), the
# compass-deviation coefficients and the DVL scale factor, each with the
# preset's std, and the DVL's slowly varying velocity error (dvl_gm_*: the
# preset's 3 mm/s per axis, 300 s). dr and fused-dr leave the slowly varying
# heading error out. fused-dr carries each LBL beacon's survey error and
# slowly varying range error as well (beacon_*: 2 m per axis; 1 m, 900 s:
# assumed for an acoustic net surveyed from the surface, the values of
# tag-survey's simulated net; they act only where the dataset has LBL), and
# so do ekf-delayed (as fused-dr's, states in front of its keyframes, and
# the DVL velocity error a Gauss-Markov state) and posegraph (one survey
# error per beacon, one range error per range; and the DVL velocity error
# as one value per node);
# ekf-delayed and posegraph carry the slowly varying heading error too
# (heading_gm_*: the preset's std and
# correlation time), ekf-delayed as a Gauss-Markov state read with every
# heading (its fixes and ranges estimate the errors, the loop closures the
# scale and the heading-dependent terms), posegraph
# as one shared block for the constant errors with their priors and one
# value of the slow error per node (the fixes estimate the bias as well),
# with marginal covariances on graphs of up to 20 000 nodes (for its NEES;
# about 40 s on butts-survey). The same runs without the states:
# errors-none.yaml. rbpf-grid carries them as the shared covariance of
# its Gaussian kernels (fix_update: kernel, the slowly varying errors, the
# DVL velocity error and the beacons' errors too),
# with the fixes and ranges and tempered bathymetric weights. posegraph
# gates its fixes as fused-dr does (fix_gate_prob 0.999 on the residuals
# at the solution: the USBL outliers, 2 % of the fixes off by a further
# 5 m per axis with the nominal covariance, on butts-survey).
# The loop closures' floors (loop_closure: icp_min_std_m,
# icp_min_yaw_std_deg): about the errors of butts-survey's ICP constraints
# against the truth with this grade (0.55-0.76 m per axis and 0.9-1.4 deg
# RMS over its 10 realisations), where ICP's own covariance claims about
# 11x less in sigma (docs/BENCHMARKS.md, "Multibeam ICP on butts-survey").
loop_closure: {icp_min_std_m: 0.5, icp_min_yaw_std_deg: 0.8}
backends:
  dr: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003, dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300}
  fused-dr: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
            dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300,
            beacon_position_std_m: 2, beacon_range_gm_std_m: 1, beacon_range_gm_tau_s: 900}
  ekf-delayed: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
                heading_gm_std_deg: 0.2, heading_gm_tau_s: 600,
                dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300,
                beacon_position_std_m: 2, beacon_range_gm_std_m: 1, beacon_range_gm_tau_s: 900}
  posegraph: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
              heading_gm_std_deg: 0.2, heading_gm_tau_s: 600,
              dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300,
              beacon_position_std_m: 2, beacon_range_gm_std_m: 1, beacon_range_gm_tau_s: 900,
              covariance_max_nodes: 20000,
              fix_gate_prob: 0.999}
  rbpf-grid: {heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003,
              heading_gm_std_deg: 0.2, heading_gm_tau_s: 600,
              dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300,
              beacon_position_std_m: 2, beacon_range_gm_std_m: 1, beacon_range_gm_tau_s: 900,
              use_fixes: true, fix_update: kernel, likelihood_exponent: 0.02}
