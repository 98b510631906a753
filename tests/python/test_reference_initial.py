"""[reference] and [initial] have their Python attributes (issue 17 item 1): the views sc.reference
(v0, tension) and sc.initial (state, T, v). For every key of the two tables (r2r.settings_keys, so a
key added to a table without a case fails here): the attribute exists and is documented with its
key, a value set there gives the Scenario that the key written in the file gives (reference_at(t) at
several times, initial_state(), and a closed-loop run's reference), a value the file refuses is
refused naming the attribute with nothing changed, and the edit travels with the pickle."""
import pickle

import numpy as np
import pytest

import r2r
from three_span import N, three_span_text

BASE = three_span_text("refinit")
GIVEN = "[initial]\nstate = \"given\"\nT = [29.0, 30.0, 31.0]\nv = [0.01, 0.0101, 0.0102]\n"
TIMES = (0.0, 0.04, 0.1, 0.15, 0.2, 1.0)


def file_with(section, table):
    """BASE with [reference] (its keys replaced by `table`'s) or with an [initial] table."""
    if section == "reference":
        ref = {"v0": "v0 = 0.01", "tension": "tension = 30"}
        for line in table.splitlines():
            ref[line.split("=")[0].strip()] = line
        text = BASE.replace("v0 = 0.01\ntension = 30\n", "\n".join(ref.values()) + "\n")
        assert text != BASE or table == ""
        return text
    return BASE + table


# One case per key (more for the schedule forms): (section, key, base [initial] or "", value set in
# Python, the file's table text with the key).
CASES = [
    ("reference", "v0", "", 0.02, "v0 = 0.02"),
    ("reference", "v0", "", 3, "v0 = 3"),
    ("reference", "v0", "", {"times": [0.0, 0.1], "values": [0.01, 0.03]}, "v0 = { times = [0.0, 0.1], values = [0.01, 0.03] }"),
    ("reference", "v0", "", {"step_at": 0.1, "from": 0.01, "to": 0.02}, "v0 = { step_at = 0.1, from = 0.01, to = 0.02 }"),
    ("reference", "tension", "", 35.0, "tension = 35.0"),
    ("reference", "tension", "", [31.0, {"step_at": 0.1, "from": 30.0, "to": 36.0}, np.float64(33.0)],
     "tension = [31.0, { step_at = 0.1, from = 30.0, to = 36.0 }, 33.0]"),
    ("reference", "tension", "", {"times": [0.0, 0.05, 0.15], "values": [30, 40, 35]},
     "tension = { times = [0.0, 0.05, 0.15], values = [30, 40, 35] }"),
    ("initial", "state", GIVEN, "equilibrium", "[initial]\nstate = \"equilibrium\"\n"),
    ("initial", "state", GIVEN, "given", GIVEN),
    ("initial", "T", GIVEN, [32.0, 33.0, 34.0], "[initial]\nT = [32.0, 33.0, 34.0]\nv = [0.01, 0.0101, 0.0102]\n"),
    ("initial", "T", GIVEN, 28.0, "[initial]\nT = 28.0\nv = [0.01, 0.0101, 0.0102]\n"),
    ("initial", "v", GIVEN, np.array([0.02, 0.021, 0.022]), "[initial]\nT = [29.0, 30.0, 31.0]\nv = [0.02, 0.021, 0.022]\n"),
]

# Values the file refuses: (section, key, base, value, the file's table text, a word of the rule).
REFUSED = [
    ("reference", "v0", "", -0.01, "v0 = -0.01", ">= 0"),
    ("reference", "v0", "", {"times": [0.1, 0.0], "values": [0.01, 0.02]}, "v0 = { times = [0.1, 0.0], values = [0.01, 0.02] }", "non-decreasing"),
    ("reference", "v0", "", {"times": [0.0, 0.1]}, "v0 = { times = [0.0, 0.1] }", "needs both"),
    ("reference", "v0", "", {"times": [0.0], "values": [0.01], "at": 0.1}, "v0 = { times = [0.0], values = [0.01], at = 0.1 }", "unknown"),
    ("reference", "v0", "", True, "v0 = true", "must be a number or a schedule table"),
    ("reference", "v0", "", "fast", "v0 = \"fast\"", "must be a number or a schedule table"),
    ("reference", "tension", "", [30.0, 30.0], "tension = [30.0, 30.0]", "must have 3 entries"),
    ("reference", "tension", "", 1e12, "tension = 1e12", "E*A"),
    ("reference", "tension", "", -5.0, "tension = -5.0", ">= 0"),
    ("initial", "state", "", "gvien", "[initial]\nstate = \"gvien\"\n", "equilibrium"),
    ("initial", "state", "", "given", "[initial]\nstate = \"given\"\n", "is required"),
    ("initial", "T", "", [30.0] * N, "[initial]\nT = [30.0, 30.0, 30.0]\n", "is required"),
    ("initial", "T", GIVEN, [-1.0, 30.0, 30.0], "[initial]\nT = [-1.0, 30.0, 30.0]\nv = [0.01, 0.0101, 0.0102]\n", ">= 0"),
    ("initial", "v", GIVEN, [0.01, 0.01], "[initial]\nT = [29.0, 30.0, 31.0]\nv = [0.01, 0.01]\n", "3"),
    ("initial", "v", GIVEN, [1e4, 0.01, 0.01], "[initial]\nT = [29.0, 30.0, 31.0]\nv = [1e4, 0.01, 0.01]\n", "1e3"),
]


def scenario(base=""):
    return r2r.Scenario.from_toml(BASE + base, "refinit.toml")


