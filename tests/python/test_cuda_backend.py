"""The MPPI backend keyword from Python: the module links the library the CLI links, so
backend="cuda" is refused with the message of MppiSettings::validate where the library has no CUDA
backend, or of the engine where no device is usable; "cpu" is the default stream."""
import pytest

import r2r


def test_cuda_backend_is_refused_clearly_and_cpu_is_the_default(short_scenario_file):
    sc = r2r.Scenario.load(short_scenario_file)
    if not r2r.mppi_cuda_compiled():
        with pytest.raises(r2r.ConfigError, match='mppi.backend = "cuda": this build has no CUDA backend'):
            r2r.make_controller(sc, "mppi", samples=64, horizon=4, backend="cuda")
    elif r2r.mppi_cuda_devices() == 0:
        with pytest.raises(r2r.ConfigError, match='mppi.backend: "cuda": no usable CUDA device'):
            r2r.make_controller(sc, "mppi", samples=64, horizon=4, backend="cuda")
    with pytest.raises(r2r.ConfigError, match="must be one of"):
        r2r.make_controller(sc, "mppi", samples=64, horizon=4, backend="gpu")
    a = r2r.run_closed_loop(sc, r2r.make_controller(sc, "mppi", samples=64, horizon=4, backend="cpu"))
    b = r2r.run_closed_loop(sc, r2r.make_controller(sc, "mppi", samples=64, horizon=4))
    assert list(a.u[-1]) == list(b.u[-1])
