#!/usr/bin/env bash
# Incremental smoothing on Manhattan (Olson's 3 500 poses, Vertigo's g2o
# file and ground truth), `auvslam posegraph --incremental`: the batch
# solve; the full incremental reference (the whole graph so far re-solved
# every 10 poses: the causal estimate of iSAM2); windows of K = 100 and 300
# poses with the older ones marginalised, each with the three treatments of
# an edge that reaches a marginalised pose (inflate, the default; hold;
# drop). Prints one line per run: final and causal ATE (SE(2)-aligned),
# final chi^2, the edges reaching a marginalised pose (used / dropped), the
# largest window and the median solve_seconds of REPS runs.
# Usage: bash tools/bench/window_manhattan.sh MANHATTAN_DIR WORKDIR [REPS]   (default 3)
set -euo pipefail
v=${1:?usage: window_manhattan.sh MANHATTAN_DIR WORKDIR [REPS]}
w=${2:?usage: window_manhattan.sh MANHATTAN_DIR WORKDIR [REPS]}
reps=${3:-3}
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=${AUVSLAM:-$src/build/auvslam}
mkdir -p "$w"
in=(--input "$v/g2o/manhattanOlson3500.g2o" --ground-truth "$v/manhattanOlson3500_nodes_groundTruth.dat")
run() {  # NAME ARGS...
  local n=$1; shift
  local times=()
  for ((r = 1; r <= reps; ++r)); do
    "$bin" posegraph "${in[@]}" --output "$w/$n.g2o" "$@" > "$w/$n-$r.json"
    times+=("$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['solve_seconds'])" "$w/$n-$r.json")")
  done
  python3 - "$w/$n-1.json" "$n" "${times[@]}" <<'PY'
import json, statistics, sys
j = json.load(open(sys.argv[1]))
t = statistics.median(float(x) for x in sys.argv[3:])
c = j.get('causal_ate_m')
print(f"{sys.argv[2]}: ATE {j['ate_m']:.3f} m, causal {'-' if c is None else f'{c:.3f} m'}; "
      f"chi2 {j['final_cost']:.1f}; late edges {j.get('incremental_late_edges', 0)} used / "
      f"{j.get('incremental_dropped_edges', 0)} dropped; max blocks {j.get('incremental_max_parameter_blocks', j['poses'])}; "
      f"solve {t:.2f} s (median of {len(sys.argv) - 3})")
PY
}
run batch --init odometry
run full --incremental full --incremental-every 10
for k in 100 300; do
  for late in inflate hold drop; do
    run "window$k-$late" --incremental "$k" --incremental-every 10 --incremental-late "$late"
  done
done
