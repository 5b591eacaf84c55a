#!/bin/bash
# End-to-end: `compare` on the default bathy-survey (its first 300 s, which
# draw every plot at a third of the full survey's cost) covers at least 4
# backends and writes summary.csv/summary.json and a report with at least 5
# plots; headless Chromium renders report.html and every plot is in the DOM
# with its SVG. Usage: compare_report_test.sh AUVSLAM_BINARY
set -euo pipefail
AUVSLAM=$(readlink -f "$1")
T=$(mktemp -d /tmp/auvslam-report.XXXXXX)
trap 'rm -rf "$T"' EXIT
command -v chromium >/dev/null || { echo "FAIL: chromium not installed (scripts/install-deps.sh installs it)"; exit 1; }

printf 'mission: {duration_s: 300}\n' > "$T/short.yaml"
"$AUVSLAM" simulate --scenario bathy-survey --config "$T/short.yaml" --out "$T/bathy" 2>/dev/null >/dev/null
"$AUVSLAM" compare --dataset "$T/bathy" --out "$T/cmp" --jobs 2 2>"$T/compare.log" | tee "$T/compare.out"
for f in summary.csv summary.json report.html constraints.csv constraints.json; do
  [ -s "$T/cmp/$f" ] || { echo "FAIL: $f missing"; exit 1; }
done
backends=$(tail -n +2 "$T/cmp/summary.csv" | cut -d, -f1 | sort -u | wc -l)
[ "$backends" -ge 4 ] || { echo "FAIL: only $backends backends"; exit 1; }
# The header row and one row per backend and metric: the old columns first.
head -1 "$T/cmp/summary.csv" | grep -qx 'backend,metric,mean,std,runs,median,ci95_lo,ci95_hi,n' || { echo "FAIL: summary.csv header"; exit 1; }
# summary.json: the statistics and the paired comparison entries.
for k in mean median std ci95 n runs paired median_difference wilcoxon_p win_fraction; do
  grep -q "\"$k\":" "$T/cmp/summary.json" || { echo "FAIL: summary.json has no $k"; exit 1; }
done
for b in rbpf-grid rbpf-traj; do
  grep -q "^$b,registration_error_m," "$T/cmp/summary.csv" || { echo "FAIL: no $b registration error"; exit 1; }
done
grep -q 'report: ' "$T/compare.out" || { echo "FAIL: compare did not print where the report is"; exit 1; }
# The report is self-contained: no scripts, no external resources.
if grep -Eq '<script|src="http|href="http|@import' "$T/cmp/report.html"; then echo "FAIL: report not self-contained"; exit 1; fi
expected=$(grep -o '<figure id="plot-[a-z0-9-]*"' "$T/cmp/report.html" | sort -u)
n=$(echo "$expected" | grep -c plot-)
[ "$n" -ge 5 ] || { echo "FAIL: only $n plots"; exit 1; }
grep -q '<table id="significance">' "$T/cmp/report.html" || { echo "FAIL: no significance table"; exit 1; }
for id in trajectories error-over-time error-histogram ate registration drift nees runtime memory registration-histogram clouds-rbpf-grid map-rbpf-grid clouds-rbpf-traj map-rbpf-traj regerr-dr; do
  echo "$expected" | grep -q "\"plot-$id\"" || { echo "FAIL: plot-$id missing"; exit 1; }
done
# Render in headless Chromium; every figure must be in the rendered DOM
# with an <svg> inside.
chromium --headless --no-sandbox --disable-gpu --dump-dom "file://$T/cmp/report.html" 2>/dev/null > "$T/dom.html"
rendered=$(grep -o '<figure id="plot-[a-z0-9-]*"><svg' "$T/dom.html" | sort -u | wc -l)
[ "$rendered" -eq "$n" ] || { echo "FAIL: Chromium rendered $rendered of $n plots"; exit 1; }
chromium --headless --no-sandbox --disable-gpu --window-size=1400,2000 --screenshot="$T/report.png" \
  "file://$T/cmp/report.html" >/dev/null 2>&1
[ -s "$T/report.png" ] || { echo "FAIL: no screenshot"; exit 1; }
echo "PASS: $backends backends, $n plots rendered by Chromium"
