# Navigation-grade preset: a magnetic-compass heading and a DVL, to overlay on
# any scenario (auvslam simulate --scenario NAME --config
# datasets/sim/configs/nav-compass.yaml). Keys and their meanings:
# datasets/sim/simulator.h (DvlOptions, AttitudeOptions, DepthOptions).
# Magnitudes: the magnetic compass is the least accurate heading reference
# of the navigation sensors surveyed by Kinsey, Eustice & Whitcomb 2006; the
# values below are assumed, for a calibrated compass whose residual is a bias
# plus a heading-dependent deviation of about 1 deg.
# Per-mission draws come from the seed: each seed is another vehicle/mission.
# Straight-line drift budget (StraightLineDriftBudget, datasets/sim/simulator.h:
# RSS of the scale-factor std, the yaw-misalignment std and the total heading
# error): 1.73 % of the distance travelled (1 sigma).
sensors:
  dvl:
    # 0.4 %: assumed, DVL long-term accuracies are a few tenths of a per cent
    # of speed (Kinsey et al. 2006); the coarser end for a compass-grade vehicle.
    scale_factor_std: 0.004
    # 0.3 deg per axis: assumed, a mounting calibrated only mechanically.
    misalignment_std_deg: 0.3
    # 3 mm/s slowly varying error: the DVL accuracy of Barkby et al. 2012
    # §4.1 ("+-3 mm/s"); the 300 s correlation time is assumed.
    gm_std_mps: 0.003
    gm_tau_s: 300
    # 0.1 s: assumed, unsynchronised sensor clocks.
    time_offset_s: 0.1
  attitude:
    # Residual compass bias 0.5 deg and deviation coefficients B..E of
    # 0.5 deg each (RMS deviation over headings 0.71 deg, peaks about 1 deg):
    # assumed, after a compass calibration.
    heading_bias_std_deg: 0.5
    deviation_std_deg: 0.5
    # 0.3 deg slowly varying error (magnetic disturbances), 600 s: assumed.
    heading_gm_std_deg: 0.3
    heading_gm_tau_s: 600
    # 0.1 s: assumed, as the DVL's.
    time_offset_s: 0.1
  depth:
    # 0.2 m constant pressure-sensor offset: assumed.
    bias_std_m: 0.2
