# Navigation-grade preset: an AHRS heading (gyro-stabilised, magnetically
# aided) and a DVL, between nav-compass.yaml and nav-fog.yaml; overlay on any
# scenario (auvslam simulate --scenario NAME --config
# datasets/sim/configs/nav-ahrs.yaml). Keys and their meanings:
# datasets/sim/simulator.h (DvlOptions, AttitudeOptions, DepthOptions).
# Magnitudes: all assumed, between those of the magnetic-compass grade
# (nav-compass.yaml) and the FOG grade (nav-fog.yaml), whose sources those
# files cite.
# Per-mission draws come from the seed: each seed is another vehicle/mission.
# Straight-line drift budget (StraightLineDriftBudget, datasets/sim/simulator.h:
# RSS of the scale-factor std, the yaw-misalignment std and the total heading
# error): 0.86 % of the distance travelled (1 sigma).
sensors:
  dvl:
    # 0.3 %: assumed, between the compass and FOG grades' 0.4 and 0.2 %.
    scale_factor_std: 0.003
    # 0.2 deg per axis: assumed, a mounting calibrated on a test range.
    misalignment_std_deg: 0.2
    # 3 mm/s slowly varying error: Barkby et al. 2012 §4.1; 300 s assumed.
    gm_std_mps: 0.003
    gm_tau_s: 300
    # 0.05 s: assumed.
    time_offset_s: 0.05
  attitude:
    # Residual bias 0.3 deg, deviation coefficients B..E of 0.15 deg (the
    # magnetic aiding's residual, RMS 0.21 deg over headings), slowly varying
    # 0.2 deg over 600 s: assumed.
    heading_bias_std_deg: 0.3
    deviation_std_deg: 0.15
    heading_gm_std_deg: 0.2
    heading_gm_tau_s: 600
    # 0.05 s: assumed.
    time_offset_s: 0.05
  depth:
    # 0.1 m constant pressure-sensor offset: assumed.
    bias_std_m: 0.1
