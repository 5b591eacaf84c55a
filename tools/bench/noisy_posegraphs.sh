#!/usr/bin/env bash
# Large noisy pose graphs of docs/BENCHMARKS.md "SE-Sync benchmarks": a
# 10 000-pose 2-D and 3-D grid walk with known noise
# (tools/bench/noisy_grid_graph.py, 0.1 m and 0.05 rad per axis), solved
# for the chordal cost from the chordal initialisation by the Newton solver
# and by Ceres' Levenberg-Marquardt, each certified (Rosen et al. 2019).
# Prints a markdown table; solve_seconds is the median of REPEATS runs
# (default 3).
# Usage: [REPEATS=N] tools/bench/noisy_posegraphs.sh [build/auvslam] [OUT_DIR]
set -euo pipefail
BIN=${1:-build/auvslam}
DIR=${2:-out/bench/noisy-posegraphs}
REPEATS=${REPEATS:-3}
mkdir -p "$DIR"
HERE=$(dirname "$0")
python3 "$HERE/noisy_grid_graph.py" --dim 2 --poses 10000 "$DIR/grid2d_10k.g2o" >&2
python3 "$HERE/noisy_grid_graph.py" --dim 3 --poses 10000 "$DIR/grid3d_10k.g2o" >&2
echo "| graph | solver | sesync_cost | iterations | termination | certified | suboptimality bound | solve_seconds |"
echo "|---|---|---|---|---|---|---|---|"
for f in grid2d_10k grid3d_10k; do
  for solver in newton lm; do
    runs=()
    for ((r = 0; r < REPEATS; r++)); do
      runs+=("$("$BIN" posegraph --input "$DIR/$f.g2o" --output "$DIR/$f.$solver.g2o" --init chordal --cost chordal \
        --chordal-solver "$solver")")
    done
    python3 - "$f" "$solver" "${runs[@]}" <<'PY'
import json, statistics, sys
f, solver = sys.argv[1], sys.argv[2]
runs = [json.loads(a) for a in sys.argv[3:]]
j, t = runs[0], statistics.median(r["solve_seconds"] for r in runs)
b = j.get("suboptimality_bound")
print(f"| {f} | {solver} | {j['sesync_cost']:.7g} | {j['iterations']} | {j['termination']} | {'yes' if j.get('certified') else 'no'} | {b if b is None else f'{b:.1e}'} | {t:.2f} |")
PY
  done
done
