"""Example 03 (Python): a controller written in Python, compared fairly with the C++ ones.

A decentralised proportional tension controller with the equilibrium feed-forward, as a subclass of
r2r.Controller: it runs in the same C++ closed loop and experiment runner (same plant noise per
seed) as the C++ PI and LMPC.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/03_python_controller.py [--quick]
"""
import sys

import numpy as np

import r2r


class PTension(r2r.Controller):
    """u_i = u_eq,i + kp (T_ref,i - T_i) + kv (v_ref,i - v_i)."""
    name = "py-p"
    horizon = 1  # reference points wanted

    def __init__(self, kp=30.0, kv=2000.0, u_max=50.0):
        super().__init__()  # required
        self.kp, self.kv, self.u_max = kp, kv, u_max

    def step(self, t, x, reference):
        n = x.size // 2
        u = reference.u_eq[0] + self.kp * (reference.T[0] - x[:n]) + self.kv * (reference.v[0] - x[n:])
        return np.clip(u, -self.u_max, self.u_max)


sc = r2r.paper_tension_step()
seeds = 2 if "--quick" in sys.argv else 5
if "--quick" in sys.argv:
    sc.duration = 1.5
res = r2r.run_experiment(sc, [r2r.ControllerSpec("py-p", factory=lambda seed: PTension()),
                              r2r.ControllerSpec("pi", kind="pi"), r2r.ControllerSpec("lmpc", kind="lmpc")], seeds)
for row in r2r.summary(res):
    s = row["stats"]
    print("%-6s conv. %.2f s  max dev. %5.1f %%  IAE %.3f N s  step median %.1f us" % (
        row["controller"], s["mean_convergence_time"]["mean"], s["mean_max_deviation_pct"]["mean"],
        s["mean_iae"]["mean"], 1e6 * s["compute_median"]["mean"]))
