"""Issue 18 items 1, 3 (Python runner) and 5: nmpc with several workers, duplicate labels, names and
seeds, one controller object shared by jobs, and the controller-kind grammar."""
import numpy as np
import pytest

import r2r

SHORT = """name = "short"
[simulation]
duration = 0.15
event_time = 0.05
[plant]
noise = true
[reference]
v0 = 0.01
tension = [30, 30, { step_at = 0.05, from = 30, to = 34 }, 30, 30, 30]
[effects.drive]
rate_limit = 100
delay = true
"""


@pytest.fixture()
def short():
    return r2r.Scenario.from_toml(SHORT, "short.toml")


# ---- item 5: the kind grammar ----------------------------------------------------------------------

def test_long_suffix_chain_is_refused_without_recursion(short):
    kind = "pi" + "+kf" * 40000
    with pytest.raises(r2r.ConfigError, match="characters long, must be at most 64") as e:
        r2r.make_controller(short, kind)
    assert len(str(e.value)) < 400
    with pytest.raises(r2r.ConfigError, match="at most 64"):
        r2r.ControllerSpec("x", kind=kind)


@pytest.mark.parametrize("kind", ["mppi+kf+kf", "lmpc+drive+drive", "pi+kf+kf"])
def test_each_suffix_at_most_once(short, kind):
    with pytest.raises(r2r.ConfigError, match="at most once"):
        r2r.make_controller(short, kind)
    with pytest.raises(r2r.ConfigError, match="at most once"):
        r2r.run_experiment(short, [kind], 1)


def test_suffixes_in_any_order(short):
    a = r2r.run(short, "lmpc+kf+drive")
    b = r2r.run(short, "lmpc+drive+kf")
    np.testing.assert_array_equal(a.u, b.u)
    assert r2r.parse_controller_kind("lmpc-l1+kf+drive") == {
        "base": "lmpc-l1", "drive": True, "kf": True, "effects": False, "startup": False,
        "oracle": False, "canonical": "lmpc-l1+drive+kf"}
    assert r2r.parse_controller_kind("mppi+startup+kf+effects") == {
        "base": "mppi", "drive": False, "kf": True, "effects": True, "startup": True,
        "oracle": False, "canonical": "mppi+effects+kf+startup"}
    with pytest.raises(r2r.ConfigError, match=r"unknown suffix '\+foo'"):
        r2r.parse_controller_kind("lmpc+foo")
    with pytest.raises(r2r.ConfigError, match="'\\+drive' needs lmpc, lmpc-l1 or mppi"):
        r2r.make_controller(short, "pi+kf+drive")
    # ControllerSpec takes the grammar, not only the base names.
    res = r2r.run_experiment(short, [r2r.ControllerSpec("kf", kind="pi+kf")], 1)
    assert res.failed() == 0


# ---- item 3: duplicates and shared controller objects -------------------------------------------

def test_duplicate_labels_names_and_seeds_are_refused(short):
    with pytest.raises(ValueError, match="label 'pi' appears more than once"):
        r2r.run_experiment(short, ["pi", "pi"], 1)
    with pytest.raises(ValueError, match="label 'a' appears more than once"):
        r2r.run_experiment(short, [("a", "pi"), ("a", "lmpc")], 1)
    with pytest.raises(ValueError, match="seed 1 appears more than once"):
        r2r.run_experiment(short, ["pi"], [1, 1])
    with pytest.raises(ValueError, match="name 'short' appears more than once"):
        r2r.run_experiment([short, short], ["pi"], 1)


@pytest.mark.parametrize("workers", [1, 2, 4])
def test_shared_controller_object_is_refused(short, workers):
    shared = r2r.make_controller(short, "pi")
    spec = r2r.ControllerSpec("shared", factory=lambda seed: shared)
    res = r2r.run_experiment(short, [spec], 4, workers=workers, stop_on_error=False)
    # The first job to call the factory gets the object; which job that is depends on the workers'
    # timing when there are several (seen failing under load with 4 workers when this asserted
    # job 0), so: exactly one job runs, every other one is refused with the reason.
    ok = [j for j in res.runs if j.ok]
    assert len(ok) == 1, [j.error for j in res.runs]
    if workers == 1:
        assert res.runs[0].ok
    for j in res.runs:
        if not j.ok:
            assert "same controller object" in j.error and "'shared'" in j.error
    with pytest.raises(r2r.ConfigError, match="same controller object"):
        r2r.run_experiment(short, [spec], 4, workers=workers)
    # A new controller per call is fine, and equals the runs built by name.
    fresh = r2r.ControllerSpec("fresh", factory=lambda seed: r2r.make_controller(short, "pi"))
    a = r2r.run_experiment(short, [fresh, "pi"], 3, workers=workers)
    assert a.failed() == 0
    for s in (1, 2, 3):
        np.testing.assert_array_equal(a.find("short", "fresh", s).trajectory.u, a.find("short", "pi", s).trajectory.u)


# ---- item 1: nmpc in parallel ---------------------------------------------------------------------

@pytest.mark.skipif(not r2r.HAVE_NMPC, reason="built without Ipopt")
def test_nmpc_with_two_workers_equals_one_worker(short):
    kinds = ["nmpc", "nmpc+kf", "pi"]
    one = r2r.run_experiment(short, kinds, 2, workers=1)
    two = r2r.run_experiment(short, kinds, 2, workers=2)
    assert one.failed() == 0 and two.failed() == 0
    for a, b in zip(one.runs, two.runs):
        np.testing.assert_array_equal(a.trajectory.u, b.trajectory.u)
    # A Python factory building nmpc controllers, too.
    spec = r2r.ControllerSpec("py_nmpc", factory=lambda seed: r2r.make_controller(short, "nmpc"))
    three = r2r.run_experiment(short, [spec], 2, workers=2)
    assert three.failed() == 0
    np.testing.assert_array_equal(three.runs[0].trajectory.u, one.runs[0].trajectory.u)
