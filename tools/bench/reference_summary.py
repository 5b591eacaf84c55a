#!/usr/bin/env python3
"""Summarises reference_scenarios.sh's runs.csv: per scenario and navigation
preset, the median, the range and the worst over dataset seeds of dead
reckoning's drift (% of distance travelled), the ATE and the map registration
error (Barkby et al. 2012 §3.8) of dr, fused-dr and the ground truth, and
draws each preset's measured DR drift rate against its error budget (log-log,
one point per seed, the line drift = budget). Standard library only.
Usage: reference_summary.py runs.csv out.svg"""
import csv
import math
import statistics as st
import sys

rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:
    for k in r:
        if k not in ("scenario", "preset", "backend"):
            r[k] = float(r[k])
scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
presets = [p for p in ["white", "fog", "ahrs", "compass"] if any(r["preset"] == p for r in rows)]


def pick(sc, pr, backend, key):
    got = sorted((r["seed"], r[key]) for r in rows
                 if r["scenario"] == sc and r["preset"] == pr and r["backend"] == backend)
    return [v for _, v in got]


def fmt(v, worst="max", digits=3):
    v = [x for x in v if not math.isnan(x)]
    if not v:
        return "–"
    w = max(v) if worst == "max" else min(v)
    return f"{st.median(v):.{digits}f} ({min(v):.{digits}f}–{max(v):.{digits}f}; worst {w:.{digits}f})"


for sc in scenarios:
    print(f"\n### {sc}: median (min–max; worst) over {len(pick(sc, presets[0], 'dr', 'seed'))} dataset seeds\n")
    print("| preset | budget | dr drift, % of distance | dr ATE | fused-dr ATE | dr registration | fused-dr registration | ground-truth registration | truth ÷ dr registration |")
    print("|---|---|---|---|---|---|---|---|---|")
    for pr in presets:
        budget = pick(sc, pr, "dr", "budget_pct")
        ratio = [g / d for g, d in zip(pick(sc, pr, "groundtruth", "registration_error_m"),
                                       pick(sc, pr, "dr", "registration_error_m"))]
        print(f"| {pr} | {st.median(budget):.3f} % | {fmt(pick(sc, pr, 'dr', 'final_drift_pct'))} "
              f"| {fmt(pick(sc, pr, 'dr', 'ate_rmse_m'), digits=2)} m | {fmt(pick(sc, pr, 'fused-dr', 'ate_rmse_m'), digits=2)} m "
              f"| {fmt(pick(sc, pr, 'dr', 'registration_error_m'))} m | {fmt(pick(sc, pr, 'fused-dr', 'registration_error_m'))} m "
              f"| {fmt(pick(sc, pr, 'groundtruth', 'registration_error_m'))} m | {fmt(ratio, digits=2)} |")

# The plot: measured DR drift rate against the budget.
colours = {"white": "#888888", "fog": "#2ca02c", "ahrs": "#1f77b4", "compass": "#d62728"}
marks = {scenarios[0]: "circle", **({scenarios[1]: "square"} if len(scenarios) > 1 else {})}
pts = [(r["budget_pct"], r["final_drift_pct"], r["preset"], r["scenario"]) for r in rows
       if r["backend"] == "dr" and r["budget_pct"] > 0 and r["final_drift_pct"] > 0]
if not pts:
    sys.exit(0)
vals = [p[0] for p in pts] + [p[1] for p in pts]
lo = 10 ** math.floor(math.log10(min(vals)))
hi = 10 ** math.ceil(math.log10(max(vals)))
W, H, L, R, T, B = 640, 480, 70, 20, 40, 70


def sx(v): return L + (W - L - R) * (math.log10(v) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))


def sy(v): return T + (H - T - B) * (math.log10(hi) - math.log10(v)) / (math.log10(hi) - math.log10(lo))


out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="20" text-anchor="middle" font-size="14">Dead-reckoning drift against the error budget, per seed</text>']
d = lo
while d <= hi * 1.0001:
    for f in (1, 2, 5):
        v = d * f
        if v > hi * 1.0001:
            break
        out.append(f'<line x1="{sx(v):.1f}" x2="{sx(v):.1f}" y1="{T}" y2="{H-B}" stroke="#eee"/>')
        out.append(f'<line x1="{L}" x2="{W-R}" y1="{sy(v):.1f}" y2="{sy(v):.1f}" stroke="#eee"/>')
        out.append(f'<text x="{sx(v):.1f}" y="{H-B+16}" text-anchor="middle">{v:g}</text>')
        out.append(f'<text x="{L-6}" y="{sy(v)+4:.1f}" text-anchor="end">{v:g}</text>')
    d *= 10
out.append(f'<line x1="{sx(lo):.1f}" y1="{sy(lo):.1f}" x2="{sx(hi):.1f}" y2="{sy(hi):.1f}" stroke="black" stroke-dasharray="5,4"/>')
out.append(f'<text x="{sx(hi)-6:.1f}" y="{sy(hi)+16:.1f}" text-anchor="end">drift = budget</text>')
for b, m, pr, sc in pts:
    x, y = sx(b), sy(m)
    c = colours.get(pr, "black")
    if marks.get(sc) == "square":
        out.append(f'<rect x="{x-3.5:.1f}" y="{y-3.5:.1f}" width="7" height="7" fill="none" stroke="{c}" stroke-width="1.5"/>')
    else:
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3.5" fill="{c}" fill-opacity="0.7"/>')
out.append(f'<text x="{(W+L)/2}" y="{H-B+36}" text-anchor="middle">straight-line error budget, % of distance travelled</text>')
out.append(f'<text x="16" y="{(H-B+T)/2}" transform="rotate(-90 16 {(H-B+T)/2})" text-anchor="middle">dr final drift, % of distance travelled</text>')
x = 20
for pr in [p for p in presets if any(q[2] == p for q in pts)]:
    out.append(f'<circle cx="{x+6}" cy="{H-14}" r="4" fill="{colours[pr]}"/><text x="{x+14}" y="{H-10}">nav-{pr}</text>')
    x += 105
for sc, mk in marks.items():
    shape = (f'<rect x="{x}" y="{H-18}" width="8" height="8" fill="none" stroke="black"/>' if mk == "square"
             else f'<circle cx="{x+4}" cy="{H-14}" r="4" fill="black"/>')
    out.append(f'{shape}<text x="{x+14}" y="{H-10}">{sc}</text>')
    x += 110
out.append("</svg>")
open(sys.argv[2], "w").write("\n".join(out) + "\n")
