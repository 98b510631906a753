#!/usr/bin/python3
"""Writes the scaling study's suite files suites/scaling-n<N>.toml (docs/scaling.md).

Usage: /usr/bin/python3 scripts/scaling_suites.py [OUTDIR] [N=K ...]
K is MPPI's total rollouts per control step at N (from `r2r bench --budget-ms B --budget-on median
-n N -t 2`); each MPPI row spends it over 3 iterations of K/3 samples. Defaults: the values measured
for the shipped suites (docs/scaling.md, "Sizing K"). One suite per N because K depends on N and a
suite row's settings apply to every scenario of the suite.
"""
import sys

# K per N: the largest K whose median step fits 8 ms on 2 threads with one iteration (`r2r bench
# --budget-ms 8 --budget-on median -n N -t 2`), measured on the shared 2-core machine on 2026-12-16
# (81 500, 45 750, 28 000, 13 000, 4 937, 2 250), times 0.7: a first pass at N = 6 showed the rows'
# 3 iterations with the ESS temperature search and the plant at 9.5-11.6 ms median with the full K
# (docs/scaling.md, "Sizing K").
BENCH_K = {6: 81500, 12: 45750, 24: 28000, 48: 13000, 100: 4937, 200: 2250}
DEFAULT_K = {n: int(round(0.7 * k, -2)) if k > 5000 else int(round(0.7 * k, -1)) for n, k in BENCH_K.items()}
SEEDS = {6: 10, 12: 10, 24: 10, 48: 10, 100: 10, 200: 10}
DENSE_MAX_N = 100  # the dense (condensed) quadratic LMPC: p99 > 0.1 s from N = 100, not run at N = 200


def suite(n, k, seeds):
    per_iter = max(16, k // 3)
    out = [f"# The scaling study (docs/scaling.md) at N = {n} spans: {seeds} generated lines (r2r scenario rules,",
           f"# seeds 1..{seeds}) x both events x the controllers below, plant noise seed 1. Written by",
           "# scripts/scaling_suites.py; run by scripts/scaling_study.sh. MPPI: K = %d rollouts per step (the" % k,
           "# 2-thread budget, see the script), spent as 3 iterations of %d with an ESS-300 temperature." % per_iter,
           "", "[suite]", f'name = "scaling-n{n}"', f'title = "Scaling study, N = {n} spans"', "seeds = 1", ""]
    for ev in ("tension-step", "speed-ramp"):
        for s in range(1, seeds + 1):
            out += ["[[scenario]]", f'generate = {{ spans = {n}, event = "{ev}", seed = {s} }}', ""]
    rows = [("pi", "pi", None, "decentralised PI (defaults)")]
    if n <= DENSE_MAX_N:
        rows.append(("lmpc_dense", "lmpc", 'sections.lmpc = { solver = "dense" }', "LMPC, condensed QP, dense active-set solver"))
    rows += [("lmpc_sparse", "lmpc", 'sections.lmpc = { solver = "sparse" }', "LMPC, sparse interior-point QP"),
             ("lmpc_l1_sparse", "lmpc-l1", 'sections.lmpc_l1 = { solver = "sparse" }', "exact-L1 LMPC, sparse interior-point QP")]
    for label, kind, extra, desc in rows:
        out += ["[[controller]]", f'label = "{label}"', f'kind = "{kind}"', f'description = "{desc}"']
        if extra:
            out.append(extra)
        out.append("")
    for label, cost, desc in (("mppi", "quadratic", "MPPI, quadratic cost"), ("mppi_l1", "quadratic+l1", "MPPI, quadratic + L1 cost")):
        out += ["[[controller]]", f'label = "{label}"', 'kind = "mppi"', f'cost = "{cost}"', f"samples = {per_iter}",
                "iterations = 3", "target_ess = 300", "threads = 2",
                f'description = "{desc}, {{iterations}} iterations of {{samples}} samples, ESS {{target_ess}}"', ""]
    return "\n".join(out)


def main(argv):
    outdir = argv[1] if len(argv) > 1 and "=" not in argv[1] else "suites"
    ks = dict(DEFAULT_K)
    for a in argv[1:]:
        if "=" in a:
            n, k = a.split("=")
            ks[int(n)] = int(k)
    for n, k in sorted(ks.items()):
        if k <= 0:
            sys.exit(f"scaling_suites.py: no K for N = {n} (pass N=K)")
        open(f"{outdir}/scaling-n{n}.toml", "w").write(suite(n, k, SEEDS[n]))
        print(f"wrote {outdir}/scaling-n{n}.toml (K = {k})")


if __name__ == "__main__":
    main(sys.argv)
