#!/usr/bin/env python3
"""Per-solve wall time of the posegraph window mode over mission time, from the
window_solves.csv of repeated runs (the same solves in the same order): per
solve the median over the repeats, then the median of each 15-minute bin,
one line per mode. Prints, per mode, the median solve time in the first and
the last hour, and the least-squares slope of the binned medians (ms per
hour of mission). Standard library only.
Usage: plot_window_solves.py out.svg LABEL=RUN1/window_solves.csv,RUN2/... [LABEL=...]"""
import csv
import statistics
import sys

colours = ["#1f77b4", "#d62728", "#2ca02c", "#888888"]
series = []
for arg in sys.argv[2:]:
    label, paths = arg.split("=", 1)
    runs = [list(csv.DictReader(open(p))) for p in paths.split(",")]
    n = min(len(r) for r in runs)
    t = [float(runs[0][i]["t_s"]) / 3600 for i in range(n)]
    ms = [statistics.median(float(r[i]["solve_s"]) * 1e3 for r in runs) for i in range(n)]
    bins = {}
    for ti, v in zip(t, ms):
        bins.setdefault(int(ti * 4), []).append(v)
    pts = [((k + 0.5) / 4, statistics.median(v)) for k, v in sorted(bins.items())]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    mx, my = statistics.mean(xs), statistics.mean(ys)
    slope = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x in xs)
    first = statistics.median(v for ti, v in zip(t, ms) if ti < 1)
    last = statistics.median(v for ti, v in zip(t, ms) if ti >= t[-1] - 1)
    print(f"{label}: {n} solves, {len(runs)} repeats; median solve {first:.3f} ms in the first hour, "
          f"{last:.3f} ms in the last; slope {slope:+.4f} ms/h; max bin {max(ys):.3f} ms")
    series.append((label, pts))

hi = max(y for _, pts in series for _, y in pts) * 1.1
tmax = max(x for _, pts in series for x, _ in pts) + 0.125
W, H, L, R, T, B = 720, 400, 70, 20, 30, 60
def px(x): return L + (W - L - R) * x / tmax
def py(v): return T + (H - T - B) * (hi - v) / hi
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="18" text-anchor="middle" font-size="14">posegraph window mode: wall time per window solve over the 11-hour survey</text>']
for k in range(6):
    v = hi * k / 5
    out.append(f'<line x1="{L}" x2="{W-R}" y1="{py(v):.1f}" y2="{py(v):.1f}" stroke="#eee"/>')
    out.append(f'<text x="{L-6}" y="{py(v)+4:.1f}" text-anchor="end">{v:.2f}</text>')
for h in range(0, int(tmax) + 1):
    out.append(f'<text x="{px(h):.1f}" y="{H-B+18}" text-anchor="middle">{h}</text>')
out.append(f'<text x="16" y="{(H-B+T)/2}" transform="rotate(-90 16 {(H-B+T)/2})" text-anchor="middle">ms per solve (median of 15 min)</text>')
out.append(f'<text x="{(W+L)/2}" y="{H-B+38}" text-anchor="middle">mission time, h</text>')
for j, (label, pts) in enumerate(series):
    c = colours[j % len(colours)]
    path = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in pts)
    out.append(f'<polyline points="{path}" fill="none" stroke="{c}" stroke-width="2"/>')
    out.append(f'<line x1="{L + 10 + 300*j}" x2="{L + 30 + 300*j}" y1="{H-10}" y2="{H-10}" stroke="{c}" stroke-width="2"/>'
               f'<text x="{L + 36 + 300*j}" y="{H-6}">{label}</text>')
out.append("</svg>")
open(sys.argv[1], "w").write("\n".join(out) + "\n")
