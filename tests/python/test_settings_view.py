"""A controller's settings are read-only: an assignment raises instead of silently changing what
the controller reports while it keeps planning with its old sizes (issue 17, item 6)."""
import copy
import pickle

import pytest

import r2r


@pytest.fixture(scope="module")
def sc():
    return r2r.paper_tension_step()


@pytest.mark.parametrize("kind, cls, attr, value", [
    ("mppi", r2r.MppiSettings, "samples", 123),
    ("mppi", r2r.MppiSettings, "horizon", 30),
    ("lmpc", r2r.LmpcSettings, "horizon", 4),
    ("pi", r2r.PiSettings, "tracking_time", 2.0),
])
def test_assignment_raises_and_a_copy_builds_a_new_controller(sc, kind, cls, attr, value):
    c = r2r.make_controller(sc, kind)
    before = getattr(c.settings, attr)
    assert before != value
    with pytest.raises(AttributeError, match=r"settings\.%s: read-only" % attr):
        setattr(c.settings, attr, value)
    assert getattr(c.settings, attr) == before  # nothing changed
    assert repr(c.settings) == repr(r2r.make_controller(sc, kind).settings)
    s = c.settings.copy()
    assert isinstance(s, cls) and isinstance(copy.copy(c.settings), cls)
    setattr(s, attr, value)  # the copy is an ordinary settings object
    assert getattr(s, attr) == value and getattr(c.settings, attr) == before
    back = pickle.loads(pickle.dumps(c.settings))
    assert isinstance(back, cls) and repr(back) == repr(c.settings)
    assert type(c.settings)._fields == cls._fields  # code walking the fields reads a view alike


def test_a_changed_copy_builds_a_controller_that_uses_it(sc):
    c = r2r.make_controller(sc, "mppi")
    s = c.settings.copy()
    s.horizon = c.settings.horizon + 2
    cost = r2r.CostSpec.quadratic(r2r.bryson_q(sc.line.n, 30.0, 3e5, 0.01, 1.0))
    d = r2r.MppiController(sc.model(), sc.dt, s, cost)
    assert d.settings.horizon == c.settings.horizon + 2 and d.horizon == c.horizon + 2
