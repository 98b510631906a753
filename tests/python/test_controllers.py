"""Controllers from Python: step()/reset() with diagnostics, settings objects, make_controller's
overrides, bad input, and Python-defined controllers in the C++ closed loop."""
import numpy as np
import pytest

import r2r


@pytest.fixture()
def sc():
    s = r2r.paper_tension_step()
    s.duration = 0.8
    return s


def window(sc, k, ctrl):
    return sc.reference_window(k, ctrl.horizon)


@pytest.mark.parametrize("kind", ["mppi", "lmpc", "lmpc-l1", "pi", "ff"])
def test_step_returns_torques_and_diagnostics(sc, kind):
    c = r2r.make_controller(sc, kind, samples=500)
    c.reset()
    r = c.step(0.0, sc.initial_state(), window(sc, 0, c))
    assert r.u.shape == (6,) and np.isfinite(r.u).all() and r.status == "ok" and r.compute_time_s > 0
    d = c.diagnostics()
    if kind == "mppi":
        assert d["ess"] >= 1 and abs(sum(d["term_share"].values()) - 1) < 1e-6 and d["controls"].shape == (8, 6)
    if kind.startswith("lmpc"):
        assert d["qp_status"] == "solved" and d["plan"].shape == (9, 6)
    if kind == "pi":
        assert d["integrators"].shape == (6,)


def test_step_matches_closed_loop_first_row(sc):
    c = r2r.make_controller(sc, "lmpc")
    r = c.step(0.0, sc.initial_state(), window(sc, 0, c))
    tr = r2r.run_closed_loop(sc, c)
    np.testing.assert_array_equal(r.u, tr.u[0])


def test_bad_step_input(sc):
    c = r2r.make_controller(sc, "lmpc")
    ref = window(sc, 0, c)
    x = sc.initial_state()
    with pytest.raises(r2r.ConfigError, match="shape"):
        c.step(0.0, x[:5], ref)
    with pytest.raises(r2r.ConfigError, match="finite"):
        c.step(0.0, np.where(np.arange(12) == 3, np.nan, x), ref)
    with pytest.raises(r2r.ConfigError, match="empty"):
        c.step(0.0, x, [])
    with pytest.raises(TypeError):
        c.step(0.0, x, "reference")
    with pytest.raises(r2r.ConfigError, match="spans"):
        c.step(0.0, x, r2r.Scenario.from_toml(
            open(sc_path("paper-tension-step")).read().replace("n = 6", "n = 3")
            .replace("tension = [28, 36, { step_at = 0.5, from = 20, to = 44 }, 40, 24, 32]", "tension = [28, 36, 30]"),
            "n3").reference_window(0, 1))
    # allow_invalid hands the NaN to the controller: its safe control, flagged.
    r = c.step(0.0, np.full(12, np.nan), ref, allow_invalid=True)
    assert r.status == "invalid_state" and np.isfinite(r.u).all()


def sc_path(name):
    import os
    return os.path.join(os.path.dirname(r2r.__file__), "scenarios", name + ".toml")


@pytest.mark.parametrize("kw,msg", [
    ({"sample": 10}, "unknown setting 'sample'"),
    ({"samples": 0}, "samples = 0"),
    ({"samples": 2.5}, "integer"),
    ({"cost": "l2"}, "cost"),
    ({"target_ess": -1}, "target_ess"),
    ({"lambda": 0}, "lambda"),
    ({"threads": 1000}, "threads"),
])
def test_bad_overrides(sc, kw, msg):
    with pytest.raises(r2r.ConfigError, match=msg):
        r2r.make_controller(sc, "mppi", **kw)


def test_unknown_controller(sc):
    with pytest.raises(r2r.ConfigError, match="unknown controller"):
        r2r.make_controller(sc, "mpc")
    assert "nmpc" in r2r.controller_kinds() if r2r.HAVE_NMPC else "nmpc" not in r2r.controller_kinds()


def test_overrides_reach_the_settings(sc):
    c = r2r.make_controller(sc, "mppi", samples=777, iterations=3, target_ess=50, threads=2, **{"lambda": 2.0})
    s = c.settings
    assert (s.samples, s.iterations, s.target_ess, s.threads, s.lambda_) == (777, 3, 50.0, 2, 2.0)
    assert "samples=777" in repr(c)
    l1 = r2r.make_controller(sc, "lmpc-l1", r_scale=3.0, horizon=5)
    assert l1.settings.r_scale == 3.0 and l1.settings.horizon == 5 and l1.settings.q_l1 > 0


