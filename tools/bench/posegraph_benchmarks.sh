#!/usr/bin/env bash
# Pose-graph benchmarks of docs/BENCHMARKS.md: every SE-Sync dataset with
# (chordal init, chordal cost) solved by the Newton solver (the default) and
# by Ceres' Levenberg-Marquardt (--chordal-solver lm), (chordal init,
# geodesic cost), plus the odometry-initialised geodesic runs. Prints a
# markdown table; solve_seconds is the median of REPEATS runs (default 3),
# the other columns the first run's (the runs are deterministic).
# Usage: [REPEATS=N] tools/bench/posegraph_benchmarks.sh [build/auvslam] [SESYNC_DIR]
# SESYNC_DIR default: $AUVSLAM_DATASETS/pose-graphs-sesync (the SE-Sync
# benchmark graphs, docs/REFERENCES.md).
set -euo pipefail
BIN=${1:-build/auvslam}
DIR=${2:-${AUVSLAM_DATASETS:-../shared/datasets}/pose-graphs-sesync}
REPEATS=${REPEATS:-3}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
declare -A OPT=([intel]=5.235e1 [MIT]=6.115e1 [CSAIL]=3.170e1 [manhattan]=6.432e3 [parking-garage]=1.263e0 [sphere2500]=1.687e3 [torus3D]=2.423e4)
echo "| dataset | init | cost | solver | final_cost | sesync_cost | SE-Sync optimum | rel. diff | iterations | solve_seconds | termination |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for f in intel MIT CSAIL manhattan parking-garage sphere2500 torus3D; do
  for ic in "chordal chordal newton" "chordal chordal lm" "chordal geodesic -" "odometry geodesic -"; do
    set -- $ic
    runs=()
    for ((r = 0; r < REPEATS; r++)); do
      runs+=("$("$BIN" posegraph --input "$DIR/$f.g2o" --output "$OUT/pg_bench.g2o" --init "$1" --cost "$2" \
        --chordal-solver "$([ "$3" = - ] && echo newton || echo "$3")" --certify off --max-iterations 400)")
    done
    python3 - "$f" "$1" "$2" "$3" "${OPT[$f]}" "${runs[@]}" <<'PY'
import json, statistics, sys
f, init, cost, solver, opt = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], float(sys.argv[5])
runs = [json.loads(a) for a in sys.argv[6:]]
j, t = runs[0], statistics.median(r["solve_seconds"] for r in runs)
rel = abs(j["sesync_cost"] - opt) / opt
print(f"| {f} | {init} | {cost} | {solver} | {j['final_cost']:.6g} | {j['sesync_cost']:.6g} | {opt:.4g} | {rel:.1e} | {j['iterations']} | {t:.3f} | {j['termination']} |")
PY
  done
done
