"""Time inside a Python cost term's evaluate() (the numpy body) vs the whole run, per call, at K = 3000 and 30000.

    PYTHONPATH=build/release/python /usr/bin/python3 python/benchmarks/profile_cost_term.py
"""
import time, numpy as np, r2r, sys
class PyL1(r2r.CostTerm):
    name="py"
    def __init__(self):
        super().__init__(); self.t=0.0; self.n=0; self.counts=set()
    def evaluate(self, b):
        t0=time.perf_counter()
        r = np.abs(b.T - b.T_ref[:, None]).sum(axis=0)
        self.t += time.perf_counter()-t0; self.n+=1; self.counts.add(b.count)
        return r
sc=r2r.paper_tension_step(); sc.duration=0.3
for K in (3000, 30000):
    term=PyL1(); q=r2r.bryson_q(6,30.0,3e5,0.01,1.0); cost=r2r.CostSpec.quadratic(q); cost.add(term, 100*q[0])
    c=r2r.MppiController(sc.model(), sc.dt, r2r.MppiSettings(samples=K, threads=1), cost)
    t0=time.perf_counter(); tr=r2r.run_closed_loop(sc,c); T=time.perf_counter()-t0
    print(K, "calls/step", term.n/30, "body us/call %.1f"%(1e6*term.t/term.n), "total us/call %.1f"%(1e6*T/term.n), sorted(term.counts)[:3])
