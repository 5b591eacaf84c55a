#!/usr/bin/env bash
# `ekf` with its scan matches as absolute poses in the map's frame (Mu et al.
# 2022 eq. 14-15, the default) against matches relative to the keyframe whose
# scans they hit (`match_update: keyframe`), paired on harbor-fls with the
# default sensors and with the diverging IMU heading
# (datasets/sim/configs/drifting-imu.yaml, `heading: increments` and the
# 100 deg/h gyro-bias state). Prints one CSV line per run:
#   sensors,seed,variant,ate_m,nees_mean,nis_mean,dr_ate_m
# then the medians, ranges and paired ratios.
# Usage: bash tools/bench/ekf_match_update.sh OUT_DIR [SEEDS...]   (default 1-10)
set -euo pipefail
out=${1:?usage: ekf_match_update.sh OUT_DIR [SEEDS...]}
shift
seeds=("$@")
[[ $# -eq 0 ]] && seeds=(1 2 3 4 5 6 7 8 9 10)
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=${AUVSLAM:-$src/build/auvslam}
mkdir -p "$out"
printf 'backends:\n  ekf: {}\n' > "$out/default-absolute.yaml"
printf 'backends:\n  ekf: {match_update: keyframe}\n' > "$out/default-keyframe.yaml"
gyro='heading: increments, gyro_bias_std_degph: 100'
printf 'backends:\n  ekf: {%s}\n' "$gyro" > "$out/drifting-absolute.yaml"
printf 'backends:\n  ekf: {%s, match_update: keyframe}\n' "$gyro" > "$out/drifting-keyframe.yaml"
metric() {  # run dir, key
  python3 -c "import json,sys;print('%.4f'%json.load(open(sys.argv[1]+'/metrics.json')).get(sys.argv[2],float('nan')))" "$1" "$2"
}
csv="$out/runs.csv"
: > "$csv"
for sensors in default drifting; do
  simcfg=()
  [[ $sensors == drifting ]] && simcfg=(--config "$src/datasets/sim/configs/drifting-imu.yaml")
  for s in "${seeds[@]}"; do
    d="$out/$sensors-$s"
    mkdir -p "$d"
    "$bin" simulate --scenario harbor-fls --seed "$s" "${simcfg[@]}" --out "$d/data" > /dev/null 2>&1
    "$bin" run --dataset "$d/data" --backend dr --out "$d/dr" --quiet > /dev/null 2>&1
    for v in absolute keyframe; do
      "$bin" run --dataset "$d/data" --backend ekf --config "$out/$sensors-$v.yaml" --out "$d/$v" --quiet > /dev/null 2>&1
      echo "$sensors,$s,$v,$(metric "$d/$v" ate_rmse_m),$(metric "$d/$v" nees_mean),$(metric "$d/$v" nis_mean),$(metric "$d/dr" ate_rmse_m)" | tee -a "$csv"
    done
  done
done
python3 - "$csv" <<'PY'
import csv, statistics as st, sys
rows = list(csv.reader(open(sys.argv[1])))
for sensors in ("default", "drifting"):
    r = {(x[1], x[2]): x for x in rows if x[0] == sensors}
    seeds = sorted({k[0] for k in r}, key=int)
    for v in ("absolute", "keyframe"):
        ate = [float(r[s, v][3]) for s in seeds]
        xdr = [float(r[s, v][3]) / float(r[s, v][6]) for s in seeds]
        nees = [float(r[s, v][4]) for s in seeds]
        print(f"{sensors} {v}: ATE {st.median(ate):.3f} m ({min(ate):.3f}-{max(ate):.3f}), "
              f"x dr {st.median(xdr):.2f} ({min(xdr):.2f}-{max(xdr):.2f}), "
              f"NEES {st.median(nees):.0f} ({min(nees):.0f}-{max(nees):.0f})")
    q = [float(r[s, 'keyframe'][3]) / float(r[s, 'absolute'][3]) for s in seeds]
    print(f"{sensors} keyframe / absolute ATE: {st.median(q):.2f} ({min(q):.2f}-{max(q):.2f}), "
          f"keyframe better on {sum(x < 1 for x in q)} of {len(q)}")
PY
