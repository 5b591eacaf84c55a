#!/bin/bash
# rbpf-grid benchmarks (docs/BENCHMARKS.md): time and memory against the
# particle count N on a 1-hour survey (6 lines of 900 m, multibeam 128 beams
# at 1 Hz), and the 11-hour survey (datasets/sim/configs/
# bathy-survey-11h.yaml) with N = 640. Usage: rbpf_benchmarks.sh [WORKDIR]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
A="$ROOT/build/auvslam"
W=${1:-out/bench/rbpf}
mkdir -p "$W"
cat > "$W/survey-1h.yaml" <<CFG
mission: {lines: 6, line_length_m: 900, line_spacing_m: 50, cross_lines: 1}
sensors: {multibeam: {rate_hz: 1}}
CFG
[ -d "$W/survey-1h" ] || "$A" simulate --scenario bathy-survey --config "$W/survey-1h.yaml" --seed 1 --out "$W/survey-1h" 2>/dev/null
[ -d "$W/survey-11h" ] || "$A" simulate --scenario bathy-survey --config "$ROOT/datasets/sim/configs/bathy-survey-11h.yaml" --seed 1 --out "$W/survey-11h" 2>/dev/null
# 2 m cells: at 1 Hz the pings are 1.5 m apart and the outer beams 2 m.
cat > "$W/base.yaml" <<CFG
backends:
  rbpf-grid: {cell_m: 2}
CFG
cat > "$W/particles.yaml" <<PLAN
dataset: survey-1h
backends: [rbpf-grid, dr]
seeds: [1]
config: base.yaml
parameters:
  backends.rbpf-grid.particles: [10, 20, 40, 80, 160, 320, 640]
PLAN
"$A" sweep --plan "$W/particles.yaml" --out "$W/particles" --jobs 1
grep -E '^p[0-9]+,[0-9]+,rbpf-grid,(runtime_s|peak_rss_mb|ate_rmse_m|registration_error_m),' "$W/particles/summary.csv"
# rbpf-traj against N on the same survey (its defaults).
cat > "$W/particles-traj.yaml" <<PLAN
dataset: survey-1h
backends: [rbpf-traj]
seeds: [1]
parameters:
  backends.rbpf-traj.particles: [10, 20, 40, 80, 160, 320, 640]
PLAN
"$A" sweep --plan "$W/particles-traj.yaml" --out "$W/particles-traj" --jobs 1
grep -E '^p[0-9]+,[0-9]+,rbpf-traj,(runtime_s|peak_rss_mb|ate_rmse_m|registration_error_m),' "$W/particles-traj/summary.csv"
printf "backends:\n  rbpf-grid: {particles: 640, cell_m: 2}\n" > "$W/n640.yaml"
/usr/bin/time -v "$A" run --dataset "$W/survey-11h" --backend rbpf-grid --threads 2 --config "$W/n640.yaml" \
  --out "$W/run-11h" > "$W/run-11h.json" 2> "$W/run-11h.time"
"$A" run --dataset "$W/survey-11h" --backend dr --out "$W/run-11h-dr" > /dev/null 2>&1
grep -E '"(ate_rmse_m|registration_error_m|runtime_s|peak_rss_mb|map_peak_mb|resamplings)"' "$W/run-11h.json"
grep -E 'Elapsed|Maximum resident' "$W/run-11h.time"
grep -E '"(ate_rmse_m|registration_error_m)"' "$W/run-11h-dr/metrics.json"
# Time and memory against mission length (Barkby et al. 2012 Fig. 9a), N = 640: the
# 11-hour survey's pattern with 5 and 10 of its 20 tracklines.
for L in 5 10; do
  printf "mission: {lines: $L, line_length_m: 2800, line_spacing_m: 50, cross_lines: 2}\nsensors: {multibeam: {rate_hz: 1}}\n" \
    > "$W/survey-L$L.yaml"
  [ -d "$W/survey-L$L" ] || "$A" simulate --scenario bathy-survey --config "$W/survey-L$L.yaml" --seed 1 --out "$W/survey-L$L" 2>/dev/null
  "$A" run --dataset "$W/survey-L$L" --backend rbpf-grid --threads 2 --config "$W/n640.yaml" --out "$W/run-L$L" > /dev/null 2>&1
  echo "lines $L: $(grep -E '"(pings|runtime_s|peak_rss_run_mb|map_peak_mb|ate_rmse_m)"' "$W/run-L$L/metrics.json" | tr -d '\n ')"
done
# rbpf-traj (trajectory maps + GP regression, Barkby et al. 2012) on the same 11-hour
# survey, N = 640, beside rbpf-grid (memory against time, Fig. 9b).
printf "backends:\n  rbpf-traj: {particles: 640}\n" > "$W/traj640.yaml"
/usr/bin/time -v "$A" run --dataset "$W/survey-11h" --backend rbpf-traj --threads 2 --config "$W/traj640.yaml" \
  --out "$W/run-traj-11h" > "$W/run-traj-11h.json" 2> "$W/run-traj-11h.time"
grep -E '"(ate_rmse_m|registration_error_m|runtime_s|peak_rss_mb|peak_rss_run_mb|map_peak_mb|history_mb|resamplings|gp_fits|gp_fit_cache_hits)"' \
  "$W/run-traj-11h.json"
grep -E 'Elapsed|Maximum resident' "$W/run-traj-11h.time"
# Runtime and memory against mission length and against N, rbpf-grid and
# rbpf-traj (docs/img/rbpf_grid_scaling.svg).
python3 "$ROOT/tools/bench/plot_rbpf_scaling.py" "$W" "$ROOT/docs/img/rbpf_grid_scaling.svg"
