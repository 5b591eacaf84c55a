# An 11-hour bathy-survey at the scale of the Haakon Mosby survey of Barkby
# et al. 2012 §4.3 (there: 10.3 h, 50 m trackline spacing): 20 tracklines of
# 2.8 km, 50 m apart, plus 2 cross lines (59 km of track at 1.5 m/s), 128
# beams over 120 deg at 1 Hz. Used by the simulator and RBPF
# benchmarks (docs/BENCHMARKS.md). Every other key keeps its default
# (datasets/sim/configs/bathy-survey.yaml).
mission:
  lines: 20
  line_length_m: 2800
  line_spacing_m: 50
  cross_lines: 2
sensors:
  multibeam:
    rate_hz: 1
