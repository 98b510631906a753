"""Python MPPI cost terms: zero-copy views of the block's samples, the same closed loop as a C++
term, and errors reported as CallbackError (never a crash)."""
import numpy as np
import pytest

import r2r


@pytest.fixture()
def sc():
    s = r2r.paper_tension_step()
    s.duration = 0.7
    return s


class PyL1(r2r.CostTerm):
    """L1Tension in numpy: sum_i |T_i - T_ref_i|."""
    name = "py_l1"

    def __init__(self):
        super().__init__()
        self.calls = 0
        self.seen = set()

    def evaluate(self, b):
        self.calls += 1
        assert b.x.dtype == np.float32 and b.x.shape == (2 * b.n, b.count)
        assert not b.x.flags.owndata and not b.x.flags.writeable  # views into the MPPI buffers
        assert b.T.shape == (b.n, b.count) and b.x_ref.shape == (2 * b.n,)
        if b.terminal:
            assert b.du is None
        else:
            assert b.du.shape == (b.n, b.count)
        self.seen.add(b.time_index)
        return np.abs(b.T - b.T_ref[:, None]).sum(axis=0)


def mppi(sc, extra, threads=1):
    model = sc.model()
    s = r2r.MppiSettings(samples=2000, threads=threads, u_min=[-50.0], u_max=[50.0])
    q = r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0)
    cost = r2r.CostSpec.quadratic(q)
    if extra is not None:
        cost.add(extra, 100 * q[0])
    return r2r.MppiController(model, sc.dt, s, cost)


def test_python_term_tracks_the_cpp_term(sc):
    term = PyL1()
    c_py = mppi(sc, term)
    tr_py = r2r.run_closed_loop(sc, c_py, seed=4)
    tr_cpp = r2r.run_closed_loop(sc, mppi(sc, r2r.L1Tension()), seed=4)
    tr_none = r2r.run_closed_loop(sc, mppi(sc, None), seed=4)
    assert term.calls > 0 and term.seen == set(range(1, 10))
    assert "py_l1" in c_py.diagnostics()["term_share"]
    # float32 sums in another order: nearly the same run, and clearly not the run without the term.
    d_same = np.abs(tr_py.T - tr_cpp.T).max()
    d_other = np.abs(tr_none.T - tr_cpp.T).max()
    assert d_same < 0.05 * d_other, (d_same, d_other)
    one = r2r.L1Tension().reference_cost(np.r_[np.full(6, 31.0), np.zeros(6)], np.r_[np.full(6, 30.0), np.zeros(6)])
    assert one == pytest.approx(6.0)


def test_python_term_with_threads_is_thread_count_invariant(sc):
    a = r2r.run_closed_loop(sc, mppi(sc, PyL1(), threads=1), seed=5)
    b = r2r.run_closed_loop(sc, mppi(sc, PyL1(), threads=2), seed=5)
    np.testing.assert_array_equal(a.u, b.u)


def test_term_object_kept_alive_by_the_spec(sc):
    cost = r2r.CostSpec.quadratic(r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0))
    cost.add(PyL1(), 1.0)  # no other reference to the term
    import gc
    gc.collect()
    c = r2r.MppiController(sc.model(), sc.dt, r2r.MppiSettings(samples=300), cost)
    r = c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
    assert np.isfinite(r.u).all()
    assert cost.stage[1][0].name == "py_l1"


class Bad(r2r.CostTerm):
    def __init__(self, mode):
        super().__init__()
        self.mode = mode

    def evaluate(self, b):
        if self.mode == "raise":
            raise ValueError("criterion bug")
        if self.mode == "shape":
            return np.zeros(b.count + 1)
        if self.mode == "nan":
            return np.full(b.count, np.nan)
        if self.mode == "keep":
            Bad.kept = b
            return np.zeros(b.count)


@pytest.mark.parametrize("mode,msg", [("raise", "criterion bug"), ("shape", "batch.count"), ("nan", "non-finite")])
def test_bad_terms_raise_callback_error(sc, mode, msg):
    c = mppi(sc, Bad(mode), threads=2)
    with pytest.raises(r2r.CallbackError, match=msg):
        r2r.run_closed_loop(sc, c)
    with pytest.raises(r2r.CallbackError, match=msg):
        c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
    # the controller works again afterwards with a good state
    assert mppi(sc, PyL1()).step(0.0, sc.initial_state(), sc.reference_window(0, 9)).status == "ok"


def test_batch_used_after_the_call_raises(sc):
    c = mppi(sc, Bad("keep"))
    c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
    with pytest.raises(r2r.ConfigError, match="after evaluate"):
        Bad.kept.x


def test_missing_evaluate(sc):
    class NoEval(r2r.CostTerm):
        pass
    with pytest.raises(r2r.CallbackError, match="evaluate"):
        r2r.run_closed_loop(sc, mppi(sc, NoEval()))
