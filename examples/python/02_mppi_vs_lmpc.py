"""Example 02 (Python): MPPI vs LMPC on the paper's tension step, with a matplotlib figure.

Runs the scenario's MPPI (quadratic + L1, 3 iterations, target ESS 300, the paper's best variant
here) and LMPC for one seed, prints the paper's metrics and saves a figure of the web-3 tension
and the torques.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/02_mppi_vs_lmpc.py [--quick] [--out DIR]
"""
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import r2r  # noqa: E402

quick = "--quick" in sys.argv
out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv else (tempfile.mkdtemp() if quick else "out")
os.makedirs(out, exist_ok=True)
sc = r2r.paper_tension_step()
if quick:
    sc.duration = 1.0

runs = {
    "MPPI w/ L1 (3 it., ESS 300)": r2r.run(sc, "mppi", seed=1, cost="quadratic+l1", iterations=3, target_ess=300,
                                          samples=3000 if quick else 30000),
    "LMPC": r2r.run(sc, "lmpc", seed=1),
}
fig, (ax_t, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for label, tr in runs.items():
    m = r2r.metrics(tr, sc)
    print("%-28s conv. %.2f s  max dev. %.1f %%  step median %.1f us" % (
        label, m.mean_convergence_time, m.mean_max_deviation_pct, 1e6 * m.compute.median))
    ax_t.plot(tr.t, tr.T[:, 2], label=label)
    ax_u.plot(tr.t, tr.u[:, 2], label=label)
ax_t.plot(tr.t, tr.T_ref[:, 2], "k--", lw=0.8, label="reference")
ax_t.set_ylabel("T3 [N]")
ax_u.set_ylabel("u3 [N m]")
ax_u.set_xlabel("t [s]")
ax_t.legend(fontsize=8)
path = os.path.join(out, "mppi_vs_lmpc.png")
fig.tight_layout()
fig.savefig(path, dpi=120)
print("wrote", path)
