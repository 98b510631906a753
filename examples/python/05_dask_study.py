"""Example 05 (Python): a small study on a Dask cluster, and the same study in one process.

Both scenarios x (PI, LMPC, MPPI) x seeds on a LocalCluster with 2 worker processes (one task per
run); the summary is the single-process runner's. Use Client("tcp://scheduler:8786") for a real
cluster (its workers need the r2r package: docs/python.md).

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/05_dask_study.py [--quick]
"""
import sys

from distributed import Client, LocalCluster

import r2r
import r2r.dask

if __name__ == "__main__":
    quick = "--quick" in sys.argv
    scenarios = [r2r.paper_tension_step(), r2r.paper_speed_up()]
    for s in scenarios:
        s.duration = 1.0 if quick else 3.0
    specs = [r2r.ControllerSpec("pi", kind="pi"), r2r.ControllerSpec("lmpc", kind="lmpc"),
             r2r.ControllerSpec("mppi", kind="mppi", samples=1000 if quick else 30000)]
    seeds = 2 if quick else 10
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dist = r2r.dask.run_experiment(client, scenarios, specs, seeds)
    local = r2r.run_experiment(scenarios, specs, seeds, workers=1, keep_trajectories=False)
    same = r2r.summary(dist, deterministic=True) == r2r.summary(local, deterministic=True)
    for row in r2r.summary(dist):
        s = row["stats"]
        print("%-20s %-5s conv. %.2f +- %.2f s  max dev. %.1f %%" % (
            row["scenario"], row["controller"], s["mean_convergence_time"]["mean"], s["mean_convergence_time"]["std"],
            s["mean_max_deviation_pct"]["mean"]))
    print("%d runs on %d workers in %.1f s; summary identical to the single-process run: %s"
          % (len(dist.runs), dist.workers, dist.wall_time_s, same))
    sys.exit(0 if same else 1)
