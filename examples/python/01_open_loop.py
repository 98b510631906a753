"""Example 01 (Python): open-loop runs of the paper's tension-step line from numpy.

The equilibrium torques of the reference, then the same torques with roller 3 boosted by 0.2 N m
from t = 0.5 s, and the model's discrete step and Jacobians at the equilibrium.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/01_open_loop.py [--quick]
"""
import sys

import numpy as np

import r2r

sc = r2r.paper_tension_step()
if "--quick" in sys.argv:
    sc.duration = 1.0
model = sc.model()
print(sc)

eq_run = r2r.simulate_open_loop(sc)  # the reference's equilibrium torques
u0 = sc.reference_at(0.0).u_eq


def torque(t):
    u = u0.copy()
    if t >= 0.5:
        u[2] += 0.2  # [N m]
    return u


boost = r2r.simulate_open_loop(sc, torque)
print("final tensions [N], equilibrium torques:", np.round(eq_run.T[-1], 2))
print("final tensions [N], roller 3 +0.2 N m:   ", np.round(boost.T[-1], 2))

eq = model.equilibrium(np.array([28, 36, 20, 40, 24, 32.0]), 0.01)
A, B = model.jacobians(eq.x, 0.01, sc.dt)
print("equilibrium speeds [m/s]:", eq.v)
print("spectral radius of A (dt = %.2f s): %.6f" % (sc.dt, max(abs(np.linalg.eigvals(A)))))
print("one noiseless step from the equilibrium moves the state by %.2e" % np.abs(model.step(eq.x, eq.u, 0.01, sc.dt) - eq.x).max())
