"""One meaning of `horizon` (issue 17): MppiSettings.horizon counts control moves like
make_controller(horizon=) and the file key; Algorithm 1's H = moves + 1 is the number of reference
points the controller asks for. Controller.n and diagnostics through the base class."""
import math

import numpy as np
import pytest

import r2r


@pytest.fixture()
def sc():
    s = r2r.paper_tension_step()
    s.duration = 0.8
    return s

def test_mppi_settings_horizon_is_moves_like_make_controller(sc):
    assert r2r.MppiSettings().horizon == 8
    built = r2r.make_controller(sc, "mppi", samples=64)  # the paper scenario: [mppi] horizon = 8
    assert built.settings.horizon == r2r.MppiSettings().horizon
    for moves in (3, 8):
        c = r2r.make_controller(sc, "mppi", samples=64, horizon=moves)
        assert c.settings.horizon == moves
        direct = r2r.MppiController(sc.model(), sc.dt, r2r.MppiSettings(samples=64, horizon=moves),
                                    r2r.CostSpec.quadratic(r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0)))
        assert direct.horizon == c.horizon == moves + 1  # reference points = Algorithm 1's H
        assert direct.horizon == r2r.make_controller(sc, "lmpc", horizon=moves).horizon
        c.reset()
        c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
        assert c.diagnostics()["controls"].shape == (moves, 6)


@pytest.mark.parametrize("kind", ["mppi", "mppi+kf", "lmpc", "lmpc+kf", "pi", "ff"])
def test_n_and_diagnostics_through_the_base(sc, kind):
    c = r2r.make_controller(sc, kind, samples=64)
    assert c.n == 6
    c.reset()
    c.step(0.0, sc.initial_state(), sc.reference_window(0, c.horizon))
    d = c.diagnostics()
    numbers = {k: v for k, v in d.items() if isinstance(v, float)}
    assert all(math.isfinite(v) for v in numbers.values())
    if kind.startswith("mppi"):
        assert 1.0 <= d["ess"] <= 64.0  # +kf too: the wrapper reports its inner controller's
    if kind.startswith("lmpc"):
        assert d["qp_iterations"] >= 0 and "qp_status" in d
    if kind == "ff":
        assert d == {}


def test_python_controller_n():
    class Declared(r2r.Controller):
        n = 3

        def step(self, t, x, reference):
            return np.zeros(3)

    class Undeclared(r2r.Controller):
        def step(self, t, x, reference):
            return np.zeros(len(x) // 2)

    assert Declared().n == 3 and Undeclared().n == 0


def test_closed_loop_refuses_another_n(sc):
    class Three(r2r.Controller):
        n = 3

        def step(self, t, x, reference):
            return np.zeros(3)

    with pytest.raises(r2r.ConfigError, match="has N = 3 rollers, the scenario has N = 6"):
        r2r.run_closed_loop(sc, Three())
