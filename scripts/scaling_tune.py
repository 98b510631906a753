#!/usr/bin/python3
"""Per-N tuning of the scaling study's rows, the same effort for every controller family.

Usage: /usr/bin/python3 scripts/scaling_tune.py OUT [r2r-binary] [N ...]
For each N (default 6 12 24 48 100 200) writes OUT/tune-n<N>.toml: two tuning lines (generator
seeds 101 and 102, not among the study's 1..10) x both events, and four candidate settings per
family:
seven candidate settings per family, the same number for every family (the first five were the
first pass; the last two extend it where the first pass found its best candidate at an edge):
  PI:        kp, ki scaled by 0.25, 0.5, 1, 2, 4, then 0.7, 1.4 (kv at its default);
  LMPC:      r_scale 0.1, 0.3, 1, 3, 10, then 0.03, 0.01 (quadratic, sparse QP; the dense path
             solves the same QP);
  LMPC-L1:   r_scale 0.1, 0.3, 1, 3, 10, then 0.03, 0.01 (exact L1, sparse QP);
  MPPI, MPPI-L1: the period's K (scaling_suites.TUNE_K) spent as (iterations, target ESS) = (1, 300), (3, 300), (3, 100),
             (6, 100), (12, 100), then (24, 100), (12, 30) (icdf16 normals).
runs it with `r2r study` (--workers 2: only the metrics count here, not the step times; candidates
already run in an earlier OUT/tune-n<N>*/ are not run again) and picks per
family the candidate with the smallest mean IAE over the four runs (the integral of |T - T_ref|
over the spans after the event: it counts the deviation and its duration; ties: mean maximum
deviation; a diverged run disqualifies). Writes OUT/tuned.json, read by
scripts/scaling_suites.py --tuned OUT/tuned.json, and prints the table of candidates.
"""
import glob
import json
import math
import os
import subprocess
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_scaling import read_manifest  # noqa: E402
from scaling_suites import TUNE_K, mppi_row  # noqa: E402

NS = [6, 12, 24, 48, 100, 200]
TUNE_SEEDS = (101, 102)
PI_KP, PI_KI = 30.0, 10.0  # [pi] defaults (r2r keys pi)
PI_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 0.7, 1.4)
R_SCALES = (0.1, 0.3, 1.0, 3.0, 10.0, 0.03, 0.01)
MPPI_GRID = ((1, 300), (3, 300), (3, 100), (6, 100), (12, 100), (24, 100), (12, 30))


def candidates(n):
    """(family, label, suite lines, settings for tuned.json)."""
    k = TUNE_K[n]
    out = []
    for s in PI_SCALES:
        out.append(("pi", f"pi_x{s:g}", ['kind = "pi"', f"sections.pi = {{ kp = {PI_KP * s:g}, ki = {PI_KI * s:g} }}"],
                    {"kp": PI_KP * s, "ki": PI_KI * s}))
    for fam, kind, sec in (("lmpc", "lmpc", "lmpc"), ("lmpc_l1", "lmpc-l1", "lmpc_l1")):
        for r in R_SCALES:
            out.append((fam, f"{fam}_r{r:g}", [f'kind = "{kind}"', f"r_scale = {r:g}", f'sections.{sec} = {{ solver = "sparse" }}'],
                        {"r_scale": r}))
    for fam, cost in (("mppi", "quadratic"), ("mppi_l1", "quadratic+l1")):
        for it, ess in MPPI_GRID:
            out.append((fam, f"{fam}_i{it}_e{ess}", mppi_row(cost, k, it, ess), {"iterations": it, "target_ess": ess}))
    return out


def tune_suite(n, name, labels):
    lines = ["# Tuning suite of the scaling study (scripts/scaling_tune.py): tuning lines, candidate settings.",
             "[suite]", f'name = "{name}"', "seeds = 1", ""]
    for ev in ("tension-step", "speed-ramp"):
        for s in TUNE_SEEDS:
            lines += ["[[scenario]]", f'generate = {{ spans = {n}, event = "{ev}", seed = {s} }}', ""]
    for _fam, label, body, _set in candidates(n):
        if label in labels:
            lines += ["[[controller]]", f'label = "{label}"'] + body + [""]
    return "\n".join(lines)


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    out = argv[1]
    r2r = argv[2] if len(argv) > 2 and not argv[2].isdigit() else "build/release/r2r"
    ns = [int(a) for a in argv[2:] if a.isdigit()] or NS
    os.makedirs(out, exist_ok=True)
    tuned_path = os.path.join(out, "tuned.json")
    tuned = json.load(open(tuned_path)) if os.path.exists(tuned_path) else {}
    report = []
    for n in ns:
        by = defaultdict(list)
        passes = sorted(glob.glob(os.path.join(out, f"tune-n{n}", "manifest.txt")) +
                        glob.glob(os.path.join(out, f"tune-n{n}-*", "manifest.txt")))
        for m in passes:
            for r in read_manifest(m):
                by[r["controller"]].append(r)
        todo = [c[1] for c in candidates(n) if c[1] not in by]
        if todo:
            name = f"tune-n{n}" if not passes else f"tune-n{n}-{len(passes) + 1}"
            suite = os.path.join(out, name + ".toml")
            open(suite, "w").write(tune_suite(n, name, set(todo)))
            res = os.path.join(out, name)
            subprocess.run([r2r, "study", suite, "--out", res, "--workers", "2", "--no-plots"], check=True,
                           stdout=subprocess.DEVNULL)
            for r in read_manifest(os.path.join(res, "manifest.txt")):
                by[r["controller"]].append(r)
        choice = {}
        for fam, label, _body, settings in candidates(n):
            rs = by[label]
            bad = any(r["diverged"] for r in rs) or not rs
            iae = sum(r["iae"] for r in rs) / len(rs) if rs else math.inf
            dev = sum(r["maxdev_pct"] for r in rs) / len(rs) if rs else math.inf
            conv = sum(r["conv_s"] for r in rs) / len(rs) if rs else math.inf
            score = (math.inf, math.inf) if bad else (iae, dev)
            report.append(f"N={n:<4} {label:<18} IAE {iae:8.3f} N s  max dev {dev:8.2f} %  conv {conv:5.2f} s" +
                          ("  diverged" if bad else ""))
            if fam not in choice or score < choice[fam][0]:
                choice[fam] = (score, label, settings)
        tuned[str(n)] = {fam: dict(label=c[1], **c[2]) for fam, c in choice.items()}
        for fam, c in sorted(choice.items()):
            report.append(f"N={n:<4} -> {fam}: {c[1]}")
        json.dump(tuned, open(tuned_path, "w"), indent=1, sort_keys=True)
    print("\n".join(report))


if __name__ == "__main__":
    main(sys.argv)
