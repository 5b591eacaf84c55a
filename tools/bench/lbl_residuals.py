#!/usr/bin/env python3
"""LBL range residuals at the reference poses of an imported dataset
(docs/BENCHMARKS.md, GOATS): per-beacon median residual |p_ref - b| - r, and
the common beacon shift that minimises the median absolute residual (grid
search over +-6 m in 0.25 m steps).

Usage: lbl_residuals.py DATASET_DIR   (stdlib only; reads dataset.yaml's
beacons, lbl.csv and groundtruth.tum)
"""
import bisect
import csv
import math
import re
import sys


def main(d):
    beacons = {}
    text = open(f"{d}/dataset.yaml").read()
    for m in re.finditer(r"- id: (\d+)\s+position_m: \[([-\d.e]+), ([-\d.e]+)", text):
        beacons[int(m.group(1))] = (float(m.group(2)), float(m.group(3)))
    ref = {}
    for line in open(f"{d}/groundtruth.tum"):
        if line.startswith("#") or not line.strip():
            continue
        f = line.split()
        ref[float(f[0])] = (float(f[1]), float(f[2]))
    ts = sorted(ref)
    data = []
    for r in csv.DictReader(open(f"{d}/lbl.csv")):
        t = float(r["t_s"])
        k = min(bisect.bisect_left(ts, t), len(ts) - 1)
        if abs(ts[k] - t) <= 0.6:
            data.append((ref[ts[k]], int(r["beacon_id"]), float(r["range_m"])))
    median = lambda v: sorted(v)[len(v) // 2]

    def residuals(shift):
        return [math.hypot(p[0] - beacons[b][0] - shift[0], p[1] - beacons[b][1] - shift[1]) - r for p, b, r in data]

    best = min(((median([abs(x) for x in residuals((i * 0.25, j * 0.25))]), (i * 0.25, j * 0.25))
                for i in range(-24, 25) for j in range(-24, 25)))
    print(f"{len(data)} ranges at reference poses")
    for shift in ((0.0, 0.0), best[1]):
        res = residuals(shift)
        per = {b: median([x for x, (_, bb, _) in zip(res, data) if bb == b]) for b in sorted(beacons)}
        print(f"beacon shift {shift}: median |residual| {median([abs(x) for x in res]):.2f} m, per-beacon medians "
              + ", ".join(f"{b}: {v:+.2f}" for b, v in per.items()))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
