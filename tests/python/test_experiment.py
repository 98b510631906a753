"""The experiment runner from Python: job order, common random numbers, worker-count invariance,
equality with single runs, Python controllers in the runner, failures."""
import pickle

import numpy as np
import pytest

import r2r

from test_controllers import PyFeedForward


@pytest.fixture()
def scenarios():
    a = r2r.paper_tension_step()
    b = r2r.paper_speed_up()
    for s in (a, b):
        s.duration = 0.7
    return [a, b]


SPECS = [
    r2r.ControllerSpec("pi", kind="pi"),
    r2r.ControllerSpec("lmpc", kind="lmpc"),
    r2r.ControllerSpec("mppi_small", kind="mppi", samples=400),
    r2r.ControllerSpec("py_ff", factory=lambda seed: PyFeedForward()),
]


def test_runner_matches_single_runs_and_is_worker_invariant(scenarios):
    r1 = r2r.run_experiment(scenarios, SPECS, [3, 4], workers=1)
    r2 = r2r.run_experiment(scenarios, SPECS, [3, 4], workers=2)
    assert len(r1.runs) == 16 and r1.failed() == 0 and r2.workers == 2
    assert [(j.scenario, j.controller, j.seed) for j in r1.runs][:3] == [
        ("paper-tension-step", "pi", 3), ("paper-tension-step", "pi", 4), ("paper-tension-step", "lmpc", 3)]
    assert r2r.summary(r1, deterministic=True) == r2r.summary(r2, deterministic=True)
    for a, b in zip(r1.runs, r2.runs):
        np.testing.assert_array_equal(a.trajectory.u, b.trajectory.u)
    # A job is the single run with the same seed (the CLI's --seed for both plant and controller).
    job = r1.find("paper-speed-up", "mppi_small", 4)
    single = r2r.run(scenarios[1], "mppi", seed=4, samples=400)
    np.testing.assert_array_equal(job.trajectory.x, single.x)
    ja, sa = job.metrics.to_dict(), r2r.metrics(single, scenarios[1]).to_dict()
    ja.pop("compute"), sa.pop("compute")  # wall-clock step times
    assert ja == sa
    # Common random numbers: the open-loop-like ff runs of a seed see the same noise in both runners.
    ff = r1.find("paper-tension-step", "py_ff", 3).trajectory
    np.testing.assert_array_equal(ff.x, r2r.run(scenarios[0], "ff", seed=3).x)


def test_groups_aggregate_like_cpp(scenarios):
    r = r2r.run_experiment(scenarios[:1], ["pi"], 3, keep_trajectories=False)
    assert all(j.trajectory is None for j in r.runs)
    (g,) = r.groups()
    stats = r2r.aggregate([j.metrics for j in r.runs])
    assert g.stats == stats and g.stats.runs == 3
    vals = [j.metrics.mean_convergence_time for j in r.runs]
    assert g.stats.mean_convergence_time.mean == pytest.approx(np.mean(vals), rel=1e-12)
    assert g.stats.mean_convergence_time.std == pytest.approx(np.std(vals, ddof=1), rel=1e-9)
    back = pickle.loads(pickle.dumps(r))
    assert r2r.summary(back) == r2r.summary(r)


def test_failures(scenarios):
    class Boom(r2r.Controller):
        def step(self, t, x, reference):
            raise RuntimeError("boom")

    specs = [r2r.ControllerSpec("pi", kind="pi"), r2r.ControllerSpec("boom", factory=lambda s: Boom())]
    with pytest.raises(RuntimeError, match="boom"):
        r2r.run_experiment(scenarios[:1], specs, 1)
    r = r2r.run_experiment(scenarios[:1], specs, 2, stop_on_error=False)
    assert r.failed() == 2 and "boom" in r.runs[2].error and r.runs[0].ok
    with pytest.raises(RuntimeError, match="must return an r2r.Controller"):
        r2r.run_experiment(scenarios[:1], [("bad", lambda s: 42)], 1)
    with pytest.raises(r2r.ConfigError, match="unknown setting"):
        r2r.run_experiment(scenarios[:1], [r2r.ControllerSpec("m", kind="mppi", sampels=3)], 1)
    with pytest.raises(r2r.ConfigError, match="unknown controller"):
        r2r.ControllerSpec("x", kind="mpc")
    with pytest.raises(r2r.ConfigError, match="seeds"):
        r2r.run_experiment(scenarios[:1], ["pi"], 0)


def test_progress_callback(scenarios):
    seen = []
    r2r.run_experiment(scenarios[:1], ["pi", "ff"], 2, workers=2, progress=lambda d, t, e, f: seen.append((d, t)))
    assert seen[0] == (0, 4) and seen[-1] == (4, 4)
