#!/bin/sh
# ekf-landmarks on Victoria Park ignoring the log's ids (docs/BENCHMARKS.md):
# for NN and JCBB at odometry_cov_scale 1 and 30, the EKF's counts (median
# runtime of 3 runs), its trajectory against the smoother with the log's
# ids, and the smoother (`posegraph`) run on the EKF's own associations
# (tools/bench/relabel_landmarks.py): its landmarks, chi^2 per degree of
# freedom and its trajectory against the EKF's and the ids' smoother.
# Usage: tools/bench/victoria_association.sh WORK_DIR   (WORK_DIR/victoria:
# the imported log, docs/BENCHMARKS.md "How the figures are made")
set -eu
B=${1:?usage: victoria_association.sh WORK_DIR}
A=build/auvslam
[ -d "$B/victoria" ] || { echo "no $B/victoria (import the log first)" >&2; exit 2; }
[ -f "$B/rv_pg/trajectory.tum" ] ||
  $A run --dataset "$B/victoria" --backend posegraph --out "$B/rv_pg" >/dev/null
printf "| association | odometry_cov_scale | landmarks | used / discarded | tentative removed / merged | purity | log ids recovered | runtime | RMS / last from the smoother (ids) | smoother on the EKF's associations: landmarks, chi2/dof | its RMS / last from the EKF | from the smoother (ids) |\n"
printf "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
for a in nn jcbb; do
  for s in 1 30; do
    n=va_${a}_$s
    printf "backends:\n  ekf-landmarks: {association: %s, odometry_cov_scale: %s, export_associations: true}\n" \
      "$a" "$s" > "$B/$n.yaml"
    for r in 1 2 3; do
      rm -rf "$B/$n-$r"
      $A run --dataset "$B/victoria" --backend ekf-landmarks --config "$B/$n.yaml" --out "$B/$n-$r" >/dev/null 2>&1
    done
    rm -rf "$B/${n}_ds" "$B/${n}_pg"
    python3 tools/bench/relabel_landmarks.py "$B/victoria" "$B/$n-1/associations.csv" "$B/${n}_ds" >/dev/null
    $A run --dataset "$B/${n}_ds" --backend posegraph --out "$B/${n}_pg" >/dev/null 2>&1
    python3 - "$B" "$n" "$a" "$s" <<'EOF'
import csv, json, math, statistics, sys
B, n, a, s = sys.argv[1:]
def load(p):
    d = {}
    for line in open(p):
        if line.startswith("#") or not line.strip():
            continue
        f = line.split()
        d[round(float(f[0]), 3)] = (float(f[1]), float(f[2]))
    return d
def diff(p, q):
    x, y = load(p), load(q)
    t = sorted(set(x) & set(y))
    d = [math.hypot(x[k][0] - y[k][0], x[k][1] - y[k][1]) for k in t]
    return f"{math.sqrt(sum(v * v for v in d) / len(d)):.1f} m / {d[-1]:.1f} m"
m = json.load(open(f"{B}/{n}-1/metrics.json"))
rt = statistics.median(json.load(open(f"{B}/{n}-{r}/metrics.json"))["runtime_s"] for r in (1, 2, 3))
pg = json.load(open(f"{B}/{n}_pg/metrics.json"))
used = sum(1 for _ in csv.DictReader(open(f"{B}/{n}_ds/landmarks.csv")))
dof = 2 * (used - pg["landmarks"])
ekf, pgi, pga = f"{B}/{n}-1/trajectory.tum", f"{B}/rv_pg/trajectory.tum", f"{B}/{n}_pg/trajectory.tum"
print(f"| {a} | {s} | {m['landmarks']:.0f} | {m['observations_used']:.0f} / {m['observations_discarded']:.0f} | "
      f"{m['landmarks_tentative_removed']:.0f} / {m['landmarks_merged']:.0f} | {100 * m['association_purity']:.1f} % | "
      f"{m['log_ids_recovered']:.0f} of 151 | {rt:.2f} s | {diff(ekf, pgi)} | "
      f"{pg['landmarks']:.0f}, {2 * pg['solver_final_cost'] / dof:.2f} | {diff(pga, ekf)} | {diff(pga, pgi)} |")
EOF
  done
done
