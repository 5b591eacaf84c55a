#!/usr/bin/env bash
# The reference scenarios over dataset seeds (docs/BENCHMARKS.md, "Reference
# scenarios"): tag-survey and butts-survey (Barkby et al. 2012 §4.2, §4.1),
# each with the white-noise sensors and with every navigation-grade overlay
# (datasets/sim/configs/nav-{compass,ahrs,fog}.yaml). Per dataset: dr and the
# fix-aided fused-dr (LBL on tag-survey, USBL on butts-survey), and the
# ground truth's own map registration error. Writes WORKDIR/runs.csv, prints
# the summary tables (median, min-max, worst over seeds) and draws
# docs/img/drift_budget.svg (each preset's DR drift rate against its error
# budget).
# Usage: bash tools/bench/reference_scenarios.sh [WORKDIR] [FIRST_SEED] [LAST_SEED]
#        (defaults out/bench/reference, seeds 1-10; two datasets at a time;
#        NAV_CONFIGS=DIR takes the nav-*.yaml overlays from DIR)
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
w=${1:-out/bench/reference}
first=${2:-1}
last=${3:-10}
mkdir -p "$w"
# A private copy of the program: a rebuild during the runs cannot touch them.
cp "${AUVSLAM:-$src/build/auvslam}" "$w/auvslam"
bin="$w/auvslam"
export bin w src NAV_CONFIGS
one() {  # scenario preset seed: one dataset, its runs, one CSV block
  set -euo pipefail
  local sc=$1 preset=$2 seed=$3
  local d="$w/$sc-$preset-$seed" cfg=()
  [ "$preset" != white ] && cfg=(--config "${NAV_CONFIGS:-$src/datasets/sim/configs}/nav-$preset.yaml")
  "$bin" simulate --scenario "$sc" --seed "$seed" "${cfg[@]}" --out "$d/data" > "$d.sim.log" 2>&1
  local budget
  budget=$(grep -o 'drift_budget_pct"*: *"*[0-9.e-]*' "$d/data/dataset.yaml" | grep -o '[0-9.e-]*$' || echo nan)
  for b in dr fused-dr; do
    "$bin" run --dataset "$d/data" --backend "$b" --out "$d/$b" > "$d.$b.log" 2>&1
    python3 - "$d/$b/metrics.json" "$sc,$preset,$seed,$b,$budget" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
keys = ["ate_rmse_m", "final_drift_m", "distance_travelled_m", "final_drift_pct",
        "registration_error_m", "nees_mean"]
print(sys.argv[2] + "," + ",".join("%.6g" % m.get(k, float("nan")) for k in keys))
PY
  done
  "$bin" eval --estimate "$d/data/groundtruth.tum" --reference "$d/data/groundtruth.tum" \
    --dataset "$d/data" > "$d/gt.json"
  python3 - "$d/gt.json" "$sc,$preset,$seed,groundtruth,$budget" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
print(sys.argv[2] + ",0,0,nan,0,%.6g,nan" % m["registration_error_m"])
PY
}
export -f one
echo "scenario,preset,seed,backend,budget_pct,ate_rmse_m,final_drift_m,distance_travelled_m,final_drift_pct,registration_error_m,nees_mean" > "$w/runs.csv"
for sc in tag-survey butts-survey; do
  for preset in white fog ahrs compass; do
    for seed in $(seq "$first" "$last"); do echo "$sc $preset $seed"; done
  done
done | xargs -P 2 -L 1 bash -c 'one "$@"' _ >> "$w/runs.csv"
python3 "$src/tools/bench/reference_summary.py" "$w/runs.csv" "$src/docs/img/drift_budget.svg"
