"""Property-based tests of the Python API (Hypothesis): settings validation accepts exactly the
documented ranges and names the field when it refuses; controllers never return a non-finite or
out-of-limit torque, whatever the measured state; eq. (15) equilibria are fixed points of the model
step and match an independent numpy evaluation; scenarios built from TOML read back the values
written and the schedules' piecewise-linear set-points, and a trajectory's CSV reads back its arrays.

Deterministic (derandomize=True: the examples follow from the test's source) and small."""
import math
import pickle
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import r2r

FAST = settings(max_examples=100, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
any_float = st.floats(width=64)  # also nan and +-inf

# ---- settings: (class, field, value) -> accepted?  The rules of each validate() (docs/*.md). ----


def _positive(v):
    return math.isfinite(v) and v > 0


def _non_negative(v):
    return math.isfinite(v) and v >= 0


# field -> (strategy of values, predicate of validity, name in the message)
MPPI_FIELDS = {
    "samples": (st.integers(-5, 50), lambda v: v >= 1, "mppi.samples"),
    "horizon": (st.integers(-3, 12), lambda v: v >= 2, "mppi.horizon"),  # control moves; the [mppi] key's rule
    "lambda_": (any_float, _positive, "mppi.lambda"),
    "nu": (any_float, _positive, "mppi.nu"),
    "iterations": (st.integers(-3, 5), lambda v: v >= 1, "mppi.iterations"),
    "threads": (st.integers(-3, 300), lambda v: 1 <= v <= 256, "mppi.threads"),
    # target_ess: 0 (off) or in [1, samples = 50]
    "target_ess": (any_float, lambda v: v == 0 or (math.isfinite(v) and 1 <= v <= 50), "mppi.target_ess"),
    "exploration_std": (st.lists(any_float, min_size=1, max_size=1),
                        lambda v: _positive(v[0]), "mppi.exploration_std[1]"),
}
PI_FIELDS = {
    "kp": (st.lists(any_float, min_size=1, max_size=1), lambda v: _non_negative(v[0]), "pi.kp[1]"),
    "ki": (st.lists(any_float, min_size=1, max_size=1), lambda v: _non_negative(v[0]), "pi.ki[1]"),
    "kv": (st.lists(any_float, min_size=1, max_size=1), lambda v: _non_negative(v[0]), "pi.kv[1]"),
    "tracking_time": (any_float, _non_negative, "pi.tracking_time"),
}
LMPC_FIELDS = {
    "horizon": (st.integers(-3, 12), lambda v: v >= 2, "lmpc.horizon"),
    "terminal_weight": (any_float, _positive, "lmpc.terminal_weight"),
    "r_weight": (any_float, _positive, "lmpc.r_weight"),
    "r_scale": (any_float, _positive, "lmpc.r_scale"),
    "q_l1": (any_float, _non_negative, "lmpc.q_l1"),
    "l1_regularization": (any_float, lambda v: math.isfinite(v) and 0 < v < 1, "lmpc.l1_regularization"),
    "du_max": (st.lists(any_float, min_size=1, max_size=1), lambda v: _positive(v[0]), "lmpc.du_max[1]"),
}
SETTINGS = {"MppiSettings": (r2r.MppiSettings, MPPI_FIELDS, {"samples": 50}),
            "PiSettings": (r2r.PiSettings, PI_FIELDS, {}),
            "LmpcSettings": (r2r.LmpcSettings, LMPC_FIELDS, {})}


@st.composite
def setting_case(draw):
    cls_name = draw(st.sampled_from(sorted(SETTINGS)))
    cls, fields, base = SETTINGS[cls_name]
    field = draw(st.sampled_from(sorted(fields)))
    strategy, valid, name = fields[field]
    return cls_name, field, draw(strategy), valid, name


@FAST
@given(setting_case(), st.integers(1, 4))
def test_settings_accept_exactly_the_valid_range_and_name_the_field(case, n):
    cls_name, field, value, valid, name = case
    cls, _, base = SETTINGS[cls_name]
    kw = dict(base)
    kw[field] = value
    # A value that breaks its key's rule is refused on assignment (naming Class.attr and the key),
    # one that breaks only validate()'s (the entry count, joint rules) by validate.
    if valid(value):
        cls(**kw).validate(n)
    else:
        with pytest.raises(r2r.ConfigError, match=re.escape(name) + "|" + re.escape(cls_name + "." + field)):
            cls(**kw).validate(n)


@FAST
@given(st.sampled_from(["mppi", "pi", "lmpc"]), finite, finite, st.integers(1, 3))
def test_torque_limits_must_be_ordered(kind, lo, hi, n):
    cls = {"mppi": r2r.MppiSettings, "pi": r2r.PiSettings, "lmpc": r2r.LmpcSettings}[kind]
    s = cls(u_min=[lo], u_max=[hi])
    if lo < hi:
        s.validate(n)
    else:
        with pytest.raises(r2r.ConfigError, match=re.escape(kind + ".u_")):
            s.validate(n)


# ---- controllers on hostile states ----

def _toml_list(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


@st.composite
def limited_scenario(draw):
    n = draw(st.integers(1, 3))
    lo = [draw(st.floats(-20.0, 5.0)) for _ in range(n)]
    hi = [a + draw(st.floats(0.05, 40.0)) for a in lo]
    tension = [draw(st.floats(10.0, 50.0)) for _ in range(n)]
    text = ("name = 'p'\n[line]\nn = %d\n[simulation]\ndt = 0.01\nduration = 0.1\nevent_time = 0.0\n[reference]\nv0 = 0.01\n"
            "tension = %s\n[controller]\nu_min = %s\nu_max = %s\n" % (n, _toml_list(tension), _toml_list(lo), _toml_list(hi)))
    return r2r.Scenario.from_toml(text, "property.toml"), np.array(lo), np.array(hi)


hostile = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, 5e-324])


