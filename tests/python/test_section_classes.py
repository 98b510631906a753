"""Every key of every table has its Python attribute (issue 17 items 1 and 6). The settings classes
of [controller], [cost], [quality], [estimator], [effects.*] and [layout.*] (r2r.SharedSettings,
r2r.CostSettings, ..., r2r.LeadRollSettings) have one attribute per key of their tables, generated
from the tables (r2r.settings_keys, `r2r keys`, docs/), and the scenario's views (sc.effects.slack,
sc.layout.dancer, ...) write through: a value set there gives the struct the file's key gives, or
both refuse it. A section or key added to a table without an attribute fails here."""
import copy
import keyword
import math
import pickle

import numpy as np
import pytest

import r2r
from three_span import N, three_span_text

BASE = three_span_text("sections")

# The sections whose struct has its class here, and the scenario view of an [effects.*] / [layout.*]
# section; the lines a section needs to be given (its required keys).
SECTION_CLASSES = {
    "controller": r2r.SharedSettings, "cost": r2r.CostSettings, "quality": r2r.QualitySettings,
    "estimator": r2r.EstimatorSettings,
    "effects.slack": r2r.SlackSettings, "effects.drive": r2r.DriveSettings,
    "effects.measurement": r2r.MeasurementSettings, "effects.rewind": r2r.RewindSettings,
    "effects.backlash": r2r.BacklashSettings,
    "layout.dancer": r2r.DancerSettings, "layout.unwind": r2r.UnwindSettings,
    "layout.rewind": r2r.RewindLoopSettings, "layout.lead": r2r.LeadRollSettings,
}
# [effects.rewind] radius is given so that its default (core_radius, the reader's) does not follow a
# core_radius set in the file: the view sets one field, the file's default would set two.
REQUIRED = {"effects.backlash": "rollers = [1]", "layout.dancer": "span = 1", "layout.lead": "roller = 2",
            "effects.rewind": "radius = 0.04"}
# A rule only the file's reader has (core's validate() lacks it): the view takes the value, the file
# refuses it. Checked to be still so; drop the entry when core gains the rule. None today
# ([effects.drive] lag <= 10 s is DriveSettings::kMaxLag, checked by LineEffects::validate too).
READER_ONLY_RULES = {}
# The other sections' classes are tested in test_settings_classes.py (mppi, lmpc, lmpc_l1, pi) and
# test_scenario_views.py (line, plant, simulation) and test_reference_initial.py ([reference] and
# [initial]: schedules and the initial state, read by hand, no struct; the views sc.reference and
# sc.initial, a case per key of their tables).
ELSEWHERE = {"mppi", "lmpc", "lmpc_l1", "pi", "line", "plant", "simulation", "reference", "initial"}
PARTS = [s for s in SECTION_CLASSES if s.startswith(("effects.", "layout."))]


def attribute(key):
    return key + "_" if keyword.iskeyword(key) else key


def plain(v):
    if hasattr(type(v), "__members__"):
        return v.name
    if isinstance(v, (list, tuple, np.ndarray)):
        v = [float(x) for x in v]
        return v[:1] if len(set(v)) == 1 else v  # N equal entries mean what one does (a reader may keep one)
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return repr(v)


def state(s):
    return {a: plain(getattr(s, a)) for a in type(s)._fields}


def literal(v):
    """v as a TOML literal."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"%s"' % v
    if hasattr(type(v), "__members__"):
        return '"%s"' % v.name
    return "[" + ", ".join(literal(x) for x in v) + "]"


def candidates(v):
    """Values of v's type that differ from v (several: a rule joining keys may refuse some)."""
    if hasattr(type(v), "__members__"):
        return [name for name in type(v).__members__ if name != v.name]
    if isinstance(v, bool):
        return [not v]
    if isinstance(v, int):
        return [v + 1, v - 1, 2 * v + 1]
    if isinstance(v, float):
        return [x for x in ([v * 0.9, v * 1.1] if v else [0.01, 0.5, 2.0]) if x != v]
    if isinstance(v, tuple):  # integers: rollers
        return [(2,), (1, 2)]
    if isinstance(v, (list, np.ndarray)):  # N entries: the file's `key = [..]` reads the same
        if len(v) and any(v):
            return [[float(v[i % len(v)]) * 0.9 for i in range(N)]]
        return [[x] * N for x in (0.1, 0.5, 1000.0)]
    raise AssertionError("no candidates for %r" % (v,))


