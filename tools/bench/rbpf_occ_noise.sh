#!/usr/bin/env bash
# rbpf-occ (N = 30, run seed 1) over odometry-noise realisations of real
# laser logs: `import --format carmen --reference flaser --odometry-noise S`
# (datasets/importers/README.md: per-run scale and heading drift, which the
# written covariance leaves out, plus white per-step noise) for the Intel
# log S = 1-20 and freiburg-101 and aces S = 1-5, each with the stated
# odometry covariance (motion_noise_scale 1) and the wheel-odometry default
# (4). Prints log,S,dr_se2_m,x1_se2_m,x4_se2_m (SE(2)-aligned ATE), then the
# medians and worst cases.
# Usage: bash tools/bench/rbpf_occ_noise.sh OUT_DIR
set -euo pipefail
out=${1:?usage: rbpf_occ_noise.sh OUT_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=${AUVSLAM:-$src/build/auvslam}
logs=${AUVSLAM_DATASETS:-$src/../shared/datasets}/laser-carmen-radish
mkdir -p "$out"
printf 'backends:\n  rbpf-occ: {motion_noise_scale: 1}\n' > "$out/x1.yaml"
printf 'backends:\n  rbpf-occ: {motion_noise_scale: 4}\n' > "$out/x4.yaml"
se2() { python3 -c "import json,sys;print('%.3f'%json.load(open(sys.argv[1]+'/metrics.json'))['ate_rmse_se2_m'])" "$1"; }
csv="$out/runs.csv"
: > "$csv"
one() {  # log S
  local d="$out/$1-$2"
  [[ -d $d/data ]] || "$bin" import --format carmen --in "$logs/$1-corrected.log.gz" --reference flaser \
    --odometry-noise "$2" --out "$d/data" --quiet > /dev/null
  "$bin" run --dataset "$d/data" --backend dr --out "$d/dr" --quiet > /dev/null
  for c in x1 x4; do
    "$bin" run --dataset "$d/data" --backend rbpf-occ --config "$out/$c.yaml" --out "$d/$c" --quiet > /dev/null
  done
  echo "$1,$2,$(se2 "$d/dr"),$(se2 "$d/x1"),$(se2 "$d/x4")" | tee -a "$csv"
}
for s in $(seq 1 20); do one intel "$s"; done
for s in 1 2 3 4 5; do one freiburg-101 "$s"; one aces "$s"; done
python3 - "$csv" <<'PY'
import csv, statistics as st, sys
rows = list(csv.reader(open(sys.argv[1])))
for log, lo, hi in (("intel", 1, 10), ("intel", 11, 20), ("freiburg-101", 1, 5), ("aces", 1, 5)):
    r = [x for x in rows if x[0] == log and lo <= int(x[1]) <= hi]
    col = lambda k: [float(x[k]) for x in r]
    print(f"{log} S={lo}-{hi}: " + ", ".join(
        f"{n} median {st.median(col(k)):.3f} worst {max(col(k)):.3f}"
        for n, k in (("dr", 2), ("x1", 3), ("x4", 4))))
PY
