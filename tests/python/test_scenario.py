"""Scenarios from files, text and the paper functions; errors carry the CLI's message."""
import pickle
import subprocess

import numpy as np
import pytest

import r2r


def test_load_and_properties(scenario_file):
    sc = r2r.Scenario.load(scenario_file)
    assert sc.name == "paper-tension-step" and sc.n == 6 and sc.dt == 0.01 and sc.steps == 300
    assert sc.path == scenario_file and "[mppi]" in sc.toml
    assert "paper-tension-step" in repr(sc) and "seed=1" in repr(sc)
    x0 = sc.initial_state()
    assert x0.shape == (12,) and x0[2] == 20.0
    w = sc.reference_window(60, 3)
    assert len(w) == 3 and w[0].T[2] == 44.0 and w[2].t == pytest.approx(0.62)


def test_paper_functions_equal_the_files(root):
    for fn, fname in ((r2r.paper_tension_step, "paper-tension-step"), (r2r.paper_speed_up, "paper-speed-up")):
        a = fn()
        b = r2r.Scenario.load("%s/scenarios/%s.toml" % (root, fname))
        assert a.name == b.name
        ta, tb = r2r.simulate_open_loop(a), r2r.simulate_open_loop(b)
        assert ta.to_csv() == tb.to_csv()
        # and the controller sections are the file's
        ca, cb = r2r.make_controller(a, "mppi", samples=300), r2r.make_controller(b, "mppi", samples=300)
        assert repr(ca.settings) == repr(cb.settings)