def scenario(section, line=""):
    required = REQUIRED.get(section, "")
    if line.split(" = ")[0] == required.split(" = ")[0]:
        required = ""  # the line sets the required key itself
    return r2r.Scenario.from_toml(BASE + "[%s]\n%s\n%s\n" % (section, required, line), "sections.toml")


def view(sc, section):
    group, name = section.split(".")
    return getattr(getattr(sc, group), name)


def test_every_section_with_a_table_has_its_class():
    sections = set(r2r.settings_sections())
    assert sections == set(SECTION_CLASSES) | ELSEWHERE, "a section without a Python class"


@pytest.mark.parametrize("section", sorted(SECTION_CLASSES))
def test_every_key_is_an_attribute_of_its_class(section):
    cls = SECTION_CLASSES[section]
    keys = r2r.settings_keys(section)
    for key in keys:
        assert attribute(key) in cls._fields, "[%s] %s has no attribute of %s" % (section, key, cls.__name__)
    for attr, entry in cls._table.items():  # the table's entries: documented keys of this section
        assert entry["section"] == section and entry["key"] in keys and attr == attribute(entry["key"])
        assert "[%s] %s" % (section, entry["key"]) in getattr(cls, attr).__doc__
    # Keyword construction, repr and pickle carry every attribute.
    s = cls()
    assert all(attr + "=" in repr(s) for attr in cls._fields)
    assert state(pickle.loads(pickle.dumps(s))) == state(s) == state(copy.copy(s))
    with pytest.raises(r2r.ConfigError, match="unknown setting 'no_such_key'"):
        cls(no_such_key=1)
    # The scenario's view of the section has the same attributes, each documented with its key.
    v = view(scenario(section), section) if section in PARTS else getattr(r2r.Scenario.from_toml(BASE, "s.toml"), section)
    for key in keys:
        assert "[%s] %s" % (section, key) in getattr(type(v), attribute(key)).__doc__, (section, key)


@pytest.mark.parametrize("section", PARTS)
def test_a_value_set_on_the_view_gives_the_struct_of_the_files_key(section):
    cls = SECTION_CLASSES[section]
    base = scenario(section)
    assert set(cls._fields) >= {attribute(k) for k in r2r.settings_keys(section)}
    walked = 0
    for key in r2r.settings_keys(section):
        attr = attribute(key)
        accepted = 0
        for v in candidates(getattr(view(base, section), attr)):
            sc = scenario(section)
            try:
                from_file = scenario(section, "%s = %s" % (key, literal(v)))
            except r2r.ScenarioError:
                from_file = None
            if from_file is None and plain(v) == plain(getattr(cls(), attr)):
                setattr(view(sc, section), attr, v)  # the struct's own default ("off") is taken, as by the class
                assert plain(getattr(view(sc, section), attr)) == plain(v)
                continue
            if from_file is None and READER_ONLY_RULES.get((section, key), lambda v: False)(v):
                setattr(view(sc, section), attr, v)  # still a gap: see READER_ONLY_RULES
                continue
            try:
                setattr(view(sc, section), attr, v)
            except r2r.ConfigError:
                assert from_file is None, "%s.%s = %r: the view refuses what the file takes" % (section, attr, v)
                assert state(view(sc, section).copy()) == state(view(base, section).copy())  # nothing changed
                continue
            assert from_file is not None, "%s.%s = %r: the view takes what the file refuses" % (section, attr, v)
            got = view(sc, section).copy()
            assert isinstance(got, cls)
            assert state(got) == state(view(from_file, section).copy()), (section, key, v)
            assert plain(getattr(got, attr)) == plain(v)
            # The detached class sets the same field.
            s = view(base, section).copy()
            setattr(s, attr, v)
            assert state(s) == state(got), (section, key, v)
            # The edit travels with the pickle (Dask workers).
            assert state(view(pickle.loads(pickle.dumps(sc)), section).copy()) == state(got)
            accepted += 1
        assert accepted, "%s.%s: no candidate value was accepted" % (section, attr)
        walked += 1
    assert walked == len(r2r.settings_keys(section))


