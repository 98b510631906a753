#!/usr/bin/python3
"""Writes the scaling study's suite files suites/scaling-n<N>.toml (docs/scaling.md).

Usage: /usr/bin/python3 scripts/scaling_suites.py [OUTDIR] [--tuned TUNED.json] [N=K ...]
K is MPPI's total rollouts per control step at N: 0.5 (0.4 at N = 200) x the largest K whose
one-iteration step fits 8 ms median on 2 threads with the icdf16 normals (`r2r bench --budget-ms 8
--budget-on median -n N -t 2 --normals icdf16`; see BENCH_K below). TUNED.json (scripts/scaling_tune.py) holds each family's per-N setting
(PI gains, LMPC r_scale, MPPI iterations and target ESS); without it the rows use the defaults
(PI, LMPC) and 3 iterations at ESS 300 (MPPI). One suite per N because K and the tuned settings
depend on N and a suite row's settings apply to every scenario of the suite.
"""
import sys

# K per N: `r2r bench --budget-ms 8 --budget-on median -n N -t 2 --normals icdf16` (one iteration,
# fixed temperature), measured on the quiet 2-core machine on 2026-12-16 (load ~1).
BENCH_K = {6: 392000, 12: 187000, 24: 113000, 48: 55000, 100: 29500, 200: 14625}
# The tuning (scripts/scaling_tune.py) ran at 0.6 x BENCH_K. Its choice for both MPPI rows was 24
# iterations at ESS 100, whose per-iteration costs (ESS search, second pass, thread hand-offs) do
# not fit the period at 0.6 x K (N = 200: 34 deadline misses in 300 steps). The study's K is the
# largest multiple of 0.1 x BENCH_K at which that row, on tuning line 101 (tension step), runs at
# a median <= 8 ms with <= 1 % deadline misses: 0.5 for N <= 100 (N = 6: 5.9 ms median, 1 miss;
# N = 100: 7.6 ms, 1 miss), 0.4 at N = 200 (7.4 ms, 0 misses; 0.5 gave 5 misses).
TUNE_K = {n: int(round(0.6 * k, -2)) for n, k in BENCH_K.items()}
STUDY_FACTOR = {200: 0.4}
DEFAULT_K = {n: int(round(STUDY_FACTOR.get(n, 0.5) * k, -2)) for n, k in BENCH_K.items()}
SEEDS = {6: 10, 12: 10, 24: 10, 48: 10, 100: 10, 200: 10}
DENSE_MAX_N = 100  # the dense (condensed) quadratic LMPC: p99 > 0.1 s from N = 100, not run at N = 200


def mppi_row(cost, k, iterations, ess):
    """The suite lines of an MPPI row spending K rollouts per step as `iterations` x K / iterations
    (icdf16 normals, 2 threads); the tuning's candidates and the study's rows."""
    return ['kind = "mppi"', f'cost = "{cost}"', f"samples = {max(16, k // iterations)}", f"iterations = {iterations}",
            f"target_ess = {ess:g}", "threads = 2", 'sections.mppi = { normals = "icdf16" }']


def suite(n, k, seeds, tuned=None):
    t = tuned or {}
    pi = t.get("pi", {})
    lm = t.get("lmpc", {})
    l1 = t.get("lmpc_l1", {})
    src = "per-N settings from scripts/scaling_tune.py" if tuned else "untuned defaults"
    out = [f"# The scaling study (docs/scaling.md) at N = {n} spans: {seeds} generated lines (r2r scenario rules,",
           f"# seeds 1..{seeds}) x both events x the controllers below, plant noise seed 1. Written by",
           "# scripts/scaling_suites.py; run by scripts/scaling_study.sh. MPPI: K = %d rollouts per step (the" % k,
           f"# 2-thread budget, see the script), icdf16 normals; {src}.",
           "", "[suite]", f'name = "scaling-n{n}"', f'title = "Scaling study, N = {n} spans"', "seeds = 1", ""]
    for ev in ("tension-step", "speed-ramp"):
        for s in range(1, seeds + 1):
            out += ["[[scenario]]", f'generate = {{ spans = {n}, event = "{ev}", seed = {s} }}', ""]
    pi_extra = f"sections.pi = {{ kp = {pi['kp']:g}, ki = {pi['ki']:g} }}" if pi else None
    rows = [("pi", "pi", [pi_extra] if pi_extra else [], "decentralised PI")]

    def r_scale(r):
        return [f"r_scale = {r['r_scale']:g}"] if r else []
    if n <= DENSE_MAX_N:
        rows.append(("lmpc_dense", "lmpc", r_scale(lm) + ['sections.lmpc = { solver = "dense" }'],
                     "LMPC, condensed QP, dense active-set solver"))
    rows += [("lmpc_sparse", "lmpc", r_scale(lm) + ['sections.lmpc = { solver = "sparse" }'],
              "LMPC, sparse interior-point QP"),
             ("lmpc_l1_sparse", "lmpc-l1", r_scale(l1) + ['sections.lmpc_l1 = { solver = "sparse" }'],
              "exact-L1 LMPC, sparse interior-point QP")]
    for label, kind, extra, desc in rows:
        out += ["[[controller]]", f'label = "{label}"', f'kind = "{kind}"', f'description = "{desc}"'] + extra + [""]
    for label, cost, desc in (("mppi", "quadratic", "MPPI, quadratic cost"), ("mppi_l1", "quadratic+l1", "MPPI, quadratic + L1 cost")):
        m = t.get(label, {})
        out += (["[[controller]]", f'label = "{label}"'] + mppi_row(cost, k, m.get("iterations", 3), m.get("target_ess", 300)) +
                [f'description = "{desc}, {{iterations}} iterations of {{samples}} samples, ESS {{target_ess}}"', ""])
    return "\n".join(out)


def main(argv):
    import json
    args = argv[1:]
    tuned = {}
    if "--tuned" in args:
        i = args.index("--tuned")
        tuned = json.load(open(args[i + 1]))
        del args[i:i + 2]
    outdir = args[0] if args and "=" not in args[0] else "suites"
    ks = dict(DEFAULT_K)
    for a in args:
        if "=" in a:
            n, k = a.split("=")
            ks[int(n)] = int(k)
    for n, k in sorted(ks.items()):
        if k <= 0:
            sys.exit(f"scaling_suites.py: no K for N = {n} (pass N=K)")
        open(f"{outdir}/scaling-n{n}.toml", "w").write(suite(n, k, SEEDS[n], tuned.get(str(n))))
        print(f"wrote {outdir}/scaling-n{n}.toml (K = {k})")


if __name__ == "__main__":
    main(sys.argv)
