"""Example 04 (Python): an MPPI cost term written in numpy.

The slack penalty of examples/02_custom_cost.cpp in Python: c(x) = sum_i max(0, (T_ref_i - band)
- T_i)^2. evaluate() gets each block of samples at one time step as zero-copy float32 views
(batch.T is (N, count)); it returns one cost per sample.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/04_python_cost_term.py [--quick]
"""
import sys

import numpy as np

import r2r


class SlackPenalty(r2r.CostTerm):
    name = "slack"

    def __init__(self, band):
        super().__init__()
        self.band = np.float32(band)

    def evaluate(self, batch):
        floor = batch.T_ref[:, None] - self.band  # (N, 1) [N]
        e = np.maximum(floor - batch.T, 0.0)  # (N, count)
        return (e * e).sum(axis=0)


sc = r2r.paper_tension_step()
k = 3000 if "--quick" in sys.argv else 10000
if "--quick" in sys.argv:
    sc.duration = 1.0
model = sc.model()
cost = r2r.CostSpec.quadratic(r2r.bryson_q(model.n, 30.0, 3e5, 0.01, 1.0))
cost.add(SlackPenalty(0.25), 300.0)
mppi = r2r.MppiController(model, sc.dt, r2r.MppiSettings(samples=k), cost)
tr = r2r.run_closed_loop(sc, mppi)
m = r2r.metrics(tr, sc)
print("MPPI (quadratic + Python slack term), K = %d: conv. %.2f s, max dev. %.1f %%, step median %.2f ms"
      % (k, m.mean_convergence_time, m.mean_max_deviation_pct, 1e3 * m.compute.median))
print("cost shares of the last step:", {n: round(s, 3) for n, s in mppi.diagnostics()["term_share"].items()})