def test_views_raise_and_change_nothing_on_a_bad_value():
    sc = scenario("layout.dancer")
    before = state(sc.layout.dancer.copy())
    with pytest.raises(r2r.ConfigError, match=r"Scenario\.layout\.dancer\.mass = -1: must be number > 0"):
        sc.layout.dancer.mass = -1.0
    with pytest.raises(r2r.ConfigError, match="wrong type"):
        sc.layout.dancer.mass = "heavy"
    with pytest.raises(r2r.ConfigError, match="layout.dancer"):  # a rule joining fields: |position| <= travel
        sc.layout.dancer.position = 1.0
    assert state(sc.layout.dancer.copy()) == before
    lag = sc.effects.drive.lag
    with pytest.raises(ValueError):  # arrays are read-only copies: no silent edit
        lag[0] = 0.5
    with pytest.raises(r2r.ConfigError):
        sc.effects.backlash.rollers = [7]  # beyond N
    assert sc.effects.backlash.rollers == ()


def test_a_section_is_set_with_its_class():
    sc = r2r.Scenario.from_toml(BASE, "sections.toml")
    assert not sc.effects.rewind.enabled
    sc.effects.rewind = r2r.RewindSettings(enabled=True, radius=0.05)
    assert sc.effects.rewind.enabled and sc.effects.rewind.radius == 0.05
    with pytest.raises(r2r.ConfigError):  # radius < core_radius: validated as a whole scenario
        sc.effects.rewind = r2r.RewindSettings(enabled=True, radius=0.01)
    assert sc.effects.rewind.radius == 0.05
    sc.layout.lead = r2r.LeadRollSettings(roller=2, bandwidth=15.0)
    again = pickle.loads(pickle.dumps(sc))
    assert again.layout.lead.roller == 2 and again.layout.lead.bandwidth == 15.0
    assert again.effects.rewind.radius == 0.05
    # What a run sees: the layout's output names come from the edited scenario.
    assert math.isfinite(r2r.simulate_open_loop(again).T[-1, 0])


CONTROLLER_SECTIONS = ["controller", "cost", "quality", "estimator"]


def section_candidates(v, entry):
    if v is None:
        return [0.5, 2.0, 40.0]  # an optional key not given
    if isinstance(v, str):  # a choice with no enum: its other spellings
        return [c for c in entry["choices"] if c != v]
    return candidates(v)


# The keys a rule joins to another: the other key's value in the scenario first.
CONTEXT = {("quality", "lmpc_exact"): 'criterion = "limits"'}


