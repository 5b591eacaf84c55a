#!/usr/bin/env bash
# The corrected dead-reckoning baseline against the SLAM backends, on the
# default (white-noise) sensors and on datasets/sim/configs/realistic-errors.yaml,
# seeds 1-3 of bathy-survey and harbor-fls. Prints one CSV line per run:
# scenario,errors,seed,backend,ate_m,ate_se2_m,final_drift_m,runtime_s
# Usage: bash tools/bench/dr_baseline.sh OUT_DIR [SEEDS...]
set -euo pipefail
out=${1:?usage: dr_baseline.sh OUT_DIR [SEEDS...]}
shift
seeds=("${@:-1 2 3}")
[[ $# -eq 0 ]] && seeds=(1 2 3)
bin=${AUVSLAM:-build/auvslam}
mkdir -p "$out"
cat > "$out/chained.yaml" <<'Y'
backends:
  dr: {heading: increments}
  ekf: {heading: increments, measurement_cov_scale: 100, map_delay_s: 30}
Y
cat > "$out/ekf100.yaml" <<'Y'
backends:
  ekf: {measurement_cov_scale: 100, map_delay_s: 30}
Y
metric() {
  python3 -c "import json,sys;d=json.load(open(sys.argv[1]));print('%.3f,%.3f,%.3f,%.1f'%(d['ate_rmse_m'],d['ate_rmse_se2_m'],d['final_drift_m'],d['runtime_s']))" "$1/metrics.json"
}
run() {  # scenario errors seed label backend [extra args]
  local sc=$1 er=$2 s=$3 label=$4 b=$5
  shift 5
  local d="$out/$sc-$er-$s"
  "$bin" run --dataset "$d/data" --backend "$b" --out "$d/$label" "$@" > "$d/$label.log" 2>&1
  echo "$sc,$er,$s,$label,$(metric "$d/$label")"
}
for er in default realistic; do
  cfg=(); [[ $er == realistic ]] && cfg=(--config datasets/sim/configs/realistic-errors.yaml)
  for s in "${seeds[@]}"; do
    for sc in bathy-survey harbor-fls; do
      d="$out/$sc-$er-$s"
      "$bin" simulate --scenario "$sc" --seed "$s" "${cfg[@]}" --out "$d/data" > /dev/null 2>&1
      "$bin" constraints --dataset "$d/data" --out "$d/lc.csv" > /dev/null 2>&1
      run "$sc" "$er" "$s" dr dr
      run "$sc" "$er" "$s" dr-chained dr --config "$out/chained.yaml"
      run "$sc" "$er" "$s" posegraph+lc posegraph --constraints "$d/lc.csv"
      run "$sc" "$er" "$s" ekf-delayed+lc ekf-delayed --constraints "$d/lc.csv"
      if [[ $sc == bathy-survey ]]; then
        run "$sc" "$er" "$s" rbpf-grid rbpf-grid
        run "$sc" "$er" "$s" rbpf-traj rbpf-traj
      else
        run "$sc" "$er" "$s" ekf ekf
        run "$sc" "$er" "$s" ekf-100-30 ekf --config "$out/ekf100.yaml"
        run "$sc" "$er" "$s" ekf-chained ekf --config "$out/chained.yaml"
        run "$sc" "$er" "$s" rbpf-occ rbpf-occ
      fi
    done
  done
done
