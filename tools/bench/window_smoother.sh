#!/usr/bin/env bash
# The `posegraph` backend's window mode against the batch smoother and the
# full incremental reference (docs/BENCHMARKS.md "Pose-graph smoother",
# "Window mode"):
#  1. Plaza1 (imported as in "How the figures are made"): batch; window_s 60
#     with the old nodes held (window_marginalize: false) and marginalised
#     (the default), each with the causal and the smoothed report; and the
#     full incremental reference (window_s 1e9: the whole graph so far
#     re-solved at every window solve, the causal estimate iSAM2 computes).
#     ATE and the median wall time (runtime_s) of REPS runs each.
#  2. The 11-hour survey with USBL and LBL (bathy-survey-11h.yaml, multibeam
#     thinned to 0.01 Hz), seed 1: window_s 60 held and marginalised, REPS
#     runs each; window_solves.csv plotted over mission time (SVG_OUT).
# Usage: bash tools/bench/window_smoother.sh PLAZA_DIR WORKDIR [REPS] [SVG_OUT]
#   (REPS default 3; SVG_OUT default docs/img/window_solves_11h.svg)
set -euo pipefail
plaza=${1:?usage: window_smoother.sh PLAZA_DIR WORKDIR [REPS] [SVG_OUT]}
w=${2:?usage: window_smoother.sh PLAZA_DIR WORKDIR [REPS] [SVG_OUT]}
reps=${3:-3}
src=$(cd "$(dirname "$0")/../.." && pwd)
svg=${4:-$src/docs/img/window_solves_11h.svg}
bin=${AUVSLAM:-$src/build/auvslam}
mkdir -p "$w"
cfg() {  # NAME YAML-LINES...
  local n=$1; shift
  { echo "backends:"; echo "  posegraph:"; for l in "$@"; do echo "    $l"; done; } > "$w/$n.yaml"
}
cfg batch "window_s: 0"
cfg freeze-causal "window_s: 60" "window_marginalize: false"
cfg freeze-smoothed "window_s: 60" "window_marginalize: false" "window_report: smoothed"
cfg marg-causal "window_s: 60"
cfg marg-smoothed "window_s: 60" "window_report: smoothed"
cfg full-causal "window_s: 1.0e9"
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
field() { python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print(m.get(sys.argv[2], ''))" "$1" "$2"; }
echo "Plaza1 (median of $reps runs):"
for c in batch freeze-causal freeze-smoothed marg-causal marg-smoothed full-causal; do
  times=()
  for ((r = 1; r <= reps; ++r)); do
    "$bin" run --dataset "$plaza" --backend posegraph --config "$w/$c.yaml" \
      --out "$w/plaza-$c-$r" --quiet > /dev/null
    times+=("$(field "$w/plaza-$c-$r/metrics.json" runtime_s)")
  done
  m="$w/plaza-$c-1/metrics.json"
  echo "  $c: ATE $(field "$m" ate_rmse_m) m; runtime $(printf '%s\n' "${times[@]}" | median) s" \
       "(${times[*]}); window solves $(field "$m" window_solves);" \
       "max blocks $(field "$m" window_max_parameter_blocks)"
done
sim="$w/survey-11h-lbl"
if [ ! -d "$sim" ]; then
  { grep -v '^#' "$src/datasets/sim/configs/bathy-survey-11h.yaml" | sed 's/^    rate_hz: 1$/    rate_hz: 0.01/'
    printf '  fixes:\n    usbl: true\n    lbl: true\n'; } > "$w/survey-11h-lbl.yaml"
  "$bin" simulate --scenario bathy-survey --config "$w/survey-11h-lbl.yaml" --seed 1 --out "$sim" > /dev/null
fi
echo "11-hour survey with USBL and LBL (median of $reps runs):"
plots=()
for c in marg-causal freeze-causal; do
  times=(); csvs=()
  for ((r = 1; r <= reps; ++r)); do
    "$bin" run --dataset "$sim" --backend posegraph --config "$w/$c.yaml" \
      --out "$w/s11-$c-$r" --quiet > /dev/null
    times+=("$(field "$w/s11-$c-$r/metrics.json" runtime_s)")
    csvs+=("$w/s11-$c-$r/window_solves.csv")
  done
  m="$w/s11-$c-1/metrics.json"
  echo "  $c: ATE $(field "$m" ate_rmse_m) m; runtime $(printf '%s\n' "${times[@]}" | median) s" \
       "(${times[*]}); window solves $(field "$m" window_solves);" \
       "max blocks $(field "$m" window_max_parameter_blocks);" \
       "max entries read $(field "$m" window_max_factors_visited)"
  label=$([ "$c" = marg-causal ] && echo "marginalised (window_marginalize: true)" || echo "held (window_marginalize: false)")
  plots+=("$label=$(IFS=,; echo "${csvs[*]}")")
done
python3 "$src/tools/bench/plot_window_solves.py" "$svg" "${plots[@]}"
