#!/usr/bin/python3
"""Tables and figures of the scaling study (docs/scaling.md) from scripts/scaling_study.sh's output.

Usage: /usr/bin/python3 scripts/plot_scaling.py OUT OUTDIR
OUT holds one `r2r study` output per N (OUT/n<N>/manifest.txt, from suites/scaling-n<N>.toml).
Writes OUTDIR/scaling_study.csv (one row per run), OUTDIR/scaling_compute.png (log-log median step
time vs N with the fitted growth exponent per controller), OUTDIR/scaling_quality.png (convergence
time, max deviation, IAE and time outside the band vs N) and OUTDIR/scaling_tables.md.
"""
import csv
import glob
import math
import os
import re
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EVENTS = ("tension-step", "speed-ramp")
FIELDS = ["controller", "n", "event", "line_seed", "seed", "diverged", "conv_s", "maxdev_pct", "iae", "rms",
          "outside_s", "effort_max", "unsettled", "steps", "step_mean_ms", "step_median_ms", "step_p99_ms",
          "step_max_ms", "misses", "non_ok", "max_abs_dev", "torque_tv", "du_max", "torque_limit_steps"]


def read_manifest(path):
    """Run lines of an r2r study manifest (src/study/manifest.cpp: run_fields order)."""
    rows = []
    for line in open(path):
        t = line.rstrip("\n").split("\t")
        if t[0] != "run":
            continue
        m = re.match(r"line-n(\d+)-(tension-step|speed-ramp)-seed(\d+)$", t[1])
        if not m:
            continue
        v = [float(x) for x in t[3:26]]
        seed, div, _et, _band, _dt, _win, conv, dev, iae, rms, out, _erms, emax, uns, steps, mean, med, p99, mx, _dl, miss, _mf, nonok = v
        # manifest version 2: the torque activity (docs/metrics.md), after the compute-time fields
        mad, tv, dmax, lim = [float(x) for x in t[26:30]]
        rows.append(dict(controller=t[2], n=int(m.group(1)), event=m.group(2), line_seed=int(m.group(3)), seed=int(seed),
                         diverged=int(div), conv_s=conv, maxdev_pct=dev, iae=iae, rms=rms, outside_s=out,
                         effort_max=emax, unsettled=int(uns), steps=int(steps), step_mean_ms=1e3 * mean,
                         step_median_ms=1e3 * med, step_p99_ms=1e3 * p99, step_max_ms=1e3 * mx, misses=int(miss),
                         non_ok=int(nonok), max_abs_dev=mad, torque_tv=tv, du_max=dmax, torque_limit_steps=lim))
    return rows


def mean(rs, key):
    v = [float(r[key]) for r in rs if not math.isnan(float(r[key]))]
    return sum(v) / len(v) if v else float("nan")