def test_error_message_is_the_cli_message(cli, tmp_path, scenario_file):
    text = open(scenario_file, encoding="utf-8").read().replace("J = 0.95", "J = -0.95")
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    res = subprocess.run([cli, "run", "-s", str(bad), "-c", "pi", "-o", str(tmp_path / "o.csv")],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    cli_msg = res.stderr.strip()
    assert cli_msg.startswith("r2r: error: ")
    with pytest.raises(r2r.ScenarioError) as e:
        r2r.Scenario.load(str(bad))
    assert str(e.value) == cli_msg[len("r2r: error: "):]
    assert isinstance(e.value, ValueError) and isinstance(e.value, r2r.ConfigError)
    assert str(bad) in str(e.value) and "line.J" in str(e.value)


@pytest.mark.parametrize("text,needle", [
    ("name = 'x'\n[line]\nn = 6\nbogus = 1\n", "bogus"),
    ("[[[ not toml", "<t>"),
    ("", "<t>"),
])
def test_from_toml_errors(text, needle):
    with pytest.raises(r2r.ScenarioError, match=needle.replace("[", r"\[")):
        r2r.Scenario.from_toml(text, "<t>")


def test_missing_file():
    with pytest.raises(r2r.ScenarioError, match="nope.toml"):
        r2r.Scenario.load("/nonexistent/nope.toml")


def test_pickle_roundtrip_keeps_changes(scenario_file):
    for sc in (r2r.Scenario.load(scenario_file), r2r.paper_speed_up()):
        sc.duration = 0.7
        sc.seed = 42
        sc.noise = False
        sc.name = "renamed"
        back = pickle.loads(pickle.dumps(sc))
        assert repr(back) == repr(sc)
        assert r2r.simulate_open_loop(back).to_csv() == r2r.simulate_open_loop(sc).to_csv()


def test_bad_setters(scenario_file):
    sc = r2r.Scenario.load(scenario_file)
    with pytest.raises(r2r.ConfigError, match="simulation.duration"):
        sc.duration = -1.0
    assert sc.duration == 3.0
    with pytest.raises(r2r.ConfigError, match="event_time"):
        sc.event_time = float("nan")
    with pytest.raises(r2r.ConfigError):
        sc.reference_window(0, 0)


def test_open_loop_torque_forms():
    sc = r2r.paper_tension_step()
    sc.event_time = 0.0  # the metrics window must hold a sample of the shorter run
    sc.duration = 0.2
    sc.noise = False
    eq = sc.reference_at(0.0).u_eq
    a = r2r.simulate_open_loop(sc, eq)
    b = r2r.simulate_open_loop(sc, lambda t: eq)
    np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(r2r.ConfigError, match="shape"):
        r2r.simulate_open_loop(sc, np.zeros(5))
    with pytest.raises(r2r.ConfigError, match="finite"):
        r2r.simulate_open_loop(sc, lambda t: np.full(6, np.nan))
    with pytest.raises(ZeroDivisionError):
        r2r.simulate_open_loop(sc, lambda t: 1 / 0)


def test_trajectory_views_and_pickle():
    sc = r2r.paper_tension_step()
    sc.event_time = 0.0
    sc.duration = 0.3
    tr = r2r.run(sc, "pi")
    assert tr.T.shape == (30, 6) and tr.x.shape == (30, 12) and tr.u.shape == (30, 6)
    assert not tr.T.flags.owndata and not tr.T.flags.writeable  # views into the C++ trajectory
    np.testing.assert_array_equal(tr.T, tr.x[:, :6])
    np.testing.assert_array_equal(tr.v_ref, tr.x_ref[:, 6:])
    assert tr.status.dtype.kind == "i" and set(tr.status_names) == {"ok"}
    assert (tr.compute_time > 0).all()
    view = tr.T
    del tr
    assert np.isfinite(view).all()  # the view keeps its trajectory alive
    tr = r2r.run(sc, "pi")
    back = pickle.loads(pickle.dumps(tr))
    assert back.to_csv() == tr.to_csv()


def test_setters_refuse_a_run_too_large_and_an_event_outside_it():
    sc = r2r.paper_tension_step()
    with pytest.raises(r2r.ConfigError, match=r"simulation.duration.*MB"):
        sc.duration = 5.0e4  # 5e6 periods of 6 spans: about 6.8 GB, above the 4 GiB cap, refused up front
    assert sc.duration == 3.0  # unchanged
    with pytest.raises(r2r.ConfigError, match="event_time"):
        sc.event_time = 3.5  # after the last sample of a 3 s run
    assert sc.event_time == 0.5
    sc.event_time = 2.99  # the last sample time (steps - 1) dt
    with pytest.raises(r2r.ConfigError, match="event_time"):
        sc.duration = 1.0  # would leave the event outside the run


def _states(tr):
    """The trajectory without its compute times: state and torque rows."""
    return np.hstack([tr.x, tr.u])


def test_line_and_plant_assignments_take_effect_or_raise():
    # Issue 17: sc.line.J = [...] used to edit a copy and change nothing.
    sc = r2r.paper_tension_step()
    n = sc.line.n
    base = _states(r2r.run(sc, "pi"))
    sc.line.J = [0.2] * n
    assert list(sc.line.J) == [0.2] * n
    assert list(r2r.LineModel(sc.line).params.J) == [0.2] * n  # a view converts to LineParams
    edited = _states(r2r.run(sc, "pi"))
    assert not np.array_equal(edited, base)  # the run uses the edited inertia
    # a bad value raises, naming the field, and leaves the scenario as it was
    with pytest.raises(r2r.ConfigError, match=r"line.J\[2\] = -1"):  # 1-based, as in the files
        sc.line.J = [0.2, -1.0] + [0.2] * (n - 2)
    assert list(sc.line.J) == [0.2] * n
    with pytest.raises(r2r.ConfigError):
        sc.line.J = [0.2] * (n - 1)  # wrong size for the scenario
    # element assignment cannot silently edit a copy: the arrays are read-only
    with pytest.raises(ValueError):
        sc.line.J[0] = 0.5
    # the whole line, and a detached copy
    p = sc.line.copy()
    p.J = [0.95] * n
    assert list(sc.line.J) == [0.2] * n  # copy() is detached
    sc.line = p
    assert np.array_equal(_states(r2r.run(sc, "pi")), base)
    # plant options write through and are validated
    sc.plant.noise = False
    assert sc.plant.noise is False and sc.noise is False
    with pytest.raises(r2r.ConfigError, match="substeps"):
        sc.plant.substeps = 0
    assert sc.plant.substeps >= 1
    assert sc.plant.params is None


def test_edits_travel_with_the_pickle():
    sc = r2r.paper_tension_step()
    n = sc.line.n
    sc.line.J = [0.3] * n
    sc.plant.substeps = 4
    back = pickle.loads(pickle.dumps(sc))
    assert list(back.line.J) == [0.3] * n and back.plant.substeps == 4
    assert np.array_equal(_states(r2r.run(back, "pi")), _states(r2r.run(sc, "pi")))
