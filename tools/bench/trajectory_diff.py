#!/usr/bin/env python3
"""RMS and maximum position difference between two TUM trajectories at their
common timestamps (docs/BENCHMARKS.md, Victoria Park), and the difference of
their last common poses; with --at, also the difference at each of the
given times (s, comma-separated).

Usage: trajectory_diff.py A.tum B.tum [--at T1,T2,...]   (stdlib only)
"""
import math
import sys


def load(path):
    poses = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        f = [float(v) for v in line.split()]
        poses[round(f[0], 3)] = (f[1], f[2])
    return poses


if __name__ == "__main__":
    if len(sys.argv) not in (3, 5) or (len(sys.argv) == 5 and sys.argv[3] != "--at"):
        sys.exit(__doc__)
    a, b = load(sys.argv[1]), load(sys.argv[2])
    common = sorted(set(a) & set(b))
    if not common:
        sys.exit("trajectory_diff.py: no common timestamps")
    d = [math.hypot(a[t][0] - b[t][0], a[t][1] - b[t][1]) for t in common]
    rms = math.sqrt(sum(v * v for v in d) / len(d))
    print(f"{len(common)} common poses: RMS {rms:.2f} m, max {max(d):.2f} m, "
          f"last {d[-1]:.2f} m")
    if len(sys.argv) == 5:
        out = []
        for v in sys.argv[4].split(","):
            try:
                t = round(float(v), 3)
            except ValueError:
                sys.exit(f"trajectory_diff.py: --at: '{v}' is not a time")
            if t not in a or t not in b:
                sys.exit(f"trajectory_diff.py: --at: no pose at {v} s in both")
            out.append(f"{v} s: {math.hypot(a[t][0] - b[t][0], a[t][1] - b[t][1]):.1f} m")
        print(", ".join(out))
