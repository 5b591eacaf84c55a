#!/usr/bin/env bash
# dr and fused-dr with the navigation-error states of each grade
# (tools/configs/errors-GRADE.yaml) on the datasets that
# tools/bench/reference_scenarios.sh made in WORKDIR (run it first), against
# the same backends without the states (its runs.csv): median (min-max) over
# the dataset seeds of ATE, registration error and NEES.
# Usage: bash tools/bench/error_states.sh [WORKDIR]   (default out/bench/reference)
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
w=${1:-out/bench/reference}
bin="$w/auvslam"  # the copy the reference runs used
[ -x "$bin" ] || { echo "run tools/bench/reference_scenarios.sh $w first" >&2; exit 2; }
echo "scenario,preset,seed,backend,ate_rmse_m,registration_error_m,nees_mean" > "$w/states.csv"
for d in "$w"/*-*-[0-9]*/; do
  d=${d%/}; name=$(basename "$d")
  preset=$(echo "$name" | awk -F- '{print $(NF-1)}')
  [ "$preset" = white ] && continue
  seed=${name##*-}; sc=${name%-$preset-$seed}
  for b in dr fused-dr; do
    "$bin" run --dataset "$d/data" --backend "$b" --config "$src/tools/configs/errors-$preset.yaml" \
      --out "$d/$b-states" > "$d.$b-states.log" 2>&1
    python3 - "$d/$b-states/metrics.json" "$sc,$preset,$seed,$b" >> "$w/states.csv" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
print(sys.argv[2] + "," + ",".join("%.6g" % m.get(k, float("nan")) for k in
      ["ate_rmse_m", "registration_error_m", "nees_mean"]))
PY
  done
done
python3 - "$w/runs.csv" "$w/states.csv" <<'PY'
import csv, statistics as st, sys
plain = list(csv.DictReader(open(sys.argv[1])))
states = list(csv.DictReader(open(sys.argv[2])))
def med(rows, sc, pr, b, k):
    v = sorted(float(r[k]) for r in rows if r["scenario"] == sc and r["preset"] == pr and r["backend"] == b)
    return f"{st.median(v):.3g} ({v[0]:.3g}–{v[-1]:.3g})"
print("| scenario | grade | backend | ATE without / with states | registration without / with | NEES without / with |")
print("|---|---|---|---|---|---|")
for sc in ["tag-survey", "butts-survey"]:
    for pr in ["fog", "ahrs", "compass"]:
        for b in ["dr", "fused-dr"]:
            if not any(r["scenario"] == sc and r["preset"] == pr for r in states):
                continue
            cells = [f"{med(plain, sc, pr, b, k)} / {med(states, sc, pr, b, k)}"
                     for k in ["ate_rmse_m", "registration_error_m", "nees_mean"]]
            print(f"| {sc} | {pr} | {b} | " + " | ".join(cells) + " |")
PY
