"""The CPU ISA path of the fast MPPI from Python (MppiSettings.isa, docs/mppi.md "Backend"): the
module links the CLI's library, so it has the same paths; each runs, and they agree to float
rounding (not bit for bit: fused vs generic rollout)."""
import numpy as np
import pytest

import r2r


@pytest.fixture()
def sc():
    s = r2r.paper_tension_step()
    s.duration = 0.8
    return s


def test_isa_paths_are_reported_and_selectable(sc):
    built = r2r.mppi_isas_built().split()
    assert "portable" in built and r2r.mppi_backend() in built
    assert r2r.MppiSettings().isa == r2r.MppiIsa.auto
    s = r2r.MppiSettings(samples=300, horizon=5, isa="portable")
    assert s.isa == r2r.MppiIsa.portable and "isa=" in repr(s)
    with pytest.raises(r2r.ConfigError, match="MppiSettings.isa = .*must be one of"):  # the [mppi] isa rule
        r2r.MppiSettings(isa="sse9")
    model = sc.model()
    q = r2r.bryson_q(6, 30.0, 3e5, 0.01, 1.0)
    runs = {}
    for isa in built:
        c = r2r.MppiController(model, sc.dt, r2r.MppiSettings(samples=300, horizon=5, seed=4, isa=isa),
                               r2r.CostSpec.quadratic(q))
        tr = r2r.run_closed_loop(sc, c, seed=2)
        assert np.isfinite(tr.u).all()
        runs[isa] = tr.u[:5]
    if "avx512" in built and r2r.mppi_backend() == "avx512":
        np.testing.assert_allclose(runs["avx512"], runs["portable"], rtol=2e-3, atol=2e-3)
