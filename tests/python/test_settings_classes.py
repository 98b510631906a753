"""The Python settings classes are generated from the key tables (issue 17 items 1 and 6): every key
of [mppi], [lmpc], [lmpc_l1] and [pi] (r2r.settings_keys, the tables of `r2r keys` and docs/) is an
attribute of its class, settable, and a value set there lands in the C++ struct where the file's key
lands; an assignment keeps the table's rule or raises ConfigError naming Class.attr and the rule."""
import copy
import keyword
import math
import pickle

import pytest

import r2r
from three_span import N, three_span_text

BASE = three_span_text("classes")

# class, the sections whose keys are its attributes, the controller kind that reads each section
CLASSES = [(r2r.MppiSettings, "mppi", "mppi"), (r2r.LmpcSettings, "lmpc", "lmpc"),
           (r2r.LmpcSettings, "lmpc_l1", "lmpc-l1"), (r2r.PiSettings, "pi", "pi")]
# Keys a reader reads by hand with no field of that name: torque_limits (false empties u_min/u_max),
# q_tension and q_velocity (they fill LmpcSettings.q). Every other key is an attribute.
READER_ONLY = {"torque_limits", "q_tension", "q_velocity"}


@pytest.fixture(scope="module")
def sc():
    return r2r.Scenario.from_toml(BASE, "classes.toml")


def attribute(key):
    return key + "_" if keyword.iskeyword(key) else key


def plain(v):
    """A settings value as comparable data: enum members by name, nested settings by repr."""
    if hasattr(type(v), "__members__"):
        return v.name
    if isinstance(v, (list, tuple)):
        return [float(x) for x in v]
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return repr(v)


def state(s):
    return {a: plain(getattr(s, a)) for a in type(s)._fields}


def construct(sc, s):
    if isinstance(s, r2r.MppiSettings):
        return r2r.MppiController(sc.model(), sc.dt, s, r2r.CostSpec.quadratic(r2r.bryson_q(N, 30.0, 3e5, 0.01, 1.0)))
    return {r2r.LmpcSettings: r2r.LmpcController, r2r.PiSettings: r2r.PiController}[type(s)](sc.model(), sc.dt, s)


def candidates(v):
    """Values of v's type that differ from v (several: joint rules may refuse the first)."""
    if hasattr(type(v), "__members__"):
        return [name for name in type(v).__members__ if name != v.name]
    if isinstance(v, bool):
        return [not v]
    if isinstance(v, int):
        return [v + 1, v - 1, 2 * v + 1]
    if isinstance(v, float):
        return [x for x in ([v * 0.9, v * 1.1] if v else []) + [1.0, 0.5, 2.0] if x != v]
    if isinstance(v, list):  # N entries: the file's `key = [..]` then reads the same
        if v and any(v):
            return [[v[i % len(v)] * 0.9 for i in range(N)]]
        return [[x] * N for x in (0.1, 0.5, 1.0)]
    raise AssertionError("no candidates for %r" % (v,))


@pytest.mark.parametrize("cls, section, kind", CLASSES, ids=[c[1] for c in CLASSES])
def test_every_key_is_an_attribute_whose_value_reaches_the_struct(sc, cls, section, kind):
    base = copy.copy(r2r.make_controller(sc, kind).settings)
    assert isinstance(base, cls)
    walked = 0
    for key in r2r.settings_keys(section):
        attr = attribute(key)
        if key in READER_ONLY:
            assert attr not in cls._fields, key
            continue
        assert attr in cls._fields, "%s.%s: [%s] %s has no attribute" % (cls.__name__, attr, section, key)
        refused = []
        for v in candidates(getattr(base, attr)):
            try:
                built = r2r.make_controller(sc, kind, sections={section: {key: v}}).settings
            except r2r.ConfigError as e:  # a rule that joins keys, or the build's (no CUDA device)
                refused.append(str(e))
                continue
            s = copy.copy(base)
            setattr(s, attr, v)
            assert plain(getattr(s, attr)) != plain(getattr(base, attr)), (key, v)  # the value took
            assert state(s) == state(built), "%s.%s = %r lands elsewhere than [%s] %s" % (cls.__name__, attr, v, section, key)
            break
        else:
            # Every candidate is refused by a rule joining fields (or the build: backend = "cuda"
            # with no device): the attribute still sets the struct's field, which C++'s validate()
            # or the controller's construction then refuses naming the key.
            s = copy.copy(base)
            setattr(s, attr, candidates(getattr(base, attr))[0])
            with pytest.raises(r2r.ConfigError, match=key):
                s.validate(N)
                construct(sc, s)
        walked += 1
    assert walked >= {"mppi": 28, "lmpc": 12, "lmpc_l1": 14, "pi": 6}[section]


