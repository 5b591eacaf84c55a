# Navigation-grade preset: a fibre-optic-gyro (FOG) heading and a
# well-calibrated DVL; overlay on any scenario (auvslam simulate --scenario
# NAME --config datasets/sim/configs/nav-fog.yaml). Keys and their meanings:
# datasets/sim/simulator.h (DvlOptions, AttitudeOptions, DepthOptions).
# Magnitudes: the FOG of Barkby et al. 2012 §4.2 (JASON) "delivers ~0.1 deg
# accuracy"; here a 0.05 deg bias plus a 0.05 deg slowly varying error with a
# one-hour correlation time (0.07 deg total, within 0.05-0.1 deg). No magnetic deviation (a gyro heading).
# Per-mission draws come from the seed: each seed is another vehicle/mission.
# Straight-line drift budget (StraightLineDriftBudget, datasets/sim/simulator.h:
# RSS of the scale-factor std, the yaw-misalignment std and the total heading
# error): 0.29 % of the distance travelled (1 sigma).
sensors:
  dvl:
    # 0.2 %: assumed, the better end of DVL long-term accuracies, a few tenths
    # of a per cent of speed (Kinsey et al. 2006).
    scale_factor_std: 0.002
    # 0.1 deg per axis: assumed, a mounting calibrated against the FOG.
    misalignment_std_deg: 0.1
    # 3 mm/s slowly varying error: Barkby et al. 2012 §4.1; 300 s assumed.
    gm_std_mps: 0.003
    gm_tau_s: 300
    # 0.01 s: assumed, clocks synchronised by the navigation computer.
    time_offset_s: 0.01
  attitude:
    # Barkby et al. 2012 §4.2: ~0.1 deg; split (assumed) into a 0.05 deg
    # alignment bias and a 0.05 deg slowly varying error (tau 1 hour).
    heading_bias_std_deg: 0.05
    heading_gm_std_deg: 0.05
    heading_gm_tau_s: 3600
    # 0.01 s: assumed.
    time_offset_s: 0.01
  depth:
    # 0.05 m constant pressure-sensor offset: assumed.
    bias_std_m: 0.05
