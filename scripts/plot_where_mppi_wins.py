#!/usr/bin/python3
"""Bar charts of docs/where-mppi-wins.md: per scenario, the metric its criterion names, by controller
(mean +- sample std over seeds), from `r2r wins` summary.csv files. A row of a later file replaces
the row of an earlier one with the same scenario and controller (e.g. a retuned MPPI).

Usage: /usr/bin/python3 scripts/plot_where_mppi_wins.py OUT.png SUMMARY.csv [SUMMARY.csv ...]
(Debian's python3-matplotlib; no other dependency.)"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METRIC = {  # criterion -> (column, axis label)
    "l1": ("iae", "IAE per span [N s]"),
    "band": ("band_steps", "span-steps outside +-0.5 N"),
    "limits": ("limit_violations", "limit violations [span-steps]"),
    "max": ("max_abs_dev", "max abs dev [N]"),
}


ORDER = ["pi", "lmpc", "lmpc+kf", "lmpc+drive", "lmpc-l1", "lmpc-l1+kf", "lmpc-l1+drive", "mppi", "mppi+kf",
         "mppi+drive", "nmpc"]


def rank(controller):
    return ORDER.index(controller) if controller in ORDER else len(ORDER)


def colour(controller):
    if controller.startswith("mppi"):
        return "#d62728"
    if controller.startswith("lmpc-l1"):
        return "#1f77b4"
    if controller.startswith("lmpc"):
        return "#2ca02c"
    return "#7f7f7f"


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    rows, where = [], {}
    for path in argv[2:]:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                key = (r["scenario"], r["controller"])
                if key in where:
                    rows[where[key]] = r
                else:
                    where[key] = len(rows)
                    rows.append(r)
    scenarios = []
    for r in rows:
        if r["scenario"] not in scenarios:
            scenarios.append(r["scenario"])
    cols = 3
    nrow = math.ceil(len(scenarios) / cols)
    # Under each criterion panel, the torque activity (total variation per roller, docs/metrics.md)
    # when the summary has it (r2r wins since issue 19).
    tv = all("torque_tv_mean" in r for r in rows)
    per = 2 if tv else 1
    fig, grid = plt.subplots(per * nrow, cols, figsize=(5.2 * cols, 3.4 * per * nrow), squeeze=False)
    axes = grid[0::per].reshape(-1)
    tv_axes = grid[1::per].reshape(-1) if tv else [None] * len(axes)
    panels = []
    for j, sc in enumerate(scenarios):
        panels.append((axes[j], sc, None))
        if tv:
            panels.append((tv_axes[j], sc, ("torque_tv", "torque TV per roller [N m]")))
    for ax, sc, metric in panels:
        rs = sorted((r for r in rows if r["scenario"] == sc), key=lambda r: rank(r["controller"]))
        col, label = metric or METRIC[rs[0]["criterion"]]
        names = [r["controller"] for r in rs]
        mean = [float(r[col + "_mean"]) for r in rs]
        std = [float(r[col + "_std"]) for r in rs]
        hatch = ["//" if ("+drive" in n) else "" for n in names]
        bars = ax.bar(range(len(rs)), mean, yerr=std, capsize=2, color=[colour(n) for n in names])
        for b, h in zip(bars, hatch):
            b.set_hatch(h)
        positive = [m for m in mean if m > 0]
        if positive and max(positive) / max(min(positive), 1e-12) > 30:
            ax.set_yscale("log")  # a diverging controller would flatten the others
        ax.set_xticks(range(len(rs)))
        ax.set_xticklabels(names, rotation=60, ha="right", fontsize=7)
        ax.set_title(f"{sc} ({'torque activity' if metric else rs[0]['criterion']}, {rs[0]['runs']} seeds)", fontsize=9)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3)
    for ax in list(axes)[len(scenarios):] + (list(tv_axes)[len(scenarios):] if tv else []):
        ax.axis("off")
    fig.suptitle("Criterion metric by controller (lower is better; mean ± std; hatched: knows the drive)", fontsize=10)
    fig.tight_layout()
    fig.savefig(argv[1], dpi=110)
    print("wrote", argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
