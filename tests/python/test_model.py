"""LineModel and Plant from numpy, against independent oracles (finite differences, eq. 15)."""
import numpy as np
import pytest

import r2r


@pytest.fixture()
def model():
    return r2r.LineModel(r2r.LineParams.paper(6))


def test_equilibrium_is_a_fixed_point(model):
    eq = model.equilibrium(np.array([28, 36, 20, 40, 24, 32.0]), 0.01)
    assert np.abs(model.drift(eq.x, eq.u, 0.01)).max() < 1e-9
    np.testing.assert_allclose(model.step(eq.x, eq.u, 0.01, 0.01), eq.x, atol=1e-12)
    np.testing.assert_allclose(model.equilibrium_torque(eq.T, eq.v), eq.u)


def test_jacobians_match_finite_differences(model):
    rng = np.random.default_rng(3)
    eq = model.equilibrium(np.full(6, 30.0), 0.05)
    x = eq.x + rng.normal(size=12) * np.r_[np.full(6, 2.0), np.full(6, 1e-3)]
    u = eq.u + rng.normal(size=6)
    A, B = model.jacobians(x, 0.05, 0.01)
    assert A.shape == (12, 12) and B.shape == (12, 6)
    f = lambda xx, uu: model.step(xx, uu, 0.05, 0.01)  # noqa: E731
    for j in range(12):
        h = 1e-6 * max(1.0, abs(x[j]))
        e = np.zeros(12)
        e[j] = h
        np.testing.assert_allclose(A[:, j], (f(x + e, u) - f(x - e, u)) / (2 * h), rtol=1e-5, atol=1e-7)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-4
        np.testing.assert_allclose(B[:, j], (f(x, u + e) - f(x, u - e)) / 2e-4, rtol=1e-6, atol=1e-9)


def test_noise_enters_the_velocity_channel(model):
    eq = model.equilibrium(np.full(6, 30.0), 0.01)
    eps = np.arange(6, dtype=float)
    d = model.step(eq.x, eq.u, 0.01, 0.01, eps) - model.step(eq.x, eq.u, 0.01, 0.01)
    np.testing.assert_allclose(d[:6], 0, atol=1e-12)
    np.testing.assert_allclose(d[6:], model.b_c * eps * np.sqrt(0.01), rtol=1e-12)


@pytest.mark.parametrize("call", [
    lambda m: m.drift(np.zeros(11), np.zeros(6), 0.01),
    lambda m: m.drift(np.zeros((2, 12)), np.zeros(6), 0.01),
    lambda m: m.step(np.full(12, np.nan), np.zeros(6), 0.01, 0.01),
    lambda m: m.step(np.zeros(12), np.zeros(6), 0.01, -1.0),
    lambda m: m.jacobians(np.zeros(12), float("inf"), 0.01),
    lambda m: m.equilibrium(np.full(6, -5.0), 0.01),
    lambda m: m.step(np.zeros(12), np.zeros(6), 0.01, 0.01, np.zeros(3)),
])
def test_bad_input_raises(model, call):
    with pytest.raises(r2r.ConfigError):
        call(model)


def test_wrong_types_raise_type_error(model):
    with pytest.raises(TypeError):
        model.drift("abc", np.zeros(6), 0.01)
    with pytest.raises(TypeError):
        model.drift(np.zeros(12), np.zeros(6), "fast")


def test_bad_params():
    p = r2r.LineParams.paper(3)
    with pytest.raises(r2r.ConfigError, match=r"LineParams.J\[2\] = -1"):  # refused on assignment: [line] J's rule
        p.J = [1.0, -1.0, 1.0]
    p.J = [1.0, 1.0]  # each entry keeps the rule; the count (N) is the model's check
    with pytest.raises(r2r.ConfigError, match=r"line.J: has 2 entries"):
        r2r.LineModel(p)
    assert "n=3" in repr(r2r.LineParams.paper(3))


def test_plant_matches_model_step_without_noise(model):
    opt = r2r.PlantOptions()
    opt.noise = False
    plant = r2r.Plant(r2r.LineParams.paper(6), opt)
    eq = model.equilibrium(np.full(6, 30.0), 0.01)
    x = eq.x + 0.5
    plant.reset(x)
    plant.advance(eq.u, 0.01, 0.01)
    np.testing.assert_array_equal(plant.state, model.step(x, eq.u, 0.01, 0.01))
    assert plant.step_index == 1
    with pytest.raises(r2r.ConfigError):
        plant.advance(np.zeros(2), 0.01, 0.01)
