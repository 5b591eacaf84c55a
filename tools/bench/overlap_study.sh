#!/bin/bash
# Barkby et al. 2012 §4.3.2 in shape (docs/BENCHMARKS.md): the default bathy-survey
# with its swaths trimmed so that neighbouring tracklines overlap by 11.5,
# 4, 0 and -1 m (plus untrimmed, about 19 m here), each run with RUNS filter
# seeds. Every trajectory's map registration error (Algorithm 5) is scored
# on the UNTRIMMED swaths (as the paper does, "so as not to bias the runs
# with less overlap"), while the filters only ever saw the trimmed ones; the
# RBPFs select their final particle online (histograms), as in the paper's
# reduced-overlap runs. Writes WORKDIR/overlap.csv and
# docs/img/overlap_study.svg (a plot like Fig. 21).
# With a third argument CROSS_LINES (e.g. 0) the survey has that many cross
# lines (default 1: the cross line revisits every trackline whatever the
# trimming); the plot is then docs/img/overlap_study_crossN.svg.
# Usage: overlap_study.sh [WORKDIR] [RUNS] [CROSS_LINES]   (AUVSLAM=BIN: another program)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
A="${AUVSLAM:-$ROOT/build/auvslam}"
W=${1:-out/bench/overlap}
RUNS=${2:-4}
CROSS=${3:-}
SVG="$ROOT/docs/img/overlap_study.svg"
MISSION=""
if [ -n "$CROSS" ]; then MISSION="mission: {cross_lines: $CROSS}"; SVG="$ROOT/docs/img/overlap_study_cross$CROSS.svg"; fi
mkdir -p "$W"
printf "%s\n" "$MISSION" > "$W/full.yaml"
"$A" simulate --scenario bathy-survey --seed 1 --config "$W/full.yaml" --out "$W/full" > /dev/null 2>&1
cat > "$W/run.yaml" <<CFG
backends:
  rbpf-traj: {final_selection: online}
  rbpf-grid: {final_selection: online}
CFG
echo "overlap_m,backend,seed,registration_error_m,ate_rmse_m" > "$W/overlap.csv"
for ov in full 11.5 4 0 -1; do
  if [ "$ov" = full ]; then ds="$W/full"; else
    ds="$W/trim$ov"
    printf "sensors: {multibeam: {trim_swath: true, swath_overlap_m: %s}}\n%s\n" "$ov" "$MISSION" > "$W/trim$ov.yaml"
    "$A" simulate --scenario bathy-survey --seed 1 --config "$W/trim$ov.yaml" --out "$ds" > /dev/null 2>&1
  fi
  "$A" compare --dataset "$ds" --out "$W/cmp$ov" --backends dr,fused-dr,rbpf-grid,rbpf-traj --runs "$RUNS" \
    --config "$W/run.yaml" --jobs 2 > /dev/null
  for run in "$W/cmp$ov"/runs/*/seed-*; do
    b=$(basename "$(dirname "$run")"); s=${run##*seed-}
    j=$("$A" eval --estimate "$run/trajectory.tum" --reference "$W/full/groundtruth.tum" --dataset "$W/full")
    reg=$(echo "$j" | grep -o '"registration_error_m": *[0-9.e-]*' | grep -o '[0-9.e-]*$')
    ate=$(echo "$j" | grep -o '"ate_rmse_m": *[0-9.e-]*' | grep -o '[0-9.e-]*$')
    label=$ov; [ "$ov" = full ] && label=untrimmed
    echo "$label,$b,$s,$reg,$ate" >> "$W/overlap.csv"
  done
  echo "overlap $ov done"
done
# The ground truth's own map (the floor any navigation can reach).
gt=$("$A" eval --estimate "$W/full/groundtruth.tum" --reference "$W/full/groundtruth.tum" --dataset "$W/full" |
  grep -o '"registration_error_m": *[0-9.e-]*' | grep -o '[0-9.e-]*$')
echo "ground truth registration error: $gt"
python3 "$ROOT/tools/bench/plot_overlap.py" "$W/overlap.csv" "$SVG" "$gt"
python3 - "$W/overlap.csv" <<'PY'
import csv, sys, statistics as st
rows = list(csv.DictReader(open(sys.argv[1])))
for ov in dict.fromkeys(r["overlap_m"] for r in rows):
    line = [ov]
    for b in ["dr", "fused-dr", "rbpf-grid", "rbpf-traj"]:
        v = [float(r["registration_error_m"]) for r in rows if r["overlap_m"] == ov and r["backend"] == b]
        a = [float(r["ate_rmse_m"]) for r in rows if r["overlap_m"] == ov and r["backend"] == b]
        line.append(f"{b} reg {st.median(v):.4f} (min {min(v):.4f} max {max(v):.4f}) ate {st.median(a):.3f}")
    print(" | ".join(line))
PY
