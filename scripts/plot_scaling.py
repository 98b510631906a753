#!/usr/bin/python3
"""Tables and figures of the scaling study (docs/scaling.md) from scripts/scaling_study.sh's study.csv.

Usage: /usr/bin/python3 scripts/plot_scaling.py OUT/study.csv OUTDIR
Writes OUTDIR/scaling_compute.png (log-log median step time vs N with the fitted growth exponent per
controller), OUTDIR/scaling_quality.png (convergence time and max deviation vs N) and
OUTDIR/scaling_tables.md (means over seeds per controller, N and event).
"""
import csv
import math
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(path, outdir):
    rows = [r for r in csv.DictReader(open(path)) if r["status"] == "ok"]
    agg = defaultdict(list)
    for r in rows:
        agg[(r["controller"], int(r["n"]), r["event"])].append(r)
    ctrls = sorted({k[0] for k in agg})
    ns = sorted({k[1] for k in agg})

    def mean(rs, key):
        v = [float(r[key]) for r in rs if r[key] not in ("", "nan")]
        return sum(v) / len(v) if v else float("nan")

    lines = ["| controller | event | N | runs | conv. [s] | max dev. [%] | IAE [N s] | step median [ms] | step p99 [ms] | misses/run |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in ctrls:
        for ev in ("tension-step", "speed-ramp"):
            for n in ns:
                rs = agg.get((c, n, ev))
                if not rs:
                    continue
                lines.append(f"| {c} | {ev} | {n} | {len(rs)} | {mean(rs, 'conv_s'):.2f} | {mean(rs, 'maxdev_pct'):.2f} | "
                             f"{mean(rs, 'iae'):.2f} | {mean(rs, 'step_median_ms'):.3f} | {mean(rs, 'step_p99_ms'):.3f} | "
                             f"{mean(rs, 'misses'):.0f} |")
    lines += ["", "Fitted growth exponent of the median step time, t ~ N^p (least squares on log-log, both events):", "",
              "| controller | p | N range |", "|---|---|---|"]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for c in ctrls:
        pts = [(n, mean(agg[(c, n, ev)], "step_median_ms")) for n in ns for ev in ("tension-step", "speed-ramp")
               if (c, n, ev) in agg]
        pts = [(n, t) for n, t in pts if t > 0 and not math.isnan(t)]
        if len(pts) < 2:
            continue
        xs = [math.log(n) for n, _ in pts]
        ys = [math.log(t) for _, t in pts]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        sxx = sum((x - mx) ** 2 for x in xs)
        p = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else float("nan")
        lines.append(f"| {c} | {p:.2f} | {min(n for n, _ in pts)}-{max(n for n, _ in pts)} |")
        byn = defaultdict(list)
        for n, t in pts:
            byn[n].append(t)
        xn = sorted(byn)
        ax.loglog(xn, [sum(byn[n]) / len(byn[n]) for n in xn], "o-", label=f"{c} (p = {p:.2f})")
    ax.axhline(10.0, color="k", ls="--", lw=0.8, label="10 ms period")
    ax.set_xlabel("spans N")
    ax.set_ylabel("median step time [ms]")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(f"{outdir}/scaling_compute.png", dpi=120)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for c in ctrls:
        for k, (key, lab) in enumerate((("conv_s", "avg. convergence time [s]"), ("maxdev_pct", "max deviation [%]"))):
            xn = [n for n in ns if any((c, n, ev) in agg for ev in ("tension-step", "speed-ramp"))]
            ys = [mean([r for ev in ("tension-step", "speed-ramp") for r in agg.get((c, n, ev), [])], key) for n in xn]
            axs[k].semilogx(xn, ys, "o-", label=c)
            axs[k].set_xlabel("spans N")
            axs[k].set_ylabel(lab + " (mean of both events)")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{outdir}/scaling_quality.png", dpi=120)
    open(f"{outdir}/scaling_tables.md", "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