def test_settings_objects_and_direct_construction(sc):
    model = sc.model()
    s = r2r.MppiSettings(samples=400, horizon=6, cost_integration="literal", u_min=[-50.0], u_max=[50.0])
    assert s.cost_integration == r2r.CostIntegration.literal and "horizon=6" in repr(s)
    with pytest.raises(r2r.ConfigError, match="unknown setting 'sample'"):
        r2r.MppiSettings(sample=3)
    with pytest.raises(r2r.ConfigError, match=r"MppiSettings\.fill = \"sideways\": must be one of"):  # the [mppi] fill rule
        r2r.MppiSettings(fill="sideways")
    with pytest.raises(r2r.ConfigError, match="wrong type"):
        r2r.PiSettings(kp="high")
    q = r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0)
    mppi = r2r.MppiController(model, sc.dt, s, r2r.CostSpec.quadratic(q))
    assert mppi.horizon == 7  # 6 control moves: 7 reference points (Algorithm 1's H)
    with pytest.raises(r2r.ConfigError, match="mppi.samples"):
        r2r.MppiController(model, sc.dt, r2r.MppiSettings(samples=0), r2r.CostSpec.quadratic(q))
    pi = r2r.PiController(model, sc.dt, r2r.PiSettings(kp=[10.0], anti_windup="clamping"))
    lm = r2r.LmpcController(model, sc.dt, r2r.LmpcSettings(variant="l1", horizon=4))
    assert lm.name == "lmpc-l1" and pi.name == "pi"
    for c in (mppi, pi, lm):
        tr = r2r.run_closed_loop(sc, c, seed=2)
        assert np.isfinite(tr.u).all() and tr.steps == 80
    with pytest.raises(r2r.ConfigError, match=r"cost.stage\[0\] \(quadratic\): q has 4 entries"):
        r2r.MppiController(model, sc.dt, s, r2r.CostSpec.quadratic([1.0] * 4))
    with pytest.raises(r2r.ConfigError, match="controller: has N = 3"):
        r2r.run_closed_loop(sc, r2r.PiController(r2r.LineModel(r2r.LineParams.paper(3)), sc.dt))
    with pytest.raises(r2r.ConfigError, match="pi.kp"):
        r2r.PiController(model, sc.dt, r2r.PiSettings(kp=[1.0, 2.0]))


def test_settings_pickle():
    import pickle
    s = r2r.LmpcSettings(horizon=4, q_l1=3.0)
    assert repr(pickle.loads(pickle.dumps(s))) == repr(s)


class PyFeedForward(r2r.Controller):
    """The C++ 'ff' controller written in Python."""
    name = "py-ff"
    horizon = 1

    def __init__(self):
        super().__init__()
        self.calls = 0
        self.resets = 0

    def reset(self):
        self.resets += 1

    def step(self, t, x, reference):
        self.calls += 1
        assert x.shape == (12,) and reference.u_eq.shape == (1, 6)
        return reference.u_eq[0]


def test_python_controller_equals_cpp_equivalent(sc):
    py = PyFeedForward()
    a = r2r.run_closed_loop(sc, py, seed=3)
    b = r2r.run_closed_loop(sc, r2r.make_controller(sc, "ff"), seed=3)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
    assert py.calls == 80 and py.resets == 1 and py.name == "py-ff"


class PyPi(r2r.Controller):
    """Proportional tension control with a horizon method and default name."""

    def horizon(self):
        return 3

    def step(self, t, x, reference):
        assert len(reference) == 3 and reference.T.shape == (3, 6)
        return reference.u_eq[0] + 5.0 * (reference.T[0] - x[:6])


def test_python_controller_method_attributes(sc):
    c = PyPi()
    tr = r2r.run_closed_loop(sc, c)
    assert np.isfinite(tr.u).all()
    m = r2r.metrics(tr, sc)
    assert m.mean_max_deviation_pct > 0


class Broken(r2r.Controller):
    def __init__(self, mode):
        super().__init__()
        self.mode = mode

    def step(self, t, x, reference):
        if self.mode == "raise":
            raise KeyError("my bug")
        if self.mode == "shape":
            return np.zeros(4)
        if self.mode == "nan":
            return np.full(6, np.nan)
        return "torque"


@pytest.mark.parametrize("mode,exc,msg", [
    ("raise", KeyError, "my bug"),
    ("shape", r2r.ConfigError, "shape"),
    ("nan", r2r.ConfigError, "finite"),
    ("type", TypeError, "1-D array"),
])
def test_python_controller_errors_raise(sc, mode, exc, msg):
    with pytest.raises(exc, match=msg):
        r2r.run_closed_loop(sc, Broken(mode))