def same(a, b):
    """The reference (at several times, past the run's end too) and initial state of a and b are equal."""
    for t in TIMES:
        ra, rb = a.reference_at(t), b.reference_at(t)
        assert ra.v0 == rb.v0, t
        for f in ("T", "v", "u_eq"):
            assert np.array_equal(getattr(ra, f), getattr(rb, f)), (t, f)
    assert np.array_equal(a.initial_state(), b.initial_state())
    assert _eq(a.reference.copy(), b.reference.copy())
    assert _eq(a.initial.copy(), b.initial.copy())


def _eq(x, y):
    if isinstance(x, dict):
        return isinstance(y, dict) and x.keys() == y.keys() and all(_eq(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple, np.ndarray)):
        return len(x) == len(y) and all(_eq(a, b) for a, b in zip(x, y))
    return x == y


def view(sc, section):
    return getattr(sc, section)


def test_every_key_has_a_case_and_a_documented_attribute():
    for section, name in (("reference", "ScenarioReference"), ("initial", "ScenarioInitial")):
        cls = type(view(scenario(), section))
        assert cls.__name__ == name
        keys = r2r.settings_keys(section)
        assert keys, section
        for key in keys:
            assert any(c[:2] == (section, key) for c in CASES), "[%s] %s has no case" % (section, key)
            assert any(c[:2] == (section, key) for c in REFUSED), "[%s] %s has no refused value" % (section, key)
            doc = getattr(cls, key).__doc__
            assert "[%s] %s" % (section, key) in doc and "settable" in doc, (section, key)
    assert "ScenarioReference" in r2r.Scenario.reference.__doc__ and "ScenarioInitial" in r2r.Scenario.initial.__doc__


@pytest.mark.parametrize("section, key, base, value, table", CASES,
                         ids=["%s.%s-%d" % (c[0], c[1], i) for i, c in enumerate(CASES)])
def test_a_value_set_gives_the_scenario_of_the_files_key(section, key, base, value, table):
    sc = scenario(base)
    setattr(view(sc, section), key, value)
    from_file = r2r.Scenario.from_toml(file_with(section, table), "file.toml")
    same(sc, from_file)
    # The getter gives what the setter takes: set back, nothing changes.
    again = scenario(base)
    setattr(view(again, section), key, getattr(view(sc, section), key))
    same(again, from_file)
    # The edit travels with the pickle.
    same(pickle.loads(pickle.dumps(sc)), from_file)


@pytest.mark.parametrize("section, key, base, value, table, rule", REFUSED,
                         ids=["%s.%s-%d" % (c[0], c[1], i) for i, c in enumerate(REFUSED)])
def test_a_value_the_file_refuses_is_refused_with_nothing_changed(section, key, base, value, table, rule):
    with pytest.raises(r2r.ScenarioError, match=r"(?s).*" + _re(rule)):
        r2r.Scenario.from_toml(file_with(section, table), "file.toml")
    sc = scenario(base)
    before = scenario(base)
    with pytest.raises(r2r.ConfigError, match=r"^Scenario\.%s\.%s = .*%s" % (section, key, _re(rule))):
        setattr(view(sc, section), key, value)
    same(sc, before)


def _re(s):
    import re
    return re.escape(s)


def test_the_edit_reaches_the_controllers_and_the_run():
    sc = scenario()
    sc.reference.tension = {"step_at": 0.1, "from": 30.0, "to": 36.0}
    sc.initial = {"T": [31.0, 31.0, 31.0], "v": [0.01] * N}
    from_file = r2r.Scenario.from_toml(
        file_with("reference", "tension = { step_at = 0.1, from = 30.0, to = 36.0 }") +
        "[initial]\nT = 31.0\nv = 0.01\n", "file.toml")
    a, b = r2r.run(sc, "pi", seed=1), r2r.run(from_file, "pi", seed=1)
    assert np.array_equal(a.T_ref, b.T_ref) and np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)
    assert a.T_ref[-1, 0] == 36.0 and a.T[0, 0] == 31.0
    ctrl = r2r.make_controller(sc, "lmpc")
    assert np.array_equal(ctrl.step(0.0, sc.initial_state(), sc.reference_window(0, ctrl.horizon)).u,
                          r2r.make_controller(from_file, "lmpc").step(
                              0.0, from_file.initial_state(), from_file.reference_window(0, ctrl.horizon)).u)


def test_whole_table_assignment_and_the_equilibrium():
    sc = scenario(GIVEN)
    assert sc.initial.state == "given" and sc.initial.T.tolist() == [29.0, 30.0, 31.0]
    with pytest.raises(ValueError):  # read-only copies: no silent edit
        sc.initial.T[0] = 1.0
    with pytest.raises(r2r.ConfigError, match=r"Scenario\.initial\.T = None: .*equilibrium"):
        sc.initial.T = None
    sc.initial = {}
    assert sc.initial.state == "equilibrium" and sc.initial.T is None and sc.initial.v is None
    same(sc, scenario())
    sc.initial.T = None  # already not given: nothing to do
    with pytest.raises(r2r.ConfigError, match=r"Scenario\.initial = .*unknown key"):
        sc.initial = {"T": 30.0, "v": 0.01, "speed": 1.0}
    assert sc.initial.state == "equilibrium"
    sc.reference = {"v0": 0.02}
    assert sc.reference.v0 == 0.02 and sc.reference.tension == [30.0] * N
    assert sc.reference.copy() == {"v0": 0.02, "tension": [30.0] * N}
    sc.reference.v0 = {"step_at": 0.1, "from": 0.01, "to": 0.02}
    assert sc.reference.v0 == {"times": [0.1, 0.1], "values": [0.01, 0.02]}
    assert "sc.reference: v0=" in repr(sc.reference) and "sc.initial: " in repr(sc.initial)
