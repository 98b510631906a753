#!/usr/bin/python3
"""Figures 3 and 4 of the paper from trajectory CSVs (the C++ core never plots).

Reads a directory of CSVs named <scenario>__<controller>__seed<k>.csv with the trajectory schema
t,v0,T1..TN,v1..vN,u1..uN,Tref1..TrefN,vref1..vrefN[,compute_time_s,status] (docs/csv.md) and
writes one PNG per scenario: one row per controller, columns (a) the tension response of every span
with its reference, (b) a zoom-in on the transient with the +/-0.5 N convergence band, (c) a zoom-in
on the control effort (motor torques). Where the unwind speed v0 changes (the speed-up case,
Figure 4) every panel also shows v0 on a right-hand axis.

  /usr/bin/python3 scripts/plot_paper.py --runs out/paper/runs --out out/paper

Outputs: figure3.png (paper-tension-step) and figure4.png (paper-speed-up) with the paper's three
controllers (LMPC, MPPI without L1, MPPI with L1); when more controllers are present, also
figure3_all.png / figure4_all.png with every controller. Other scenarios: figure_<scenario>.png.
Uses only Debian's python3-matplotlib and python3-numpy, headless (Agg).
"""
import argparse
import csv
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FIGURE_NUMBER = {"paper-tension-step": 3, "paper-speed-up": 4}
FIGURE_TITLE = {
    "paper-tension-step": "Tension control: set-point of span 3 steps from 20 N to 44 N",
    "paper-speed-up": "Speed-up: unwind speed v0 steps from 0.01 m/s to 0.10 m/s",
}
# The main figure: the paper's LMPC, both MPPIs as this project runs them (*_ess: iterations and an
# ESS temperature, docs/results.md) and MPPI with L1 at the paper's settings (lambda = 1, one
# iteration per step), which fails.
PAPER_CONTROLLERS = ["lmpc", "mppi_ess", "mppi_l1_ess", "mppi_l1"]
CONTROLLER_ORDER = ["lmpc", "mppi", "mppi_l1", "mppi_ess", "mppi_l1_ess", "lmpc_same_q", "lmpc_l1", "pi"]
DISPLAY = {
    "lmpc": "LMPC (R amplitude-matched)",
    "mppi": "MPPI without L1\n(λ = 1, 1 iteration)",
    "mppi_l1": "MPPI with L1\n(λ = 1, 1 iteration)",
    "mppi_ess": "MPPI without L1\n(3 iterations, ESS temp.)",
    "mppi_l1_ess": "MPPI with L1\n(3 iterations, ESS temp.)",
    "lmpc_same_q": "LMPC (same Q, Bryson R)",
    "lmpc_l1": "LMPC with exact L1",
    "pi": "decentralized PI",
}
NAME_RE = re.compile(r"^(?P<scenario>.+?)__(?P<controller>.+?)__seed(?P<seed>\d+)\.csv$")