@pytest.mark.parametrize("cls", [r2r.MppiSettings, r2r.LmpcSettings, r2r.PiSettings])
def test_table_entries_are_documented_keys(cls):
    assert cls._table, cls
    for attr, entry in cls._table.items():
        assert attr == attribute(entry["key"]) and attr in cls._fields
        assert entry["key"] in r2r.settings_keys(entry["section"])  # its row in docs/ (`r2r keys`)
        doc = getattr(cls, attr).__doc__
        assert entry["rule"] in doc and "[%s] %s" % (entry["section"], entry["key"]) in doc
    # Every attribute is in repr, keyword construction and pickle, with its value.
    s = cls()
    for attr in cls._fields:
        assert (attr + "=") in repr(s)
    assert state(pickle.loads(pickle.dumps(s))) == state(s)


WRONG_TYPE = {"number": "fast", "integer": "fast", "numbers": "fast", "bool": 1.5, "choice": 2.5}
BREAKS_RULE = {"number": math.nan, "integer": -2 ** 40, "numbers": [1.0, math.inf], "choice": "no-such-value"}


@pytest.mark.parametrize("cls", [r2r.MppiSettings, r2r.LmpcSettings, r2r.PiSettings])
def test_assignment_keeps_the_tables_rule(cls):
    name = cls.__name__
    for attr, entry in cls._table.items():
        s = cls()
        before = plain(getattr(s, attr))
        where = "%s.%s" % (name, attr)  # then " = value" or, for an entry, "[i] = value"
        rule = "must be %s (the rule of %s.%s)" % (entry["rule"], entry["section"], entry["key"])
        with pytest.raises(r2r.ConfigError) as e:
            setattr(s, attr, WRONG_TYPE[entry["type"]])
        assert where in str(e.value) and "wrong type, " + rule in str(e.value), str(e.value)
        if entry["type"] in BREAKS_RULE:
            with pytest.raises(r2r.ConfigError) as e:
                setattr(s, attr, BREAKS_RULE[entry["type"]])
            assert where in str(e.value) and rule in str(e.value), str(e.value)
        with pytest.raises(r2r.ConfigError, match=r"%s\.%s" % (name, attr)):  # keyword construction too
            cls(**{attr: WRONG_TYPE[entry["type"]]})
        assert plain(getattr(s, attr)) == before  # a refused assignment changes nothing


def test_choices_are_enums_that_also_take_their_names():
    for cls in (r2r.MppiSettings, r2r.LmpcSettings, r2r.PiSettings):
        for attr, entry in cls._table.items():
            if entry["type"] != "choice":
                continue
            s = cls()
            v = getattr(s, attr)
            assert plain(v) in entry["choices"], (attr, v)
            for spelling in entry["choices"]:
                setattr(s, attr, spelling)
                assert plain(getattr(s, attr)) == spelling
                if hasattr(type(v), "__members__"):  # the enum member itself is accepted too
                    setattr(s, attr, type(v).__members__[spelling])
                    assert getattr(s, attr) == type(v).__members__[spelling]


def test_aliases_keywords_and_scalars():
    s = r2r.MppiSettings(**{"lambda": 2.0}, samples=64)  # the TOML spelling of lambda_
    assert s.lambda_ == 2.0 and s.samples == 64
    s.exploration_std = 0.3  # one number is one entry, as in the file
    assert s.exploration_std == [0.3]
    s.lambda_ = 3  # an integer is a number
    assert s.lambda_ == 3.0 and isinstance(s.lambda_, float)
    with pytest.raises(r2r.ConfigError, match=r"MppiSettings\.samples = 2\.5: wrong type"):
        s.samples = 2.5
    lm = r2r.LmpcSettings()
    lm.q_l1 = 0.0  # the struct's default (0: [cost]'s q_l1) is accepted though the key's rule is > 0
    with pytest.raises(r2r.ConfigError, match=r"LmpcSettings\.q_l1 = -1: must be number > 0"):
        lm.q_l1 = -1.0
    lm.qp_max_iter = 77  # a key reaching a nested field: the same field as lm.qp.max_iter
    assert lm.qp.max_iter == 77
    lm.qp.max_iter = 78  # and the nested object writes through (no copy)
    assert lm.qp_max_iter == 78
