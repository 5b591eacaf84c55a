#!/usr/bin/env python3
"""Chi-square of a planar trajectory under an imported dataset's noise model
(docs/BENCHMARKS.md, Victoria Park): the odometry terms (odometry2d.csv
increments against the trajectory's relative poses, diagonal of their
covariance) and the landmark terms (landmarks.csv sightings, each landmark's
position re-estimated as the mean of its sightings placed by the
trajectory; isotropic sighting covariance cxx).

Usage: trajectory_chi2.py DATASET_DIR TRAJECTORY.tum [...]   (stdlib only)
"""
import csv
import math
import sys


def load_tum(path):
    poses = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        f = [float(v) for v in line.split()]
        poses[round(f[0], 3)] = (f[1], f[2], 2 * math.atan2(f[6], f[7]))
    return poses


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def chi2(dataset, trajectory):
    T = load_tum(trajectory)
    odo = list(csv.DictReader(open(f"{dataset}/odometry2d.csv")))
    c_odo = 0.0
    for prev, o in zip(odo, odo[1:]):
        a, b = T.get(round(float(prev["t_s"]), 3)), T.get(round(float(o["t_s"]), 3))
        if a is None or b is None:
            continue
        dx, dy = b[0] - a[0], b[1] - a[1]
        c, s = math.cos(a[2]), math.sin(a[2])
        e = (c * dx + s * dy - float(o["dx_m"]), -s * dx + c * dy - float(o["dy_m"]),
             wrap(b[2] - a[2] - float(o["dyaw_rad"])))
        var = (float(o["cxx_m2"]), float(o["cyy_m2"]), float(o["cyawyaw_rad2"]))
        c_odo += sum(e[i] ** 2 / var[i] for i in range(3))
    seen = {}
    for l in csv.DictReader(open(f"{dataset}/landmarks.csv")):
        p = T.get(round(float(l["t_s"]), 3))
        if p is None:
            continue
        zx, zy = float(l["x_m"]), float(l["y_m"])
        w = (p[0] + math.cos(p[2]) * zx - math.sin(p[2]) * zy, p[1] + math.sin(p[2]) * zx + math.cos(p[2]) * zy)
        seen.setdefault(l["landmark_id"], []).append((w, float(l["cxx_m2"])))
    c_lm, n = 0.0, 0
    for v in seen.values():
        mx = sum(w[0] for w, _ in v) / len(v)
        my = sum(w[1] for w, _ in v) / len(v)
        c_lm += sum(((w[0] - mx) ** 2 + (w[1] - my) ** 2) / var for w, var in v)
        n += len(v)
    return c_odo, c_lm, len(odo), n


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    for t in sys.argv[2:]:
        c_odo, c_lm, n_odo, n_lm = chi2(sys.argv[1], t)
        print(f"{t}: odometry chi2 {c_odo:.4g} ({n_odo} increments, 3 dof each), "
              f"landmarks chi2 {c_lm:.4g} ({n_lm} sightings)")
