#!/usr/bin/env bash
# The SE-Sync global-optimality certificate (Rosen et al. 2019) of
# `auvslam posegraph --init chordal --cost chordal` on the standard graphs,
# and on MIT started from odometry (a local minimum). Each graph REPEATS
# times (default 3); prints one line per graph: name, poses, sesync_cost,
# certified, suboptimality_bound, certificate_eta, then the medians of
# certificate_seconds and solve_seconds.
# Usage: bash tools/bench/certificate.sh OUT_DIR [REPEATS]
set -euo pipefail
out=${1:?usage: certificate.sh OUT_DIR [REPEATS]}
reps=${2:-3}
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=${AUVSLAM:-$src/build/auvslam}
data=${AUVSLAM_DATASETS:-$src/../shared/datasets}/pose-graphs-sesync
mkdir -p "$out"
one() {  # label file init
  local label=$1 file=$2 init=$3
  for r in $(seq 1 "$reps"); do
    "$bin" posegraph --input "$data/$file.g2o" --output "$out/$label.g2o" \
      --init "$init" --cost chordal > "$out/$label-$r.json" 2>/dev/null
  done
  python3 - "$out" "$label" "$reps" <<'PY'
import json, statistics, sys
out, label, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = [json.load(open(f"{out}/{label}-{r}.json")) for r in range(1, reps + 1)]
j = runs[0]
med = lambda k: statistics.median(r[k] for r in runs)
print(f"{label},{j['poses']},{j['sesync_cost']:.6g},{j['certified']},"
      f"{j['suboptimality_bound']:.3g},{j['certificate_eta']:.3g},"
      f"{med('certificate_seconds'):.3f},{med('solve_seconds'):.2f}")
PY
}
echo "graph,poses,sesync_cost,certified,suboptimality_bound,certificate_eta,certificate_s,solve_s"
for g in intel MIT CSAIL manhattan parking-garage sphere2500 torus3D; do one "$g" "$g" chordal; done
one MIT-odometry MIT odometry
