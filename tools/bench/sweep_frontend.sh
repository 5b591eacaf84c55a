#!/bin/bash
# sweep with each dataset's frontend recorded once per distinct frontend
# options and replayed by every run (AFTER) against sweep with every run
# dead reckoning again (BEFORE), side by side: the demo survey
# (bathy-survey with realistic-errors.yaml, seed 1), backends dr and
# rbpf-grid, seeds 1-3, rbpf-grid particles 5 and 10 (2 points, 12 runs),
# --jobs 2, before and after alternating REPEATS times. Prints per binary
# the median wall time, the median CPU time (user + sys of sweep and its
# runs), the median sum of the runs' runtime_s (backend streaming, frontend
# included) and whether the run directories agree (less wall times and
# memory).
# Usage: sweep_frontend.sh BEFORE_BIN AFTER_BIN [WORKDIR] [REPEATS]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BEFORE=$(realpath "$1")
AFTER=$(realpath "$2")
W=${3:-out/bench/sweep-frontend}
N=${4:-3}
mkdir -p "$W"
W=$(realpath "$W")
: > "$W/times.txt"
[ -d "$W/demo" ] || "$AFTER" simulate --scenario bathy-survey --seed 1 --config "$ROOT/datasets/sim/configs/realistic-errors.yaml" --out "$W/demo" 2>/dev/null
cat > "$W/plan.yaml" <<PLAN
dataset: demo
backends: [dr, rbpf-grid]
seeds: [1, 2, 3]
parameters:
  backends.rbpf-grid.particles: [5, 10]
PLAN
for k in $(seq 1 "$N"); do
  for which in before after; do
    bin=$BEFORE; [ $which = after ] && bin=$AFTER
    out="$W/sweep-$which"
    rm -rf "$out"
    /usr/bin/time -f "%e %U %S" -o "$W/time" "$bin" sweep --plan "$W/plan.yaml" --jobs 2 --out "$out" > "$W/sweep-$which.log" 2>&1
    runs=$(python3 -c "
import glob, json, sys
print(sum(json.load(open(f))['runtime_s'] for f in glob.glob(sys.argv[1] + '/points/*/runs/*/*/metrics.json')))" "$out")
    read -r wall user sys < "$W/time"
    echo "$which $wall $(python3 -c "print($user + $sys)") $runs" >> "$W/times.txt"
  done
done
# The run directories of the last repeat, less wall times and memory.
python3 - "$W/sweep-before" "$W/sweep-after" <<'PY'
import json, os, re, sys
skip = re.compile(r"(_s|_mb)$")
def tree(d):
    out = {}
    for root, _, files in os.walk(os.path.join(d, "points")):
        for f in files:
            p = os.path.join(root, f)
            text = open(p, "rb").read()
            if f == "metrics.json":
                text = json.dumps({k: v for k, v in json.loads(text).items()
                                   if not skip.search(k)}, sort_keys=True)
            out[os.path.relpath(p, d)] = text
    return out
a, b = tree(sys.argv[1]), tree(sys.argv[2])
print(f"{len(a)} files under points/, {'identical' if a == b else 'DIFFERENT'} before/after; "
      f"after has frontend/: {os.path.exists(os.path.join(sys.argv[2], 'frontend'))}")
PY
python3 - "$W/times.txt" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    which, wall, cpu, runs = line.split()
    rows.setdefault(which, []).append((float(wall), float(cpu), float(runs)))
print("binary  n  wall[s]  cpu[s]  runs' runtime_s")
med = {w: [statistics.median(x[i] for x in v) for i in range(3)] for w, v in rows.items()}
for w in ("before", "after"):
    m = med[w]
    print(f"{w:6} {len(rows[w]):2} {m[0]:8.1f} {m[1]:7.1f} {m[2]:10.2f}")
b, a = med["before"], med["after"]
print(f"after/before wall {a[0] / b[0]:.3f}, cpu {a[1] / b[1]:.3f}, runs' runtime_s {a[2] / b[2]:.3f}")
PY