def read_trajectory(path):
    """Returns a dict of numpy arrays: t, v0, T, v, u, Tref, vref (rows = time, columns = span)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader)]
        rows = [r for r in reader if r]
    col = {name: i for i, name in enumerate(header)}
    n = sum(1 for h in header if re.fullmatch(r"T\d+", h))
    if n == 0 or "t" not in col or "v0" not in col:
        raise ValueError(f"{path}: header lacks t, v0, T1..TN (got {header[:6]}...)")

    def column(name):
        if name not in col:
            raise ValueError(f"{path}: missing column {name}")
        j = col[name]
        return np.array([float(r[j]) for r in rows])

    def block(prefix):
        return np.column_stack([column(f"{prefix}{i}") for i in range(1, n + 1)])

    return {
        "n": n,
        "t": column("t"),
        "v0": column("v0"),
        "T": block("T"),
        "v": block("v"),
        "u": block("u"),
        "Tref": block("Tref"),
        "vref": block("vref"),
    }


def find_runs(runs_dir):
    """{scenario: {controller: {seed: path}}}"""
    found = {}
    for name in sorted(os.listdir(runs_dir)):
        m = NAME_RE.match(name)
        if not m:
            continue
        found.setdefault(m["scenario"], {}).setdefault(m["controller"], {})[int(m["seed"])] = os.path.join(
            runs_dir, name)
    return found


def event_time(tr):
    """First time a tension set-point or v0 differs from its initial value (0 if none does)."""
    changed = np.any(np.abs(tr["Tref"] - tr["Tref"][0]) > 1e-9, axis=1) | (np.abs(tr["v0"] - tr["v0"][0]) > 1e-12)
    idx = np.flatnonzero(changed)
    return float(tr["t"][idx[0]]) if idx.size else 0.0


def order_controllers(names):
    known = [c for c in CONTROLLER_ORDER if c in names]
    return known + sorted(c for c in names if c not in CONTROLLER_ORDER)


def plot_scenario(scenario, trajs, seed, path, args):
    controllers = list(trajs)
    n = trajs[controllers[0]]["n"]
    colors = plt.get_cmap("tab10")(np.arange(n) % 10)
    t_e = args.event_time if args.event_time is not None else event_time(trajs[controllers[0]])
    zoom_T = (t_e - 0.05, t_e + args.zoom_tension)
    zoom_u = (t_e - 0.02, t_e + args.zoom_effort)
    show_v0 = any(np.ptp(tr["v0"]) > 0 for tr in trajs.values())

    rows = len(controllers)
    fig, axes = plt.subplots(rows, 3, figsize=(17, 3.2 * rows + 1.4), squeeze=False,
                             gridspec_kw={"width_ratios": [1.25, 1.0, 1.0]})

    def window(tr, lo, hi):
        return (tr["t"] >= lo) & (tr["t"] <= hi)

    def common_ylim(key, lo, hi, pad=0.05, with_ref=True):
        vals = []
        for tr in trajs.values():
            m = window(tr, lo, hi)
            vals.append(tr[key][m])
            if with_ref:
                vals.append(tr["Tref"][m])
        v = np.concatenate([x.ravel() for x in vals])
        a, b = float(np.min(v)), float(np.max(v))
        # A diverging run must not squash the others: clip the axis to a window around the
        # references (tensions) or the torque limits (+-60 N m); the clipped curves leave the axis.
        if with_ref:
            r = np.concatenate([tr["Tref"][window(tr, lo, hi)].ravel() for tr in trajs.values()])
            margin = max(15.0, 0.6 * float(np.max(r) - np.min(r)))
            a, b = max(a, float(np.min(r)) - margin), min(b, float(np.max(r)) + margin)
        else:
            a, b = max(a, -60.0), min(b, 60.0)
        d = (b - a) or 1.0
        return a - pad * d, b + pad * d

    t_end = max(float(tr["t"][-1]) for tr in trajs.values())
    ylim_a = common_ylim("T", 0.0, t_end)
    ylim_b = common_ylim("T", *zoom_T)
    ylim_c = common_ylim("u", *zoom_u, with_ref=False)
    v0_max = max(float(np.max(tr["v0"])) for tr in trajs.values())

    for r, ctrl in enumerate(controllers):
        tr = trajs[ctrl]
        t = tr["t"]
        ax_a, ax_b, ax_c = axes[r]
        for i in range(n):
            ax_a.plot(t, tr["T"][:, i], color=colors[i], lw=1.1)
            ax_a.plot(t, tr["Tref"][:, i], color=colors[i], lw=1.0, ls="--", alpha=0.8)
            m = window(tr, *zoom_T)
            # One band per distinct reference (identical set-points would stack their shading).
            if not any(np.array_equal(tr["Tref"][:, j], tr["Tref"][:, i]) for j in range(i)):
                ax_b.fill_between(t[m], tr["Tref"][m, i] - args.band, tr["Tref"][m, i] + args.band,
                                  color=colors[i], alpha=0.18, lw=0, step="post")
            ax_b.plot(t[m], tr["T"][m, i], color=colors[i], lw=1.3)
            ax_b.plot(t[m], tr["Tref"][m, i], color=colors[i], lw=1.0, ls="--", alpha=0.8, drawstyle="steps-post")
            mu = window(tr, *zoom_u)
            # u_k is held from t_k to t_k + dt: draw it as steps.
            ax_c.step(t[mu], tr["u"][mu, i], where="post", color=colors[i], lw=1.1)
        for ax in (ax_a, ax_b, ax_c):
            ax.axvline(t_e, color="0.4", lw=0.8, ls=":")
            ax.grid(True, alpha=0.3)
        ax_a.set_xlim(0.0, t_end)
        ax_a.set_ylim(*ylim_a)
        ax_b.set_xlim(*zoom_T)
        ax_b.set_ylim(*ylim_b)
        ax_c.set_xlim(*zoom_u)
        ax_c.set_ylim(*ylim_c)
        ax_a.set_ylabel(f"{DISPLAY.get(ctrl, ctrl)}\n\ntension T [N]")
        ax_b.set_ylabel("tension T [N]")
        ax_c.set_ylabel("motor torque u [N m]")
        if show_v0:
            for ax, (lo, hi) in ((ax_a, (0.0, t_end)), (ax_b, zoom_T), (ax_c, zoom_u)):
                tw = ax.twinx()
                m = window(tr, lo, hi)
                tw.plot(t[m], tr["v0"][m], color="0.45", lw=1.5, ls="-.", alpha=0.7, drawstyle="steps-post")
                # v0's top at ~60 % of the height, drawn behind the tensions (which sit near the top).
                tw.set_ylim(0.0, 1.65 * v0_max)
                ax.set_zorder(tw.get_zorder() + 1)
                ax.patch.set_visible(False)
                if ax is ax_c:
                    tw.set_ylabel("unwind speed v0 [m/s]", color="0.3")
                tw.tick_params(axis="y", colors="0.3")
        if r == rows - 1:
            for ax in (ax_a, ax_b, ax_c):
                ax.set_xlabel("time t [s]")
    axes[0][0].set_title("(a) tension response", loc="left", fontweight="bold")
    axes[0][1].set_title(f"(b) zoom-in on the transient (shaded: ±{args.band:g} N band)", loc="left",
                         fontweight="bold")
    axes[0][2].set_title("(c) zoom-in on the control effort", loc="left", fontweight="bold")

    handles = [plt.Line2D([], [], color=colors[i], lw=2, label=f"span {i + 1}") for i in range(n)]
    handles += [plt.Line2D([], [], color="0.3", lw=1.1, label="measured T / torque u of roller i"),
                plt.Line2D([], [], color="0.3", lw=1.0, ls="--", label="reference T_ref"),
                plt.Line2D([], [], color="0.4", lw=0.8, ls=":", label=f"event, t = {t_e:g} s")]
    if show_v0:
        handles.append(plt.Line2D([], [], color="0.45", lw=1.5, ls="-.", alpha=0.7, label="unwind speed v0 (right axis)"))
    num = FIGURE_NUMBER.get(scenario)
    title = (f"Figure {num}: " if num else "") + FIGURE_TITLE.get(scenario, scenario) + f"  (noise seed {seed})"
    fig.suptitle(title, fontsize=14, fontweight="bold", y=0.995)
    height = 3.2 * rows + 1.4  # [in]
    fig.legend(handles=handles, loc="upper center", ncol=min(len(handles), 6), frameon=False,
               bbox_to_anchor=(0.5, 1.0 - 0.38 / height), fontsize=10)
    top = 1.0 - 0.72 / height
    fig.tight_layout(rect=(0, 0, 1, top))
    fig.savefig(path, dpi=args.dpi)
    plt.close(fig)
    if not args.quiet:
        print(f"wrote {path}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", required=True, help="directory of <scenario>__<controller>__seed<k>.csv files")
    p.add_argument("--out", required=True, help="output directory for the PNGs")
    p.add_argument("--seed", type=int, default=None, help="representative seed (default: the smallest found)")
    p.add_argument("--controllers", default=None,
                   help="comma-separated controllers for the main figures (default: lmpc,mppi,mppi_l1 when "
                        "present, else all)")
    p.add_argument("--scenarios", default=None, help="comma-separated scenarios (default: all found)")
    p.add_argument("--event-time", type=float, default=None,
                   help="[s] event time (default: first change of a set-point or of v0)")
    p.add_argument("--zoom-tension", type=float, default=1.0, help="[s] length of the tension zoom after the event")
    p.add_argument("--zoom-effort", type=float, default=0.4, help="[s] length of the torque zoom after the event")
    p.add_argument("--band", type=float, default=0.5, help="[N] convergence band shown in (b)")
    p.add_argument("--dpi", type=int, default=110)
    p.add_argument("--quiet", action="store_true", help="do not print the names of the figures written")
    args = p.parse_args(argv)

    if not os.path.isdir(args.runs):
        print(f"plot_paper.py: {args.runs}: not a directory", file=sys.stderr)
        return 2
    found = find_runs(args.runs)
    if not found:
        print(f"plot_paper.py: {args.runs}: no <scenario>__<controller>__seed<k>.csv files", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    scenarios = args.scenarios.split(",") if args.scenarios else sorted(found, key=lambda s: (FIGURE_NUMBER.get(s, 99), s))
    for sc in scenarios:
        if sc not in found:
            print(f"plot_paper.py: no runs of scenario {sc}", file=sys.stderr)
            return 2
        by_ctrl = found[sc]
        seeds = set.intersection(*(set(v) for v in by_ctrl.values()))
        if args.seed is not None:
            seed = args.seed
        elif seeds:
            seed = min(seeds)
        else:
            seed = min(min(v) for v in by_ctrl.values())
        available = order_controllers([c for c in by_ctrl if seed in by_ctrl[c]])
        if args.controllers:
            main_set = [c for c in args.controllers.split(",") if c]
            missing = [c for c in main_set if c not in available]
            if missing:
                print(f"plot_paper.py: {sc}: no seed-{seed} runs of {', '.join(missing)}", file=sys.stderr)
                return 2
        else:
            main_set = [c for c in PAPER_CONTROLLERS if c in available] or available
        trajs = {c: read_trajectory(by_ctrl[c][seed]) for c in available}
        num = FIGURE_NUMBER.get(sc)
        stem = f"figure{num}" if num else f"figure_{sc}"
        plot_scenario(sc, {c: trajs[c] for c in main_set}, seed, os.path.join(args.out, stem + ".png"), args)
        if len(available) > len(main_set) and not args.controllers:
            plot_scenario(sc, trajs, seed, os.path.join(args.out, stem + "_all.png"), args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
