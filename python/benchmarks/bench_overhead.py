"""Overhead of Python-defined controllers and cost terms against their C++ equivalents.

    PYTHONPATH=build/release/python /usr/bin/python3 python/benchmarks/bench_overhead.py [--repeats R] [--samples K]

Prints medians over the control steps of closed-loop runs of the paper's tension step (each run's
recorded step() wall time; the closed loop is C++), and their ratios, all measured in this run:
  * controller: a Python subclass of r2r.Controller vs the C++ controller with the same law
    (feed-forward = "ff"; proportional + speed loop vs C++ "pi");
  * cost term: MPPI (1 thread) with quadratic + a numpy L1 term vs quadratic + the C++ L1Tension
    (fused into the rollout) and vs the C++ TensionBand(0) (the same criterion as a generic term);
  * calling C++ controllers from a Python loop (Controller.step) vs the C++ closed loop.
docs/python.md has the numbers of the last run and the command.
"""
import statistics
import sys
import time

import numpy as np

import r2r


def arg(name, default):
    return type(default)(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


REPEATS = arg("--repeats", 3)
K = arg("--samples", 30000)


class PyFF(r2r.Controller):
    horizon = 1

    def __init__(self):
        super().__init__()

    def step(self, t, x, reference):
        return reference.u_eq[0]


class PyPK(r2r.Controller):
    horizon = 1

    def __init__(self):
        super().__init__()

    def step(self, t, x, reference):
        n = x.size // 2
        return np.clip(reference.u_eq[0] + 30.0 * (reference.T[0] - x[:n]) + 2000.0 * (reference.v[0] - x[n:]), -50, 50)


class PyL1(r2r.CostTerm):
    name = "py_l1"

    def __init__(self):
        super().__init__()

    def evaluate(self, b):
        return np.abs(b.T - b.T_ref[:, None]).sum(axis=0)


def step_median(sc, make):
    meds = []
    for _ in range(REPEATS):
        tr = r2r.run_closed_loop(sc, make())
        meds.append(float(np.median(tr.compute_time)))
    return statistics.median(meds)


def mppi(sc, term):
    q = r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0)
    cost = r2r.CostSpec.quadratic(q)
    cost.add(term, 100 * q[0])
    return r2r.MppiController(sc.model(), sc.dt, r2r.MppiSettings(samples=K, threads=1, u_min=[-50.0], u_max=[50.0]), cost)


def python_loop(sc, make):
    c = make()
    c.reset()
    x = sc.initial_state()
    t0 = time.perf_counter()
    for k in range(sc.steps):
        c.step(k * sc.dt, x, sc.reference_window(k, c.horizon))
    return (time.perf_counter() - t0) / sc.steps


def main():
    sc = r2r.paper_tension_step()
    sc.duration = 1.0
    rows = []
    a, b = step_median(sc, PyFF), step_median(sc, lambda: r2r.make_controller(sc, "ff"))
    rows.append(("controller: feed-forward, Python vs C++ ff", a, b))
    a, b = step_median(sc, PyPK), step_median(sc, lambda: r2r.make_controller(sc, "pi"))
    rows.append(("controller: P + speed loop (Python) vs C++ pi", a, b))
    a, b = step_median(sc, lambda: mppi(sc, PyL1())), step_median(sc, lambda: mppi(sc, r2r.L1Tension()))
    rows.append(("cost term: MPPI K=%d + numpy L1 vs + C++ L1Tension" % K, a, b))
    # TensionBand(0) is the same criterion through the generic (virtual-call) path, as the Python term.
    g = step_median(sc, lambda: mppi(sc, r2r.TensionBand(0.0)))
    rows.append(("  same, vs + C++ TensionBand(0) (= L1, generic path)", a, g))
    blocks = mppi(sc, r2r.L1Tension()).block_size
    a = python_loop(sc, lambda: r2r.make_controller(sc, "lmpc"))
    b = step_median(sc, lambda: r2r.make_controller(sc, "lmpc"))
    rows.append(("Controller.step from a Python loop vs C++ loop (lmpc)", a, b))
    print("%-56s %12s %10s %12s %8s" % ("case (median step time)", "python [us]", "c++ [us]", "extra [us]", "ratio"))
    for name, p, c in rows:
        print("%-56s %12.1f %10.2f %12.1f %8.1f" % (name, 1e6 * p, 1e6 * c, 1e6 * (p - c), p / c))
    per_call = (rows[3][1] - rows[3][2]) / ((K + blocks - 1) // blocks * 9)
    print("Python cost term: %d calls per step (blocks of %d samples x 9 time indices), %.1f us extra per call"
          % ((K + blocks - 1) // blocks * 9, blocks, 1e6 * per_call))


if __name__ == "__main__":
    main()