@pytest.mark.parametrize("section", CONTROLLER_SECTIONS)
def test_a_value_set_on_a_controller_section_gives_the_struct_of_the_files_key(section):
    cls = SECTION_CLASSES[section]
    assert isinstance(getattr(r2r.Scenario.from_toml(BASE, "sections.toml"), section).copy(), cls)
    for key in r2r.settings_keys(section):
        attr = attribute(key)
        context = "[%s]\n%s\n" % (section, CONTEXT.get((section, key), ""))
        base = r2r.Scenario.from_toml(BASE + context, "sections.toml")
        accepted = 0
        for v in section_candidates(getattr(getattr(base, section), attr), cls._table.get(attr)):
            sc = r2r.Scenario.from_toml(BASE + context, "sections.toml")
            try:
                from_file = r2r.Scenario.from_toml(BASE + context + "%s = %s\n" % (key, literal(v)), "sections.toml")
            except r2r.ScenarioError:
                from_file = None
            try:
                setattr(getattr(sc, section), attr, v)
            except r2r.ConfigError as e:
                assert from_file is None, "%s.%s = %r: the view refuses what the file takes (%s)" % (section, attr, v, e)
                assert state(getattr(sc, section).copy()) == state(getattr(base, section).copy())  # nothing changed
                continue
            assert from_file is not None, "%s.%s = %r: the view takes what the file refuses" % (section, attr, v)
            got = getattr(sc, section).copy()
            assert state(got) == state(getattr(from_file, section).copy()), (section, key, v)
            assert plain(getattr(got, attr)) == plain(v)
            # The detached class sets the same field, and a section set whole with it gives the same.
            s = getattr(base, section).copy()
            setattr(s, attr, v)
            assert state(s) == state(got), (section, key, v)
            whole = r2r.Scenario.from_toml(BASE + context, "sections.toml")
            setattr(whole, section, s)
            assert state(getattr(whole, section).copy()) == state(got)
            # The edit travels with the pickle (Dask workers).
            assert state(getattr(pickle.loads(pickle.dumps(sc)), section).copy()) == state(got)
            accepted += 1
        assert accepted, "%s.%s: no candidate value was accepted" % (section, attr)


def test_controller_section_edits_reach_the_controllers():
    sc = r2r.Scenario.from_toml(BASE, "sections.toml")
    sc.cost.tension_max = 20.0
    sc.controller.u_max = [40.0] * N
    from_file = r2r.Scenario.from_toml(BASE + "[cost]\ntension_max = 20.0\n[controller]\nu_max = [40.0, 40.0, 40.0]\n", "f.toml")
    for kind in ("lmpc", "pi"):
        a, b = r2r.make_controller(sc, kind).settings, r2r.make_controller(from_file, kind).settings
        assert state(a) == state(b), kind
    with pytest.raises(r2r.ConfigError, match=r"Scenario\.cost\.tension_max = 0: must be number > 0"):
        sc.cost.tension_max = 0.0
    with pytest.raises(r2r.ConfigError, match="u_min"):  # the reader's joint rule: u_min < u_max
        sc.controller.u_max = [-60.0] * N
    assert sc.cost.tension_max == 20.0 and list(sc.controller.u_max) == [40.0] * N
    sc.cost.band = 1.5
    with pytest.raises(r2r.ConfigError, match="cannot be removed"):
        sc.cost.band = None
    with pytest.raises(r2r.ConfigError, match="must be an r2r.CostSettings"):
        sc.cost = r2r.QualitySettings()
    sc.estimator = r2r.EstimatorSettings(tension_sigma=[0.1])  # one number: every roller's, as in a file
    assert list(sc.estimator.tension_sigma) == [0.1] * N
    assert repr(sc.effects.drive).startswith("sc.effects.drive: DriveSettings(")


def test_views_keep_their_scenario_alive():
    import gc
    dancer = scenario("layout.dancer").layout.dancer
    cost = r2r.Scenario.from_toml(BASE, "sections.toml").cost
    gc.collect()
    dancer.mass = 4.0
    cost.tension_max = 25.0
    assert dancer.mass == 4.0 and cost.tension_max == 25.0


def test_the_older_views_keep_their_scenario_alive_too():
    import gc
    text = BASE + "[plant.line]\nJ = 1.2\n"
    line = r2r.Scenario.from_toml(text, "s.toml").line
    plant = r2r.Scenario.from_toml(text, "s.toml").plant
    params = r2r.Scenario.from_toml(text, "s.toml").plant.params
    gc.collect()
    others = [r2r.Scenario.from_toml(BASE, "other.toml") for _ in range(20)]  # reuse freed memory, if any
    assert list(line.J) == list(r2r.LineParams.paper(3).J) and plant.substeps >= 1 and list(params.J) == [1.2] * 3
    assert others
