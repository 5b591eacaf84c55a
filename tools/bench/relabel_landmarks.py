#!/usr/bin/env python3
"""A copy of a dataset whose landmark ids are the associations an
`ekf-landmarks` run made (its associations.csv, `export_associations: true`),
so that a smoother can be run on the same associations (docs/BENCHMARKS.md,
Victoria Park). Every sighting of landmarks.csv must match the CSV's row of
the same index (time and body-frame position); sightings the EKF did not put
in a final landmark (landmark -1) are left out.

Usage: relabel_landmarks.py DATASET_DIR ASSOCIATIONS.csv OUT_DIR   (stdlib only)
"""
import csv
import os
import shutil
import sys


def fail(msg):
    sys.exit(f"relabel_landmarks.py: {msg}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    src, assoc_path, out = sys.argv[1:]
    lm_path = os.path.join(src, "landmarks.csv")
    with open(lm_path, newline="") as f:
        sightings = list(csv.DictReader(f))
    with open(assoc_path, newline="") as f:
        assoc = list(csv.DictReader(f))
    if len(sightings) != len(assoc):
        fail(f"{assoc_path}: {len(assoc)} rows for the {len(sightings)} "
             f"sightings of {lm_path}")
    rows = []
    for k, (s, a) in enumerate(zip(sightings, assoc)):
        try:
            same = (abs(float(s["t_s"]) - float(a["t_s"])) < 1e-3 and
                    abs(float(s["x_m"]) - float(a["x_body_m"])) < 1e-6 and
                    abs(float(s["y_m"]) - float(a["y_body_m"])) < 1e-6)
            landmark = int(a["landmark"])
        except (KeyError, ValueError) as e:
            fail(f"{assoc_path}:{k + 2}: bad field ({e})")
        if not same:
            fail(f"{assoc_path}:{k + 2}: does not match {lm_path}:{k + 2} "
                 "(time or position)")
        if landmark >= 0:
            rows.append(dict(s, landmark_id=str(landmark)))
    if os.path.exists(out):
        fail(f"{out} exists")
    os.makedirs(out)
    for name in os.listdir(src):
        if name != "landmarks.csv":
            shutil.copy(os.path.join(src, name), out)
    with open(os.path.join(out, "landmarks.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(sightings[0].keys()),
                           lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} of {len(sightings)} sightings, "
          f"{len({r['landmark_id'] for r in rows})} landmarks")
