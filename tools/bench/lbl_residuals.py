#!/usr/bin/env python3
"""LBL range residuals at the reference poses of an imported dataset
(docs/BENCHMARKS.md, GOATS): per-beacon median residual |p_ref - b| - r, and
the common beacon shift that minimises the median absolute residual (grid
search over +-6 m in 0.25 m steps). With odometry2d.csv, also which of the
reference and the odometry agrees better with the ranges locally: for two
ranges to one beacon at consecutive poses, the change in range against the
change the reference predicts, and against the change the odometry predicts
from the reference's first pose (median |.| per beacon; ranges with sigma s
alone give about 0.95 s for the difference of two).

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
    try:
        odo = {float(r["t_s"]): (float(r["dx_m"]), float(r["dy_m"])) for r in csv.DictReader(open(f"{d}/odometry2d.csv"))}
    except FileNotFoundError:
        return
    yaw = {}
    for line in open(f"{d}/groundtruth.tum"):
        if line.startswith("#") or not line.strip():
            continue
        f = [float(v) for v in line.split()]
        yaw[f[0]] = 2 * math.atan2(f[6], f[7])  # planar quaternion (0, 0, qz, qw)
    ranges = {}
    for r in csv.DictReader(open(f"{d}/lbl.csv")):
        ranges.setdefault(int(r["beacon_id"]), {})[float(r["t_s"])] = float(r["range_m"])
    index = {t: i for i, t in enumerate(ts)}
    dist = lambda p, b: math.hypot(p[0] - beacons[b][0], p[1] - beacons[b][1])
    print("range change between consecutive poses, median |measured - predicted|:")
    for b in sorted(ranges):
        by_ref, by_odo = [], []
        times = sorted(t for t in ranges[b] if t in index)
        for t0, t1 in zip(times, times[1:]):
            if index[t1] != index[t0] + 1 or t1 not in odo:
                continue
            p0, p1 = ref[t0], ref[t1]
            dx, dy = odo[t1]
            c, s_ = math.cos(yaw[t0]), math.sin(yaw[t0])
            q1 = (p0[0] + c * dx - s_ * dy, p0[1] + s_ * dx + c * dy)
            measured = ranges[b][t1] - ranges[b][t0]
            by_ref.append(abs(measured - (dist(p1, b) - dist(p0, b))))
            by_odo.append(abs(measured - (dist(q1, b) - dist(p0, b))))
        if by_ref:
            print(f"  beacon {b}: {len(by_ref)} pairs, reference {median(by_ref):.2f} m, odometry {median(by_odo):.2f} m")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