def fit(pts):
    xs = [math.log(n) for n, _ in pts]
    ys = [math.log(t) for _, t in pts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else float("nan")


def main(src, outdir):
    rows = []
    for p in sorted(glob.glob(os.path.join(src, "n*", "manifest.txt"))):
        rows += read_manifest(p)
    if not rows:
        sys.exit(f"plot_scaling.py: no manifests under {src}/n*/")
    with open(os.path.join(outdir, "scaling_study.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["controller"], r["n"], r["event"], r["line_seed"])):
            w.writerow(r)
    agg = defaultdict(list)
    for r in rows:
        agg[(r["controller"], r["n"], r["event"])].append(r)
    order = ["pi", "lmpc_dense", "lmpc_sparse", "lmpc_l1_sparse", "mppi", "mppi_l1"]
    ctrls = [c for c in order if any(k[0] == c for k in agg)] + sorted({k[0] for k in agg} - set(order))
    ns = sorted({k[1] for k in agg})
    lines = ["Means over the lines (one run each); conv. = average convergence time over the spans (2.5 s = not",
             "converged), max dev. = average over the spans of the maximum deviation after the event, outside =",
             "average time outside the band; step times are wall clock on the 2-core machine of the run.", ""]
    for ev in EVENTS:
        lines += [f"### {ev}", "", "| controller | N | runs | conv. [s] | max dev. [%] | IAE [N s] | outside [s] | diverged | "
                  "step median [ms] | step p99 [ms] | misses/run | torque TV [N m] | du max [N m] | at limit [steps] |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in ctrls:
            for n in ns:
                rs = agg.get((c, n, ev))
                if not rs:
                    continue
                lines.append(f"| {c} | {n} | {len(rs)} | {mean(rs, 'conv_s'):.2f} | {mean(rs, 'maxdev_pct'):.2f} | "
                             f"{mean(rs, 'iae'):.2f} | {mean(rs, 'outside_s'):.2f} | {sum(r['diverged'] for r in rs)} | "
                             f"{mean(rs, 'step_median_ms'):.3g} | {mean(rs, 'step_p99_ms'):.3g} | {mean(rs, 'misses'):.1f} | "
                             f"{mean(rs, 'torque_tv'):.1f} | {mean(rs, 'du_max'):.2f} | {mean(rs, 'torque_limit_steps'):.1f} |")
        lines.append("")
    lines += ["Fitted growth exponent of the median step time, t ~ N^p (least squares on log-log, both events):", "",
              "| controller | p | N range | median at smallest N [ms] | median at largest N [ms] |", "|---|---|---|---|---|"]
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for c in ctrls:
        byn = {n: mean([r for ev in EVENTS for r in agg.get((c, n, ev), [])], "step_median_ms") for n in ns
               if any((c, n, ev) in agg for ev in EVENTS)}
        pts = [(n, t) for n, t in sorted(byn.items()) if t > 0 and not math.isnan(t)]
        if len(pts) < 2:
            continue
        p = fit(pts)
        lines.append(f"| {c} | {p:.2f} | {pts[0][0]}-{pts[-1][0]} | {pts[0][1]:.3g} | {pts[-1][1]:.3g} |")
        ax.loglog([n for n, _ in pts], [t for _, t in pts], "o-", label=f"{c} (p = {p:.2f})")
    # MPPI at a fixed K (r2r bench, OUT/mppi_fixed_k.csv: label,n,median_ms), if measured: the
    # study sizes K to the period, so its own MPPI rows are flat by construction.
    fixed = os.path.join(src, "mppi_fixed_k.csv")
    if os.path.exists(fixed):
        series = defaultdict(list)
        for r in csv.DictReader(open(fixed)):
            series[r["label"]].append((int(r["n"]), float(r["median_ms"])))
        for label, pts in sorted(series.items()):
            pts.sort()
            p = fit(pts)
            lines.append(f"| {label} | {p:.2f} | {pts[0][0]}-{pts[-1][0]} | {pts[0][1]:.3g} | {pts[-1][1]:.3g} |")
            ax.loglog([n for n, _ in pts], [t for _, t in pts], "s--", label=f"{label} (p = {p:.2f})")
    ax.axhline(10.0, color="k", ls="--", lw=0.8, label="10 ms period")
    ax.set_xlabel("spans N")
    ax.set_ylabel("median step time [ms] (wall, 2-core machine)")
    ax.set_title("Compute per control step vs line size", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "scaling_compute.png"), dpi=120)
    keys = (("conv_s", "avg. convergence time [s]"), ("maxdev_pct", "max deviation [%]"),
            ("iae", "IAE [N s]"), ("outside_s", "time outside band [s]"))
    fig, axs = plt.subplots(2, 4, figsize=(15, 6.5))
    for row, ev in enumerate(EVENTS):
        for k, (key, lab) in enumerate(keys):
            a = axs[row][k]
            for c in ctrls:
                xn = [n for n in ns if (c, n, ev) in agg]
                a.semilogx(xn, [mean(agg[(c, n, ev)], key) for n in xn], "o-", label=c)
            a.set_xlabel("spans N")
            a.set_ylabel(lab)
            a.set_title(ev, fontsize=9)
            if key == "maxdev_pct":
                a.set_yscale("log")
    axs[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(outdir, "scaling_quality.png"), dpi=110)
    open(os.path.join(outdir, "scaling_tables.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
