#!/bin/bash
# Iceberg benchmarks (docs/BENCHMARKS.md, "Iceberg"): the three iceberg
# overlays (datasets/sim/configs/iceberg-*.yaml), each simulated with seeds
# 1-10, run with `iceberg` (keel in the ice frame), `fused-dr` (dead
# reckoning fused with the same USBL fixes: an earth-frame trajectory, whose
# map of the same soundings warps as the ice moves) and `rbpf-grid` with
# those fixes (use_fixes: true); per overlay and metric the median, the
# 10-90 % range and the worst realisation.
# Usage: tools/bench/iceberg_benchmarks.sh [WORKDIR] [SEEDS]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
A="$ROOT/build/auvslam"
W=${1:-out/bench/iceberg}
SEEDS=${2:-$(seq 1 10)}
mkdir -p "$W"
printf "backends:\n  rbpf-grid: {use_fixes: true}\n" > "$W/run.yaml"
for overlay in stationary drift drift-rotate; do
  for seed in $SEEDS; do
    d="$W/$overlay/s$seed"
    [ -d "$d/data" ] || "$A" simulate --scenario iceberg --seed "$seed" \
      --config "$ROOT/datasets/sim/configs/iceberg-$overlay.yaml" --out "$d/data" > /dev/null
    for b in iceberg fused-dr rbpf-grid; do
      [ -f "$d/$b/metrics.json" ] || "$A" run --dataset "$d/data" --backend "$b" \
        --seed "$seed" --config "$W/run.yaml" --out "$d/$b" > /dev/null 2>&1
    done
  done
done
python3 "$ROOT/tools/bench/iceberg_summary.py" "$W"
