#!/usr/bin/env bash
# rbpf-grid with the navigation-error particles (drawn, or Gaussian kernels
# with the errors as shared states), the fix weights and tempered
# bathymetric likelihoods, on the datasets that
# tools/bench/reference_scenarios.sh made in WORKDIR (run it first): one
# scenario and grade over its dataset seeds, each variant paired with dr and
# fused-dr on the same data (their runs in WORKDIR). Prints, per variant,
# the median and worst ATE over dr's, the median registration error over
# dr's and over fused-dr's, and the median and mean NEES (horizontal, 2 dof).
# Usage: bash tools/bench/rbpf_errors.sh [WORKDIR] [SCENARIO] [GRADE] [FIRST] [LAST]
#        (defaults out/bench/reference butts-survey ahrs 1 10; two runs at a time;
#        VARIANTS=a,b runs only the named variants)
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
w=${1:-out/bench/reference}
sc=${2:-butts-survey}
grade=${3:-ahrs}
first=${4:-1}
last=${5:-10}
[ -d "$w/$sc-$grade-$first" ] || { echo "run tools/bench/reference_scenarios.sh $w first" >&2; exit 2; }
out="$w/rbpf-errors"
mkdir -p "$out"
# A private copy of the program: a rebuild during the runs cannot touch them.
cp "${AUVSLAM:-$src/build/auvslam}" "$out/auvslam"
# The grade's error stds, as in tools/configs/errors-GRADE.yaml for dr, plus
# its slowly varying heading error (datasets/sim/configs/nav-GRADE.yaml).
case "$grade" in
  fog) errors="heading_bias_std_deg: 0.11, dvl_scale_std: 0.002, heading_gm_std_deg: 0.05, heading_gm_tau_s: 3600" ;;
  ahrs) errors="heading_bias_std_deg: 0.36, compass_deviation_std_deg: 0.15, dvl_scale_std: 0.003, heading_gm_std_deg: 0.2, heading_gm_tau_s: 600" ;;
  compass) errors="heading_bias_std_deg: 0.58, compass_deviation_std_deg: 0.5, dvl_scale_std: 0.004, heading_gm_std_deg: 0.3, heading_gm_tau_s: 600" ;;
  *) echo "grade must be fog, ahrs or compass" >&2; exit 2 ;;
esac
# The DVL's slowly varying velocity error (the presets' 3 mm/s, 300 s) and the
# LBL beacons' survey and range errors, as tools/configs/errors-GRADE.yaml.
dvl_beacons="dvl_gm_std_mps: 0.003, dvl_gm_tau_s: 300, beacon_position_std_m: 2, beacon_range_gm_std_m: 1, beacon_range_gm_tau_s: 900"
variants=(
  "defaults|"
  "tempered|likelihood_exponent: 0.02"
  "errors|$errors"
  "fixes|use_fixes: true"
  "errors+fixes|$errors, use_fixes: true"
  "fixes+tempered|use_fixes: true, likelihood_exponent: 0.02"
  "errors+fixes+tempered|$errors, use_fixes: true, likelihood_exponent: 0.02"
  "kernels+fixes+tempered|$errors, use_fixes: true, fix_update: kernel, likelihood_exponent: 0.02"
  "kernels+dvl+beacons+fixes+tempered|$errors, $dvl_beacons, use_fixes: true, fix_update: kernel, likelihood_exponent: 0.02"
)
export out w sc grade
one() {  # variant seed
  set -euo pipefail
  local name=$1 seed=$2 d="$w/$sc-$grade-$2"
  local o="$out/$name-$sc-$grade-$seed"
  [ -f "$o/metrics.json" ] || "$out/auvslam" run --dataset "$d/data" --backend rbpf-grid \
    --config "$out/$name.yaml" --out "$o" > "$o.log" 2>&1
  python3 - "$o/metrics.json" "$d/dr/metrics.json" "$d/fused-dr/metrics.json" "$name,$seed" <<'PY'
import json, sys
m, dr, fd = (json.load(open(f)) for f in sys.argv[1:4])
print("%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g" % (sys.argv[4], m["ate_rmse_m"], dr["ate_rmse_m"],
      m["registration_error_m"], dr["registration_error_m"], fd["registration_error_m"],
      m.get("nees_mean", float("nan")), m["runtime_s"]))
PY
}
export -f one
csv="$out/$sc-$grade${VARIANTS:+-selected}.csv"
echo "variant,seed,ate_rmse_m,dr_ate_rmse_m,registration_error_m,dr_registration_error_m,fused_dr_registration_error_m,nees_mean,runtime_s" > "$csv"
for v in "${variants[@]}"; do
  name=${v%%|*}; opts=${v#*|}
  [ -n "${VARIANTS:-}" ] && [[ ",$VARIANTS," != *",$name,"* ]] && continue
  echo "backends: {rbpf-grid: {$opts}}" > "$out/$name.yaml"
  for seed in $(seq "$first" "$last"); do echo "$name $seed"; done
done | xargs -P 2 -L 1 bash -c 'one "$@"' _ >> "$csv"
python3 - "$csv" <<'PY'
import collections, csv, statistics as st, sys
rows = collections.defaultdict(list)
for r in csv.DictReader(open(sys.argv[1])):
    rows[r["variant"]].append({k: float(v) if k != "variant" else v for k, v in r.items()})
print("| rbpf-grid variant | ATE ÷ dr, median (worst) | registration ÷ dr | registration ÷ fused-dr | NEES median (mean) | runtime, median |")
print("|---|---|---|---|---|---|")
for name, v in rows.items():
    ate = [r["ate_rmse_m"] / r["dr_ate_rmse_m"] for r in v]
    reg = [r["registration_error_m"] / r["dr_registration_error_m"] for r in v]
    regf = [r["registration_error_m"] / r["fused_dr_registration_error_m"] for r in v]
    nees = [r["nees_mean"] for r in v]
    print("| %s | %.2f (%.2f) | %.3f | %.3f | %.3g (%.3g) | %.0f s |" % (
        name, st.median(ate), max(ate), st.median(reg), st.median(regf),
        st.median(nees), st.mean(nees), st.median([r["runtime_s"] for r in v])))
PY
