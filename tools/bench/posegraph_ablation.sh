#!/usr/bin/env bash
# Which simulated error makes posegraph's NEES exceed 2 on butts-survey with
# the AHRS grade: each dataset seed simulated as it is and with one error of
# datasets/sim/configs/nav-ahrs.yaml (or the scenario's USBL outliers) set
# to 0, posegraph run on each with tools/configs/errors-ahrs.yaml's states
# but neither its fix gate nor its loop-closure floors (fix_gate_prob 0, the
# constraints of `auvslam constraints` with the default floors, computed once
# per seed on the unchanged dataset: the truth and the multibeam do not
# depend on the errors switched off), and without loop closures; prints the
# NEES and ATE per seed and their medians.
# Usage: bash tools/bench/posegraph_ablation.sh [WORKDIR] [SEEDS]
#        (default out/bench/posegraph-ablation, seeds "1 2 3 4 5")
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
w=${1:-out/bench/posegraph-ablation}
seeds=${2:-1 2 3 4 5}
bin="$src/build/auvslam"
mkdir -p "$w/overlays"
printf 'sensors:\n  fixes:\n    usbl_outlier_prob: 0\n' > "$w/overlays/no-usbl-outliers.yaml"
printf 'sensors:\n  dvl:\n    time_offset_s: 0\n' > "$w/overlays/no-dvl-time-offset.yaml"
printf 'sensors:\n  attitude:\n    time_offset_s: 0\n' > "$w/overlays/no-attitude-time-offset.yaml"
printf 'sensors:\n  dvl:\n    misalignment_std_deg: 0\n' > "$w/overlays/no-dvl-misalignment.yaml"
printf 'sensors:\n  depth:\n    bias_std_m: 0\n' > "$w/overlays/no-depth-bias.yaml"
sed -e 's/fix_gate_prob: 0.999/fix_gate_prob: 0/' -e '/^loop_closure:/d' \
  "$src/tools/configs/errors-ahrs.yaml" > "$w/errors-ahrs-plain.yaml"
echo "variant,seed,loop_closures,nees_mean,ate_rmse_m" > "$w/ablation.csv"
metric() {
  python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print('%d,%.4g,%.4g' % (m['loop_closures_used'], m['nees_mean'], m['ate_rmse_m']))" "$1"
}
for s in $seeds; do
  for v in as-simulated no-usbl-outliers no-dvl-time-offset no-attitude-time-offset no-dvl-misalignment no-depth-bias; do
    extra=()
    [ "$v" = as-simulated ] || extra=(--config "$w/overlays/$v.yaml")
    "$bin" simulate --scenario butts-survey --config "$src/datasets/sim/configs/nav-ahrs.yaml" \
      "${extra[@]}" --seed "$s" --out "$w/$v-$s" > "$w/$v-$s.sim.log" 2>&1
  done
  "$bin" constraints --dataset "$w/as-simulated-$s" --out "$w/constraints-$s.csv" --quiet > "$w/constraints-$s.json"
  for v in as-simulated no-usbl-outliers no-dvl-time-offset no-attitude-time-offset no-dvl-misalignment no-depth-bias; do
    "$bin" run --dataset "$w/$v-$s" --backend posegraph --config "$w/errors-ahrs-plain.yaml" \
      --constraints "$w/constraints-$s.csv" --out "$w/$v-$s-posegraph" --quiet > /dev/null 2>&1
    echo "$v,$s,$(metric "$w/$v-$s-posegraph/metrics.json")" >> "$w/ablation.csv"
  done
  for v in as-simulated no-usbl-outliers; do
    "$bin" run --dataset "$w/$v-$s" --backend posegraph --config "$w/errors-ahrs-plain.yaml" \
      --out "$w/$v-$s-posegraph-nolc" --quiet > /dev/null 2>&1
    echo "$v without loop closures,$s,$(metric "$w/$v-$s-posegraph-nolc/metrics.json")" >> "$w/ablation.csv"
  done
done
python3 - "$w/ablation.csv" <<'PY'
import csv, statistics as st, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| variant | posegraph NEES per seed | median NEES | median ATE |")
print("|---|---|---|---|")
for v in dict.fromkeys(r["variant"] for r in rows):
    r = [x for x in rows if x["variant"] == v]
    n = [float(x["nees_mean"]) for x in r]
    a = [float(x["ate_rmse_m"]) for x in r]
    print(f"| {v} | {', '.join('%.2f' % x for x in n)} | {st.median(n):.2f} | {st.median(a):.3f} m |")
PY
