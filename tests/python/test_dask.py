"""The runner over a real dask.distributed LocalCluster (2 worker processes): the same summary as
the single-process run."""
import pytest

import r2r

distributed = pytest.importorskip("distributed", reason="python3-distributed is not installed")
import r2r.dask  # noqa: E402
from test_controllers import PyFeedForward  # noqa: E402


def make_py_ff(seed):
    # Module-level, so the workers import it (tests/python is on their PYTHONPATH, conftest.py).
    return PyFeedForward()


class Boom(r2r.Controller):
    def step(self, t, x, reference):
        raise RuntimeError("boom at %g s" % t)


def make_boom(seed):
    return Boom()


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                       silence_logs=40)
    c = distributed.Client(cluster, timeout=60)
    yield c
    c.close()
    cluster.close()


def test_dask_summary_equals_single_process(client):
    a = r2r.paper_tension_step()
    b = r2r.Scenario.load(r2r._SCENARIO_DIR + "/paper-speed-up.toml")
    for s in (a, b):
        s.duration = 0.7
    specs = [r2r.ControllerSpec("pi", kind="pi"), r2r.ControllerSpec("lmpc", kind="lmpc"),
             r2r.ControllerSpec("mppi", kind="mppi", samples=500, cost="quadratic+l1"),
             r2r.ControllerSpec("py_ff", factory=make_py_ff)]
    local = r2r.run_experiment([a, b], specs, 3, workers=1)
    for shard in (1, 4):
        dist = r2r.dask.run_experiment(client, [a, b], specs, 3, shard_size=shard, keep_trajectories=True, timeout=120)
        assert dist.workers == 2 and len(dist.runs) == 24 and dist.failed() == 0
        assert r2r.summary(dist, deterministic=True) == r2r.summary(local, deterministic=True)
        for x, y in zip(local.runs, dist.runs):
            assert (x.scenario, x.controller, x.seed) == (y.scenario, y.controller, y.seed)
            assert x.trajectory.to_csv().split("\n")[1].split(",")[:20] == y.trajectory.to_csv().split("\n")[1].split(",")[:20]
            assert x.metrics.to_dict()["spans"] == y.metrics.to_dict()["spans"]


def test_dask_failures_are_raised(client):
    a = r2r.paper_tension_step()
    a.duration = 0.6
    specs = [r2r.ControllerSpec("boom", factory=make_boom)]  # every job raises inside its closed loop
    r = r2r.dask.run_experiment(client, [a], specs, 2, stop_on_error=False, timeout=60)
    assert r.failed() == 2 and "boom" in r.runs[0].error
    with pytest.raises(RuntimeError, match="job 0"):
        r2r.dask.run_experiment(client, [a], specs, 1, timeout=60)
    with pytest.raises(r2r.ConfigError, match="samples"):
        r2r.dask.run_experiment(client, [a], [r2r.ControllerSpec("m", kind="mppi", samples=-1)], 1)
