#!/usr/bin/env python3
"""The figure of the fair rerun (docs/where-mppi-wins.md, issue 19): per scenario, each row's mean
IAE per span [N s] (top, log scale) and its torque total variation per roller [N m] (bottom), from
the summary.csv of `r2r study` (one line per scenario x row x span, seed means).

Usage: /usr/bin/python3 scripts/plot_where_mppi_wins_fair.py OUT.png SUMMARY.csv [SUMMARY.csv ...]
Debian's matplotlib (python3-matplotlib); exits 2 with a message on a missing or malformed input.
"""
import csv
import sys


def load(paths):
    rows = {}  # (scenario, controller) -> lists of per-span values
    order_s, order_c = [], []
    for p in paths:
        try:
            with open(p, newline="") as f:
                for r in csv.DictReader(f):
                    key = (r["scenario"], r["controller"])
                    if r["scenario"] not in order_s:
                        order_s.append(r["scenario"])
                    if r["controller"] not in order_c:
                        order_c.append(r["controller"])
                    d = rows.setdefault(key, {"iae": [], "tv": []})
                    d["iae"].append(float(r["iae_mean"]))
                    d["tv"].append(float(r["torque_tv_mean"]))
        except (OSError, KeyError, ValueError) as e:
            sys.exit(f"plot_where_mppi_wins_fair.py: {p}: {e}")
    return rows, order_s, order_c


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, scen, ctrl = load(sys.argv[2:])
    fig, axes = plt.subplots(2, 1, figsize=(12, 7.5), sharex=True)
    width = 0.8 / max(1, len(ctrl))
    for j, c in enumerate(ctrl):
        xs, iae, tv = [], [], []
        for i, s in enumerate(scen):
            d = rows.get((s, c))
            if not d:
                continue
            xs.append(i + (j - (len(ctrl) - 1) / 2) * width)
            iae.append(sum(d["iae"]) / len(d["iae"]))
            tv.append(sum(d["tv"]) / len(d["tv"]))
        color = plt.cm.tab20(j % 20)  # one colour per row (tab10 repeats after ten rows)
        axes[0].bar(xs, iae, width, label=c, color=color)
        axes[1].bar(xs, tv, width, label=c, color=color)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("IAE per span [N s] (log)")
    axes[1].set_yscale("log")
    axes[1].set_ylabel("torque TV per roller [N m] (log)")
    axes[1].set_xticks(range(len(scen)))
    axes[1].set_xticklabels(scen, rotation=20, ha="right")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].set_title("Fair rerun: error (top) and torque activity (bottom), seed means")
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=110)


if __name__ == "__main__":
    main()
