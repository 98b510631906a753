"""A closed-loop run from Python is the run of `r2r run`, bit for bit: the same CSV text in every
column but the wall-clock compute_time_s, for lmpc, pi and mppi (and ff, lmpc-l1)."""
import csv
import io
import subprocess

import numpy as np
import pytest

import r2r


def cli_csv(cli, scenario, controller, out, args):
    cmd = [cli, "run", "-s", scenario, "-c", controller, "-o", str(out)] + args
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    with open(out, encoding="utf-8") as f:
        return f.read()


def rows_without_timing(text):
    rows = list(csv.reader(io.StringIO(text)))
    header = rows[0]
    assert header[-2:] == ["compute_time_s", "status"]
    k = header.index("compute_time_s")
    return [r[:k] + r[k + 1:] for r in rows]


CASES = [
    ("lmpc", 5, {}),
    ("pi", 5, {}),
    ("ff", 2, {}),
    ("lmpc-l1", 4, {}),
    ("mppi", 7, {"samples": 2000}),
    ("mppi", 3, {"samples": 1000, "cost": "quadratic+l1", "iterations": 2, "target_ess": 100}),
]


@pytest.mark.parametrize("controller,seed,overrides", CASES, ids=[c[0] + str(i) for i, c in enumerate(CASES)])
def test_closed_loop_equals_cli(cli, short_scenario_file, tmp_path, controller, seed, overrides):
    args = ["--seed", str(seed)]
    for k, v in overrides.items():
        args += ["--" + k.replace("_", "-"), str(v)]
    expected = cli_csv(cli, short_scenario_file, controller, tmp_path / "cli.csv", args)

    sc = r2r.Scenario.load(short_scenario_file)
    ctrl = r2r.make_controller(sc, controller, seed=seed, **overrides)
    tr = r2r.run_closed_loop(sc, ctrl, seed=seed)
    got = tr.to_csv()
    assert tr.steps == 80
    assert rows_without_timing(got) == rows_without_timing(expected)
    # The numpy fields hold the same numbers as the CSV (shortest round-trip formatting).
    data = np.genfromtxt(io.StringIO(expected), delimiter=",", names=True, dtype=None, encoding="utf-8")
    np.testing.assert_array_equal(tr.t, data["t"])
    np.testing.assert_array_equal(tr.T[:, 2], data["T3"])
    np.testing.assert_array_equal(tr.u[:, 5], data["u6"])
    np.testing.assert_array_equal(tr.v_ref[:, 0], data["vref1"])


def test_run_helper_and_written_file_equal_cli(cli, short_scenario_file, tmp_path):
    expected = cli_csv(cli, short_scenario_file, "mppi", tmp_path / "cli.csv",
                       ["--seed", "2", "--samples", "500", "--noise", "off"])
    sc = r2r.Scenario.load(short_scenario_file)
    tr = r2r.run(sc, "mppi", seed=2, noise=False, samples=500)
    out = tmp_path / "py.csv"
    tr.to_csv(str(out))
    assert rows_without_timing(out.read_text(encoding="utf-8")) == rows_without_timing(expected)


def test_without_seed_equals_cli_without_seed(cli, short_scenario_file, tmp_path):
    # No --seed: the file's plant seed and the controller's own default seed, not seed 1's.
    expected = cli_csv(cli, short_scenario_file, "mppi", tmp_path / "cli.csv", ["--samples", "500"])
    sc = r2r.Scenario.load(short_scenario_file)
    tr = r2r.run_closed_loop(sc, r2r.make_controller(sc, "mppi", samples=500))
    assert rows_without_timing(tr.to_csv()) == rows_without_timing(expected)
    seeded = r2r.run(sc, "mppi", seed=1, samples=500)
    assert not np.array_equal(seeded.u, tr.u)


def test_open_loop_equals_cli_simulate(cli, short_scenario_file, tmp_path):
    out = tmp_path / "open.csv"
    res = subprocess.run([cli, "simulate", "-s", short_scenario_file, "-o", str(out), "--seed", "9"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    sc = r2r.Scenario.load(short_scenario_file)
    sc.seed = 9
    tr = r2r.simulate_open_loop(sc)
    assert not tr.closed_loop
    assert tr.to_csv() == out.read_text(encoding="utf-8")


def test_metrics_match_cli_summary(cli, short_scenario_file, tmp_path):
    res = subprocess.run([cli, "run", "-s", short_scenario_file, "-c", "pi", "-o", str(tmp_path / "pi.csv")],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    avg = [ln for ln in res.stdout.splitlines() if ln.strip().startswith("avg")][0].split()
    sc = r2r.Scenario.load(short_scenario_file)
    m = r2r.metrics(r2r.run(sc, "pi"), sc)
    assert "%.2f" % m.mean_convergence_time == avg[1]
    assert "%.2f" % m.mean_max_deviation_pct == avg[2]
    assert "%.3f" % m.mean_iae == avg[3]
    assert len(m.spans) == 6 and m.spans[2].stepped
