"""Nested scenario attributes write through or raise (issue 17 item 6): every settable attribute of
sc.line, sc.plant and sc.plant.params (found by introspection, so a new one is covered) takes effect
on the scenario when assigned, and an element assignment into an array it returns raises instead of
editing a copy."""
import pickle

import numpy as np
import pytest

import r2r
from three_span import three_span_text

TEXT = three_span_text("views", "[plant.line]\nJ = 1.2\n")


def settable(obj):
    return sorted(name for name, p in vars(type(obj)).items() if isinstance(p, property) and p.fset is not None)


def changed(v, sc):
    if isinstance(v, np.ndarray):
        return [float(x) * 1.25 for x in v]
    if hasattr(type(v), "__members__"):
        return next(m for name, m in type(v).__members__.items() if m != v)
    if isinstance(v, bool):
        return not v
    if isinstance(v, int):
        return v + 1
    if isinstance(v, float):
        return v * 1.25 if v else 0.05
    if isinstance(v, str):
        return v + "-renamed"
    if type(v).__name__ in ("ScenarioController", "ScenarioCost", "ScenarioQuality", "ScenarioEstimator"):
        c = v.copy()  # a section's settings: the first plain number of its table changed
        attr = next(a for a in type(c)._table if type(getattr(c, a)) in (int, float))
        setattr(c, attr, changed(getattr(c, attr), sc))
        return c
    if type(v).__name__ == "ScenarioReference":  # the [reference] table as a dict (test_reference_initial.py)
        return {"v0": 0.02, "tension": [{"times": [0.0, 0.1], "values": [30.0, 35.0]}, 31.0, 32.0]}
    if type(v).__name__ == "ScenarioInitial":
        return {"state": "given", "T": [31.0, 32.0, 33.0], "v": [0.011, 0.012, 0.013]}
    if type(v).__name__ == "ScenarioLine" or v is None:
        p = sc.line.copy()
        p.J = [x * 1.3 for x in p.J]
        return p
    raise AssertionError("no changed value for %r" % (v,))


def value(v):
    if isinstance(v, (np.ndarray, list)):
        return [value(x) if isinstance(x, dict) else float(x) for x in v]  # a dict: a schedule (sc.reference)
    if type(v).__name__ in ("ScenarioLine", "LineParams"):
        return [float(x) for x in v.J]
    if isinstance(v, dict):
        return {k: value(x) for k, x in v.items()}
    if type(v).__name__ in ("ScenarioReference", "ScenarioInitial"):
        return value(v.copy())
    if hasattr(type(v), "_fields") or type(v).__name__.startswith("Scenario"):  # a section's settings (or its view)
        c = v.copy() if type(v).__name__.startswith("Scenario") else v
        return {a: value(getattr(c, a)) for a in type(c)._fields}
    return v


@pytest.mark.parametrize("view", ["line", "plant", "plant.params", "scenario"])
def test_every_nested_attribute_takes_effect_or_raises(view):
    sc = r2r.Scenario.from_toml(TEXT, "views.toml")
    get = {"line": lambda: sc.line, "plant": lambda: sc.plant, "plant.params": lambda: sc.plant.params,
           "scenario": lambda: sc}[view]
    detached = (lambda: pickle.loads(pickle.dumps(sc))) if view == "scenario" else (lambda: get().copy())
    names = settable(get())
    assert names, view
    for name in names:
        new = changed(getattr(get(), name), sc)
        setattr(get(), name, new)
        # The scenario itself changed: a detached C++ copy and a fresh view read the new value.
        assert value(getattr(detached(), name)) == value(new), (view, name)
        assert value(getattr(get(), name)) == value(new), (view, name)
        back = getattr(get(), name)
        if isinstance(back, np.ndarray):  # arrays are read-only copies: no silent edit
            with pytest.raises(ValueError):
                back[0] = 0.5
    if view == "line":
        assert sc.model().params.J == pytest.approx(sc.line.J)  # what the controllers are built from
    name, bad = {"plant": ("substeps", 0), "scenario": ("duration", -1.0)}.get(view, ("J", [-1.0] * 3))
    before = value(getattr(get(), name))
    with pytest.raises(r2r.ConfigError):  # a bad value raises and changes nothing
        setattr(get(), name, bad)
    assert value(getattr(get(), name)) == before


def test_views_have_an_attribute_per_key_of_their_tables():
    sc = r2r.Scenario.from_toml(TEXT, "views.toml")
    hand_read = {"line": {"n", "EA"}, "plant": {"line"}, "simulation": set()}  # no field of their own
    for obj, section in ((sc.line, "line"), (sc.plant.params, "line"), (r2r.LineParams(), "line"),
                         (sc.plant, "plant"), (r2r.PlantOptions(), "plant"), (sc, "simulation")):
        keys = set(r2r.settings_keys(section)) - hand_read[section]
        assert keys <= set(dir(obj)), (section, keys - set(dir(obj)))
        for key in keys:
            assert "[%s] %s" % (section, key) in getattr(type(obj), key).__doc__
    assert {"integrator", "substeps", "noise", "seed", "params"} <= set(settable(sc.plant))


def test_struct_classes_keep_the_rules_too():
    p = r2r.LineParams.paper(3)
    with pytest.raises(r2r.ConfigError, match=r"LineParams\.J\[2\] = -1: must be number or N numbers, > 0 \(the rule of line\.J\)"):
        p.J = [1.0, -1.0, 1.0]
    o = r2r.PlantOptions()
    o.integrator = "rk4"
    assert o.integrator == r2r.Integrator.rk4
    with pytest.raises(r2r.ConfigError, match=r"PlantOptions\.substeps = 0: must be integer in \[1, "):
        o.substeps = 0
    sc = r2r.Scenario.from_toml(TEXT, "views.toml")
    sc.dt = 0.02  # [simulation] dt is settable, validated, and travels with the pickle
    assert sc.steps == 10 and pickle.loads(pickle.dumps(sc)).dt == 0.02
    with pytest.raises(r2r.ConfigError, match=r"Scenario\.dt = 0: must be number > 0"):
        sc.dt = 0.0