def test_forgotten_super_init(sc):
    class NoInit(r2r.Controller):
        def __init__(self):
            pass

        def step(self, t, x, reference):
            return reference.u_eq[0]
    with pytest.raises(TypeError):
        r2r.run_closed_loop(sc, NoInit())


@pytest.mark.skipif(not r2r.HAVE_NMPC, reason="built without Ipopt")
def test_nmpc_builds_from_lmpc_settings(sc):
    c = r2r.make_controller(sc, "nmpc")
    r = c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
    assert np.isfinite(r.u).all() and "plan" in r.diagnostics


def test_gil_is_released_while_cpp_runs(sc):
    import threading
    import time
    s = r2r.paper_tension_step()
    c = r2r.make_controller(s, "mppi", samples=30000, threads=1)  # 300 steps of ~1 ms or more
    done = threading.Event()
    stamps = []

    def tick():
        while not done.is_set():
            stamps.append(time.monotonic())
            time.sleep(0.001)

    th = threading.Thread(target=tick)
    th.start()
    try:
        t0 = time.monotonic()
        r2r.run_closed_loop(s, c)
        t1 = time.monotonic()
    finally:
        done.set()
        th.join()
    # The Python thread ran throughout the C++ run (held GIL: at most one switch interval of it).
    # (Loose bounds: the machine may be loaded.)
    buckets = {int((t - t0) / 0.05) for t in stamps if t0 <= t <= t1}
    assert t1 - t0 > 0.1 and len(buckets) >= max(3, 0.3 * (t1 - t0) / 0.05), (t1 - t0, len(buckets))


class Clipped(r2r.Controller):
    """A Python safety layer around a C++ controller: hands its window on, clips the torques."""

    def __init__(self, inner, limit):
        super().__init__()
        self.inner, self.limit = inner, limit

    def horizon(self):
        return self.inner.horizon

    def reset(self):
        self.inner.reset()

    def step(self, t, x, reference):
        return np.clip(self.inner.step(t, x, reference).u, -self.limit, self.limit)


def test_python_controller_wrapping_a_cpp_one(sc):
    wide = r2r.run_closed_loop(sc, Clipped(r2r.make_controller(sc, "lmpc"), 1e9), seed=2)
    plain = r2r.run_closed_loop(sc, r2r.make_controller(sc, "lmpc"), seed=2)
    np.testing.assert_array_equal(wide.u, plain.u)  # the window round trip is exact
    tight = r2r.run_closed_loop(sc, Clipped(r2r.make_controller(sc, "lmpc"), 1.0), seed=2)
    assert np.abs(tight.u).max() <= 1.0


def test_torque_activity_metrics_match_the_trajectory(sc):
    """torque_tv, du_max and torque_limit_steps (docs/metrics.md "Torque activity") from the
    trajectory's own torques, with numpy: the changes at every row from the event row on."""
    tr = r2r.run_closed_loop(sc, r2r.make_controller(sc, "pi"))
    k_e = int(np.searchsorted(tr.t, sc.event_time - 1e-9))
    du = np.abs(np.diff(tr.u, axis=0))[k_e - 1:]  # rows k_e..K-1, each from its predecessor
    hi = float(np.max(tr.u[k_e:, 0]))  # a limit that roller 1 touches at least once
    m = r2r.metrics(tr, sc, u_min=[-50.0], u_max=[hi, 50.0, 50.0, 50.0, 50.0, 50.0])
    np.testing.assert_allclose([s.torque_tv for s in m.spans], du.sum(axis=0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose([s.du_max for s in m.spans], du.max(axis=0), rtol=1e-12, atol=1e-12)
    assert m.mean_torque_tv == pytest.approx(du.sum(axis=0).mean(), rel=1e-12)
    assert m.du_max == pytest.approx(du.max(), rel=1e-12)
    assert m.spans[0].torque_limit_steps == int(np.sum(tr.u[k_e:, 0] >= hi - 1e-9 * max(1.0, abs(hi))))
    assert m.spans[0].torque_limit_steps >= 1 and m.torque_limit_steps == sum(s.torque_limit_steps for s in m.spans)
    assert r2r.metrics(tr, sc).torque_limit_steps == 0  # no limits given: none counted
    assert m.max_abs_deviation == pytest.approx(max(s.max_abs_deviation for s in m.spans))
