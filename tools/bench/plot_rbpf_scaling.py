#!/usr/bin/env python3
"""Plots rbpf_benchmarks.sh's rbpf-grid scaling like Barkby et al. 2012 Fig. 9:
runtime and peak memory against mission length (N = 640: the 5-, 10- and
20-line surveys, run-L5, run-L10, run-11h) and peak memory and runtime
against the particle count N (the 1-hour survey's sweep, particles/);
rbpf-traj beside it where its runs are there (particles-traj/, the 1-hour
survey's N = 640 and run-traj-11h against mission length, dashed).
Standard library only.
Usage: plot_rbpf_scaling.py WORKDIR out.svg"""
import csv
import json
import os
import sys

w = sys.argv[1]
hours, runtime_h, rss_h, map_h = [], [], [], []
for d in ("run-L5", "run-L10", "run-11h"):
    m = json.load(open(os.path.join(w, d, "metrics.json")))
    hours.append(m["pings"] / 3600.0)  # 1 Hz multibeam
    runtime_h.append(m["runtime_s"])
    rss_h.append(m["peak_rss_mb"])
    map_h.append(m["map_peak_mb"])
by_n = {}
for r in csv.reader(open(os.path.join(w, "particles", "summary.csv"))):
    if len(r) > 4 and r[2] == "rbpf-grid" and r[3] in ("runtime_s", "peak_rss_mb"):
        by_n.setdefault(int(r[1]), {})[r[3]] = float(r[4])
ns = sorted(by_n)
# rbpf-traj: the 1-hour sweep and the 11-hour run (optional).
traj_n = {}
traj_csv = os.path.join(w, "particles-traj", "summary.csv")
if os.path.exists(traj_csv):
    for r in csv.reader(open(traj_csv)):
        if len(r) > 4 and r[2] == "rbpf-traj" and r[3] in ("runtime_s", "peak_rss_mb", "pings"):
            traj_n.setdefault(int(r[1]), {})[r[3]] = float(r[4])
tns = sorted(traj_n)
traj_h = []  # (hours, runtime, peak RSS)
if 640 in traj_n and "pings" in traj_n[640]:
    traj_h.append((traj_n[640]["pings"] / 3600.0, traj_n[640]["runtime_s"], traj_n[640]["peak_rss_mb"]))
if os.path.exists(os.path.join(w, "run-traj-11h", "metrics.json")):
    m = json.load(open(os.path.join(w, "run-traj-11h", "metrics.json")))
    traj_h.append((m["pings"] / 3600.0, m["runtime_s"], m["peak_rss_mb"]))

W, H, PW, L, T, B = 1000, 380, 360, 70, 40, 55
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>']


def panel(x0, title, xlabel, xs, series, xticks, xfmt):
    """series: (label, colour, values, axis 'l' or 'r', axis label[, own xs
    (dashed)])."""
    series = [s if len(s) > 5 else s + (None,) for s in series]
    series = [s for s in series if s[2]]
    left = [s for s in series if s[3] == "l"]
    right = [s for s in series if s[3] == "r"]
    xlo, xhi = min(xs + xticks), max(xs + xticks)

    def x(v):
        return x0 + PW * (v - xlo) / (xhi - xlo)

    def scale(group):
        hi = max(v for s in group for v in s[2]) * 1.1
        return lambda v: T + (H - T - B) * (1 - v / hi), hi

    out.append(f'<text x="{x0 + PW / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>')
    out.append(f'<rect x="{x0}" y="{T}" width="{PW}" height="{H - T - B}" fill="none" stroke="#999"/>')
    for t in xticks:
        out.append(f'<text x="{x(t):.1f}" y="{H - B + 16}" text-anchor="middle">{xfmt(t)}</text>')
    out.append(f'<text x="{x0 + PW / 2}" y="{H - 12}" text-anchor="middle">{xlabel}</text>')
    for group, side in ((left, "l"), (right, "r")):
        if not group:
            continue
        y, hi = scale(group)
        for k in range(6):
            v = hi * k / 5
            tx = x0 - 6 if side == "l" else x0 + PW + 6
            anchor = "end" if side == "l" else "start"
            out.append(f'<text x="{tx}" y="{y(v) + 4:.1f}" text-anchor="{anchor}" fill="{group[0][1]}">{v:.0f}</text>')
        ax = x0 - 48 if side == "l" else x0 + PW + 48
        out.append(f'<text transform="translate({ax},{(H - B + T) / 2}) rotate(-90)" text-anchor="middle" '
                   f'fill="{group[0][1]}">{group[0][4]}</text>')
        for label, colour, vals, _, _, own in group:
            sx = own if own is not None else xs
            dash = ' stroke-dasharray="6,3"' if own is not None else ""
            pts = " ".join(f"{x(a):.1f},{y(v):.1f}" for a, v in zip(sx, vals))
            out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="2"{dash}/>')
            for a, v in zip(sx, vals):
                out.append(f'<circle cx="{x(a):.1f}" cy="{y(v):.1f}" r="3" fill="{colour}"/>')
    ly = T + 14
    for label, colour, _, _, _, own in series:
        dash = ' stroke-dasharray="6,3"' if own is not None else ""
        out.append(f'<line x1="{x0 + 10}" x2="{x0 + 30}" y1="{ly - 4}" y2="{ly - 4}" stroke="{colour}" stroke-width="2"{dash}/>')
        out.append(f'<text x="{x0 + 36}" y="{ly}">{label}</text>')
        ly += 16


th = [h for h, _, _ in traj_h]
panel(L, "N = 640: against mission length", "mission [h]", hours,
      [("rbpf-grid runtime [s]", "#1f77b4", runtime_h, "l", "runtime [s]"),
       ("rbpf-grid process peak RSS [MB]", "#d62728", rss_h, "r", "memory [MB]"),
       ("rbpf-grid map peak [MB]", "#ff9896", map_h, "r", "memory [MB]"),
       ("rbpf-traj runtime [s]", "#17becf", [t for _, t, _ in traj_h], "l", "runtime [s]", th),
       ("rbpf-traj process peak RSS [MB]", "#9467bd", [r for _, _, r in traj_h], "r", "memory [MB]", th)],
      [0, 4, 8, 12], lambda t: f"{t:g}")
panel(L + PW + 140, "1-hour survey: against N", "particles N", ns,
      [("rbpf-grid runtime [s]", "#1f77b4", [by_n[n]["runtime_s"] for n in ns], "l", "runtime [s]"),
       ("rbpf-grid process peak RSS [MB]", "#d62728", [by_n[n]["peak_rss_mb"] for n in ns], "r", "memory [MB]"),
       ("rbpf-traj runtime [s]", "#17becf", [traj_n[n]["runtime_s"] for n in tns], "l", "runtime [s]", tns),
       ("rbpf-traj process peak RSS [MB]", "#9467bd", [traj_n[n]["peak_rss_mb"] for n in tns], "r", "memory [MB]", tns)],
      [0, 160, 320, 480, 640], lambda t: f"{t:g}")
out.append("</svg>")
open(sys.argv[2], "w").write("\n".join(out) + "\n")
