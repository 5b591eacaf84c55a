#!/usr/bin/env python3
"""A large noisy pose graph with known noise, g2o edges only (the chordal
initialisation ignores vertices; the reader chains the odometry).

A seeded random walk on a square (2-D) or cubic (3-D) grid of unit cells:
one cell ahead per step, turning with probability 0.3 (2-D: +-90 deg yaw;
3-D: +-90 deg about a random body axis) or at the border, a loop closure
to the latest earlier pose in the same cell (|i - j| > 1). Every edge's
measurement is the true relative pose times Exp(noise), translation noise
sigma_t per axis and rotation noise sigma_r per axis (rad), information
diag(1/sigma_t^2, 1/sigma_r^2): g2o's EDGE_SE2 [x, y, theta] and
EDGE_SE3:QUAT [t, q_vec] (for small angles q_vec = theta / 2: sigma
sigma_r / 2, information 4 / sigma_r^2).

Usage: noisy_grid_graph.py --dim 2|3 --poses N [--side S] [--sigma-t M]
       [--sigma-r RAD] [--seed K] OUT.g2o
"""
import argparse
import math
import random
import sys



def mul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def tr(A):
    return [[A[j][i] for j in range(3)] for i in range(3)]


def apply(A, v):
    return [sum(A[i][k] * v[k] for k in range(3)) for i in range(3)]


def eye():
    return [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]


def rot_exp(w):
    th = math.sqrt(sum(x * x for x in w))
    K = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    a = math.sin(th) / th if th > 1e-12 else 1.0
    b = (1 - math.cos(th)) / th**2 if th > 1e-12 else 0.5
    KK = mul(K, K)
    return [[(1.0 if i == j else 0.0) + a * K[i][j] + b * KK[i][j] for j in range(3)] for i in range(3)]


def quat(R):
    # (x, y, z, w) with w >= 0.
    t = R[0][0] + R[1][1] + R[2][2]
    if t > 0:
        s = math.sqrt(t + 1) * 2
        q = [(R[2][1] - R[1][2]) / s, (R[0][2] - R[2][0]) / s, (R[1][0] - R[0][1]) / s, s / 4]
    else:
        i = max(range(3), key=lambda k: R[k][k])
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1 + R[i][i] - R[j][j] - R[k][k]) * 2
        q = [0.0, 0.0, 0.0, (R[k][j] - R[j][k]) / s]
        q[i] = s / 4
        q[j] = (R[j][i] + R[i][j]) / s
        q[k] = (R[k][i] + R[i][k]) / s
    if q[3] < 0:
        q = [-v for v in q]
    return q


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), required=True)
    ap.add_argument("--poses", type=int, required=True)
    ap.add_argument("--side", type=int, default=0, help="grid side in cells (0: sqrt(N)/2 in 2-D, N^(1/3)/1.5 in 3-D)")
    ap.add_argument("--sigma-t", type=float, default=0.1)
    ap.add_argument("--sigma-r", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("out")
    a = ap.parse_args()
    if a.poses < 2 or a.sigma_t <= 0 or a.sigma_r <= 0:
        sys.exit("noisy_grid_graph.py: --poses must be >= 2, --sigma-t and --sigma-r > 0")
    rng = random.Random(a.seed)
    d = a.dim
    side = a.side or max(4, int(math.sqrt(a.poses) / 2) if d == 2 else int(round(a.poses ** (1 / 3) / 1.5)))
    # The true poses: position on the grid, rotation a product of quarter turns.
    R = eye()
    p = [float(side // 2)] * 3 if d == 3 else [float(side // 2), float(side // 2), 0.0]
    truth = []

    def turn(axis, sign):
        w = [0.0, 0.0, 0.0]
        w[axis] = sign * math.pi / 2
        return [[float(round(v)) for v in row] for row in rot_exp(w)]

    def inside(q):
        return all(0 <= q[k] < side for k in range(d))

    for _ in range(a.poses):
        truth.append((R, p))
        if rng.random() < 0.3:
            axis = 2 if d == 2 else rng.randrange(3)
            R = mul(R, turn(axis, rng.choice((-1, 1))))
        tries = 0
        ahead = lambda: [p[k] + R[k][0] for k in range(3)]
        while not inside(ahead()):
            axis = 2 if d == 2 else rng.randrange(3)
            R = mul(R, turn(axis, 1))
            tries += 1
            if tries > 64:
                sys.exit("noisy_grid_graph.py: walk stuck (side too small)")
        p = ahead()
    latest = {}
    lines = []

    def edge(i, j):
        Ri, pi = truth[i]
        Rj, pj = truth[j]
        Rrel = mul(tr(Ri), Rj)
        trel = apply(tr(Ri), [pj[k] - pi[k] for k in range(3)])
        if d == 2:
            nt = [rng.gauss(0, a.sigma_t), rng.gauss(0, a.sigma_t), 0.0]
            nr = [0.0, 0.0, rng.gauss(0, a.sigma_r)]
        else:
            nt = [rng.gauss(0, a.sigma_t) for _ in range(3)]
            nr = [rng.gauss(0, a.sigma_r) for _ in range(3)]
        Rm = mul(Rrel, rot_exp(nr))
        tm = [trel[k] + apply(Rrel, nt)[k] for k in range(3)]
        it, ir = 1 / a.sigma_t**2, 1 / a.sigma_r**2
        if d == 2:
            th = math.atan2(Rm[1][0], Rm[0][0])
            lines.append(f"EDGE_SE2 {i} {j} {tm[0]:.9g} {tm[1]:.9g} {th:.9g} {it:.9g} 0 0 {it:.9g} 0 {ir:.9g}")
        else:
            q = quat(Rm)
            info = [it, 0, 0, 0, 0, 0, it, 0, 0, 0, 0, it, 0, 0, 0, 4 * ir, 0, 0, 4 * ir, 0, 4 * ir]
            lines.append(f"EDGE_SE3:QUAT {i} {j} " + " ".join(f"{v:.9g}" for v in tm + q + info))

    for k in range(a.poses):
        if k > 0:
            edge(k - 1, k)
        cell = tuple(int(round(v)) for v in truth[k][1])
        if cell in latest and k - latest[cell] > 1:
            edge(latest[cell], k)
        latest[cell] = k
    with open(a.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"{a.out}: {a.poses} poses, {len(lines)} edges ({len(lines) - a.poses + 1} loop closures), side {side}")


if __name__ == "__main__":
    main()
