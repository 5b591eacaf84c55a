#!/usr/bin/env python3
"""Summary of tools/bench/iceberg_benchmarks.sh: per overlay, the median,
10-90 % range and worst value of each iceberg metric over the seeds, the
ratios of the done-when targets (ice-velocity RMSE / drift speed,
yaw-rate RMSE / true rate, keel registration error / the earth-fixed map's
of fused-dr, and / rbpf-grid's), and how
often the stationary berg's 95 % spread covers zero drift.
Usage: iceberg_summary.py WORKDIR"""
import json
import os
import sys


def quantile(v, q):
    v = sorted(v)
    if not v:
        return float("nan")
    k = (len(v) - 1) * q
    i = int(k)
    j = min(i + 1, len(v) - 1)
    return v[i] + (v[j] - v[i]) * (k - i)


def row(name, v, worst_is_max=True):
    worst = max(v) if worst_is_max else min(v)
    print("  %-44s median %8.4f  10-90%% [%8.4f, %8.4f]  worst %8.4f  (n=%d)"
          % (name, quantile(v, 0.5), quantile(v, 0.1), quantile(v, 0.9),
             worst, len(v)))


def main():
    w = sys.argv[1]
    for overlay in ("stationary", "drift", "drift-rotate"):
        base = os.path.join(w, overlay)
        if not os.path.isdir(base):
            continue
        runs, fused = [], []
        for s in sorted(os.listdir(base)):
            ice = os.path.join(base, s, "iceberg", "metrics.json")
            grid = os.path.join(base, s, "rbpf-grid", "metrics.json")
            fdr = os.path.join(base, s, "fused-dr", "metrics.json")
            if all(os.path.exists(f) for f in (ice, grid, fdr)):
                runs.append((json.load(open(ice)), json.load(open(grid))))
                fused.append(json.load(open(fdr)))
        print("%s (%d realisations)" % (overlay, len(runs)))
        get = lambda k: [m[k] for m, _ in runs if k in m]
        for k in ("ice_velocity_rmse_mps", "ice_drift_speed_mean_mps",
                  "ice_yaw_rate_rmse_degph", "ice_yaw_rate_mean_abs_degph",
                  "keel_registration_error_m",
                  "keel_registration_error_earth_m", "ice_frame_ate_rmse_m",
                  "ate_rmse_m", "nees_mean", "runtime_s"):
            row(k, get(k))
        row("fused-dr registration_error_m (earth-fixed map)",
            [f["registration_error_m"] for f in fused])
        row("fused-dr ate_rmse_m", [f["ate_rmse_m"] for f in fused])
        row("keel / fused-dr registration error",
            [m["keel_registration_error_m"] / f["registration_error_m"]
             for (m, _), f in zip(runs, fused)])
        row("rbpf-grid ate_rmse_m", [g["ate_rmse_m"] for _, g in runs])
        row("rbpf-grid registration_error_m",
            [g["registration_error_m"] for _, g in runs
             if "registration_error_m" in g])
        keel = [m["keel_registration_error_m"] / g["registration_error_m"]
                for m, g in runs if "keel_registration_error_m" in m
                and g.get("registration_error_m", 0) > 0]
        row("keel / rbpf-grid registration error", keel)
        if overlay == "stationary":
            row("ice_velocity_zero_covered_fraction",
                get("ice_velocity_zero_covered_fraction"), False)
            continue
        row("ice velocity RMSE / drift speed",
            [m["ice_velocity_rmse_mps"] / m["ice_drift_speed_mean_mps"]
             for m, _ in runs])
        if overlay == "drift-rotate":
            row("yaw-rate RMSE / true rate",
                [m["ice_yaw_rate_rmse_degph"] /
                 m["ice_yaw_rate_mean_abs_degph"] for m, _ in runs])


main()