@st.composite
def measured_state(draw, x_eq):
    """Near the equilibrium (each entry scaled by 0.5..1.5), one hostile entry, or all hostile."""
    x = np.array([v * draw(st.floats(0.5, 1.5)) for v in x_eq])
    mode = draw(st.integers(0, 2))
    if mode == 1:
        x[draw(st.integers(0, x.size - 1))] = draw(hostile)
    elif mode == 2:
        x = np.array([draw(hostile) for _ in x_eq])
    return x


@settings(max_examples=40, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(limited_scenario(), st.data())
def test_controllers_never_emit_a_non_finite_or_out_of_limit_torque(case, data):
    sc, lo, hi = case
    x_eq = sc.initial_state()
    for kind in ("mppi", "lmpc", "lmpc-l1", "pi"):
        c = r2r.make_controller(sc, kind, samples=64, horizon=3)
        c.reset()
        window = sc.reference_window(0, c.horizon)
        for _ in range(3):
            x = data.draw(measured_state(x_eq))
            r = c.step(0.0, x, window, allow_invalid=True)
            assert np.isfinite(r.u).all()
            assert (r.u >= lo).all() and (r.u <= hi).all(), (kind, r.u, lo, hi)  # exactly within
            if not np.isfinite(x).all() or (np.abs(x) >= 1e300).any():  # outside |T| < EA, |v| < 1e3
                assert r.status == "invalid_state"


# ---- the model ----

@st.composite
def line(draw):
    n = draw(st.integers(1, 6))
    p = r2r.LineParams.paper(n)
    logu = lambda a, b: 10 ** draw(st.floats(math.log10(a), math.log10(b)))  # noqa: E731
    p.E = [logu(1e7, 1e10) for _ in range(n)]
    p.A = [logu(1e-6, 1e-4) for _ in range(n)]
    p.L = [draw(st.floats(0.2, 5.0)) for _ in range(n)]
    p.R = [draw(st.floats(0.02, 0.3)) for _ in range(n)]
    p.J = [logu(0.05, 5.0) for _ in range(n)]
    # f = 0 or >= 1e-3 (a subnormal f underflows f / J, which validation rightly refuses)
    p.f = [draw(st.one_of(st.just(0.0), st.floats(1e-3, 30.0))) for _ in range(n)]
    return p


@FAST
@given(line(), st.data())
def test_equilibrium_is_a_fixed_point_and_is_eq15(p, data):
    m = r2r.LineModel(p)
    n = len(p.E)
    ea = np.array(p.E) * np.array(p.A)
    T = np.array(data.draw(st.lists(st.floats(0.0, 0.05), min_size=n, max_size=n))) * ea.min()
    v0 = data.draw(st.floats(0.0, 5.0))
    dt = data.draw(st.floats(1e-4, 0.05))
    eq = m.equilibrium(T, v0)
    # Eq. (15) by numpy: v_i = (EA_i - T_{i-1}) / (EA_i - T_i) v_{i-1}, T_0 = 0.
    v, prev, Tp = np.empty(n), v0, 0.0
    for i in range(n):
        v[i] = (ea[i] - Tp) / (ea[i] - T[i]) * prev
        prev, Tp = v[i], T[i]
    np.testing.assert_allclose(eq.v, v, rtol=1e-13, atol=0)
    # u_i = f_i v_i / R_i + R_i (T_i - T_{i+1})
    Tn = np.r_[T[1:], 0.0]
    np.testing.assert_allclose(eq.u, np.array(p.f) * v / np.array(p.R) + np.array(p.R) * (T - Tn),
                               rtol=1e-12, atol=1e-12 * (1 + np.abs(eq.u).max()))
    x1 = m.step(eq.x, eq.u, v0, dt)
    scale = np.r_[ea * (np.abs(v) + np.abs(np.r_[v0, v[:-1]])) / np.array(p.L),
                  np.array(p.R) ** 2 * (T + Tn) / np.array(p.J) + np.abs(eq.u) * np.array(p.R) / np.array(p.J)]
    assert (np.abs(x1 - eq.x) <= dt * 1e-13 * (n + 2) * 16 * scale + 4e-16 * np.abs(eq.x)).all()


# ---- scenario and trajectory round trips ----

def _schedule(draw, lo, hi, t_end):
    kind = draw(st.integers(0, 2))
    if kind == 0:
        v = draw(st.floats(lo, hi))
        return repr(v), (lambda t, v=v: v)
    if kind == 1:
        at, a, b = draw(st.floats(0.0, t_end)), draw(st.floats(lo, hi)), draw(st.floats(lo, hi))
        return ("{ step_at = %r, from = %r, to = %r }" % (at, a, b)), (lambda t: a if t < at else b)
    k = draw(st.integers(1, 4))
    times = sorted(draw(st.lists(st.floats(0.0, t_end), min_size=k, max_size=k)))
    values = draw(st.lists(st.floats(lo, hi), min_size=k, max_size=k))

    def at(t):  # piecewise linear, constant outside, a repeated time is a jump
        if t < times[0]:
            return values[0]
        for j in range(len(times) - 1, -1, -1):
            if t >= times[j]:
                if j + 1 < len(times) and times[j + 1] > times[j]:
                    w = (t - times[j]) / (times[j + 1] - times[j])
                    return values[j] + w * (values[j + 1] - values[j])
                return values[j]
        return values[-1]
    return ("{ times = %s, values = %s }" % (_toml_list(times), _toml_list(values))), at


@st.composite
def scenario_text(draw):
    p = draw(line())
    n = len(p.E)
    ea = min(e * a for e, a in zip(p.E, p.A))
    dt = draw(st.floats(1e-3, 0.05))
    duration = dt * draw(st.integers(1, 40))
    event = draw(st.floats(0.0, (round(duration / dt) - 1) * dt))  # the metrics window holds a sample
    seed = draw(st.integers(0, 2 ** 63 - 1))
    noise, preview = draw(st.booleans()), draw(st.booleans())
    v0_text, v0_at = _schedule(draw, 0.0, 2.0, duration)
    tens = [_schedule(draw, 0.0, 0.02 * ea, duration) for _ in range(n)]
    text = ("name = 'prop'\n[line]\nn = %d\nE = %s\nA = %s\nL = %s\nR = %s\nJ = %s\nf = %s\n"
            "[simulation]\ndt = %r\nduration = %r\nevent_time = %r\nseed = %d\npreview = %s\n"
            "[plant]\nnoise = %s\n[reference]\nv0 = %s\ntension = [%s]\n") % (
        n, _toml_list(p.E), _toml_list(p.A), _toml_list(p.L), _toml_list(p.R), _toml_list(p.J), _toml_list(p.f),
        dt, duration, event, seed, str(preview).lower(), str(noise).lower(), v0_text, ", ".join(t for t, _ in tens))
    return text, p, dict(dt=dt, duration=duration, event_time=event, seed=seed, noise=noise, preview=preview), \
        v0_at, [a for _, a in tens]


@FAST
@given(scenario_text())
def test_scenario_reads_back_what_was_written(case):
    text, p, values, v0_at, tension_at = case
    sc = r2r.Scenario.from_toml(text, "prop.toml")
    for k, v in values.items():
        assert getattr(sc, k) == v, k
    for field in ("E", "A", "L", "R", "J", "f"):
        assert list(getattr(sc.line, field)) == list(getattr(p, field)), field
    assert sc.toml == text
    for t in np.linspace(0.0, values["duration"], 7):
        ref = sc.reference_at(float(t))
        assert ref.v0 == pytest.approx(v0_at(t), rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(ref.T, [f(t) for f in tension_at], rtol=1e-12, atol=1e-12)
    back = pickle.loads(pickle.dumps(sc))
    assert repr(back) == repr(sc)


@settings(max_examples=30, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_text())
def test_trajectory_csv_reads_back_its_arrays(case):
    sc = r2r.Scenario.from_toml(case[0], "prop.toml")
    tr = r2r.simulate_open_loop(sc)
    lines = tr.to_csv().splitlines()
    header = lines[0].split(",")
    n = sc.n
    assert header[:2] == ["t", "v0"] and len(lines) == tr.steps + 1
    rows = np.array([[float(c) for c in line.split(",")] for line in lines[1:]])
    assert rows.shape == (tr.steps, 2 + 5 * n)
    # exact: the CSV writes the shortest representation that round-trips
    assert np.array_equal(rows[:, 0], tr.t, equal_nan=True)
    assert np.array_equal(rows[:, 1], tr.v0, equal_nan=True)
    assert np.array_equal(rows[:, 2:2 + 2 * n], tr.x, equal_nan=True)
    assert np.array_equal(rows[:, 2 + 2 * n:2 + 3 * n], tr.u, equal_nan=True)
    assert np.array_equal(rows[:, 2 + 3 * n:], tr.x_ref, equal_nan=True)
