"""Nested scenario attributes write through or raise (issue 17 item 6): every settable attribute of
sc.line, sc.plant and sc.plant.params (found by introspection, so a new one is covered) takes effect
on the scenario when assigned, and an element assignment into an array it returns raises instead of
editing a copy."""
import numpy as np
import pytest

import r2r

TEXT = """
name = "views"
[line]
n = 3
[simulation]
duration = 0.2
event_time = 0.0
[reference]
v0 = 0.01
tension = 30
[plant.line]
J = 1.2
"""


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
    if type(v).__name__ == "ScenarioLine" or v is None:
        p = sc.line.copy()
        p.J = [x * 1.3 for x in p.J]
        return p
    raise AssertionError("no changed value for %r" % (v,))


def value(v):
    if isinstance(v, (np.ndarray, list)):
        return [float(x) for x in v]
    if type(v).__name__ in ("ScenarioLine", "LineParams"):
        return [float(x) for x in v.J]
    return v


@pytest.mark.parametrize("view", ["line", "plant", "plant.params"])
def test_every_nested_attribute_takes_effect_or_raises(view):
    sc = r2r.Scenario.from_toml(TEXT, "views.toml")
    get = {"line": lambda: sc.line, "plant": lambda: sc.plant, "plant.params": lambda: sc.plant.params}[view]
    names = settable(get())
    assert names, view
    for name in names:
        new = changed(getattr(get(), name), sc)
        setattr(get(), name, new)
        # The scenario itself changed: a detached C++ copy and a fresh view read the new value.
        assert value(getattr(get().copy(), name)) == value(new), (view, name)
        assert value(getattr(get(), name)) == value(new), (view, name)
        back = getattr(get(), name)
        if isinstance(back, np.ndarray):  # arrays are read-only copies: no silent edit
            with pytest.raises(ValueError):
                back[0] = 0.5
    if view == "line":
        assert sc.model().params.J == pytest.approx(sc.line.J)  # what the controllers are built from
    name, bad = ("substeps", 0) if view == "plant" else ("J", [-1.0] * 3)
    before = value(getattr(get(), name))
    with pytest.raises(r2r.ConfigError):  # a bad value raises and changes nothing
        setattr(get(), name, bad)
    assert value(getattr(get(), name)) == before


def test_views_cover_every_line_and_plant_field():
    sc = r2r.Scenario.from_toml(TEXT, "views.toml")
    assert set(settable(sc.line)) == {"E", "A", "L", "R", "J", "f", "b"}
    assert {"integrator", "substeps", "noise", "seed", "params"} <= set(settable(sc.plant))
