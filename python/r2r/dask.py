"""Experiments on a Dask cluster: r2r.dask.run_experiment(client, scenarios, controllers, seeds).

Each task runs one shard of consecutive jobs (shard_size jobs; 1 = one task per run) with the C++
runner on one thread of a worker; the client gathers the JobResults in job order into an
ExperimentResult, so r2r.summary() and ExperimentResult.groups() aggregate them with the same C++
code as the single-process runner. Results depend on the job list only (common random numbers:
plant seed = job seed; controllers built by name get the CLI's seed), not on the cluster.

Workers must be able to import r2r (PYTHONPATH=<build dir>/python, or install it; docs/python.md).
Scenarios travel as their TOML text plus the changed fields; Python controller factories travel
with cloudpickle (define them in an importable module).
"""
import time

from . import _r2r
from ._experiment import make_jobs


def _run_shard(shard, keep_trajectories, metric_options):
    # On a worker: the C++ runner, one thread, failures recorded (the client decides what to raise).
    result = _r2r._run_experiment(list(shard), 1, _r2r.MetricOptions(**metric_options), keep_trajectories, False, None)
    return list(result.runs)


def run_experiment(client, scenarios, controllers, seeds, *, shard_size=1, keep_trajectories=False,
                   stop_on_error=True, timeout=None, **metric_options):
    """run_experiment(client, scenarios, controllers, seeds, *, shard_size=1, ...) -> ExperimentResult.

    client: a dask.distributed.Client. shard_size: jobs per task (1: one task per run). The other
    arguments are those of r2r.run_experiment; timeout [s] bounds the gather (None: no bound).
    stop_on_error raises the first failed job (in job order) after all tasks have finished.
    """
    if int(shard_size) < 1:
        raise _r2r.ConfigError("shard_size = %r: must be >= 1" % (shard_size,))
    jobs = make_jobs(scenarios, controllers, seeds)
    shards = [jobs[i:i + int(shard_size)] for i in range(0, len(jobs), int(shard_size))]
    t0 = time.monotonic()
    futures = client.map(_run_shard, shards, keep_trajectories=bool(keep_trajectories),
                         metric_options=dict(metric_options), pure=False)
    try:
        parts = client.gather(futures) if timeout is None else _gather(client, futures, timeout)
    finally:
        for f in futures:
            f.release()
    runs = [r for part in parts for r in part]
    workers = len(client.scheduler_info().get("workers", {}))
    result = _r2r.ExperimentResult.from_runs(runs, workers, time.monotonic() - t0)
    if stop_on_error:
        for i, r in enumerate(result.runs):
            if not r.ok:
                raise RuntimeError("job %d (%s / %s / seed %d): %s" % (i, r.scenario, r.controller, r.seed, r.error))
    return result


def _gather(client, futures, timeout):
    from distributed import wait

    done = wait(futures, timeout=timeout)
    if done.not_done:
        raise TimeoutError("r2r.dask.run_experiment: %d of %d tasks unfinished after %s s"
                           % (len(done.not_done), len(futures), timeout))
    return client.gather(futures)
