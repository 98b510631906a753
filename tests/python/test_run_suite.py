"""Issue 17 items 3 and 4: r2r.run_suite / r2r.merge_suite run the study engine of `r2r study` and
`r2r merge` (r2r::study), so their summary.csv is the CLI's byte for byte, sharded or not, and a
suite row takes every kind `r2r run -c` takes (mppi+kf); a bad kind is refused with the grammar's
rule by make_controller, a suite row (Python and CLI) and `r2r run`."""
import os
import shutil
import subprocess

import numpy as np
import pytest

import r2r

# A small suite on the tiny study scenario (0.8 s): a calibrated LMPC row (the r_scale bisection),
# an mppi+kf row (a suffixed kind in a suite row) and PI; 2 seeds.
SUITE = """[suite]
name = "py"
title = "Python run_suite"
seeds = 2

[[scenario]]
file = "tiny-step.toml"

[[controller]]
label = "lmpc"
kind = "lmpc"
match_amplitude = "pi"
calibration_seeds = 1

[[controller]]
label = "mppi_kf"
kind = "mppi+kf"
samples = 64

[[controller]]
label = "pi"
kind = "pi"
"""


@pytest.fixture()
def suite(tmp_path, root):
    shutil.copy(os.path.join(root, "tests", "study", "data", "tiny-step.toml"), tmp_path / "tiny-step.toml")
    path = tmp_path / "suite.toml"
    path.write_text(SUITE, encoding="utf-8")
    return path


def _cli(cli, *args, cwd=None):
    res = subprocess.run([cli, *args], capture_output=True, text=True, timeout=300, cwd=cwd)
    return res


def test_run_suite_equals_the_cli_byte_for_byte_unsharded_and_merged(cli, suite, tmp_path):
    res = _cli(cli, "study", str(suite), "--out", str(tmp_path / "cli"), "--workers", "2")
    assert res.returncode == 0, res.stderr
    want = (tmp_path / "cli" / "summary.csv").read_bytes()
    assert b"\npy-tiny" not in want  # (sanity: the scenario is tiny-step)
    assert b"tiny-step,mppi_kf," in want

    got = r2r.run_suite(suite, out=tmp_path / "py", workers=2)
    assert got["runs"] == got["total_jobs"] == 6 and got["shard"] == "1/1"
    assert (tmp_path / "py" / "summary.csv").read_bytes() == want
    assert sorted(os.listdir(tmp_path / "py" / "runs")) == sorted(os.listdir(tmp_path / "cli" / "runs"))

    # Shards: Python's 1/2 + 2/2 merged by Python, and Python's 1/2 + the CLI's 2/2 merged by the CLI.
    s1 = r2r.run_suite(suite, out=tmp_path / "s1", shard=(1, 2), workers=2)
    s2 = r2r.run_suite(str(suite), out=str(tmp_path / "s2"), shard="2/2", workers=2)
    assert s1["runs"] + s2["runs"] == 6 and s1["total_jobs"] == 6
    assert not (tmp_path / "s1" / "summary.csv").exists()  # a shard writes no summary
    m = r2r.merge_suite([tmp_path / "s2", tmp_path / "s1"], out=tmp_path / "merged")
    assert m["runs"] == 6
    assert (tmp_path / "merged" / "summary.csv").read_bytes() == want
    res = _cli(cli, "study", str(suite), "--out", str(tmp_path / "c2"), "--shard", "2/2", "--workers", "2")
    assert res.returncode == 0, res.stderr
    res = _cli(cli, "merge", str(tmp_path / "s1"), str(tmp_path / "c2"), "--out", str(tmp_path / "mixed"))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "mixed" / "summary.csv").read_bytes() == want
    # An incomplete set of shards is refused with the CLI's message.
    with pytest.raises(r2r.ConfigError, match="shard 2/2 is missing"):
        r2r.merge_suite([tmp_path / "s1"], out=tmp_path / "m2")
    assert not (tmp_path / "m2").exists()


def test_run_suite_refuses_bad_arguments_before_writing(suite, tmp_path):
    for kwargs, msg in [({"shard": "3/2"}, "--shard"), ({"shard": (0, 2)}, "--shard"), ({"shard": 2}, "shard = 2"),
                        ({"seeds": 0}, "seeds = 0"), ({"workers": -1}, "workers = -1"),
                        ({"seeds": True}, "seeds = True")]:
        with pytest.raises(r2r.ConfigError, match=msg):
            r2r.run_suite(suite, out=tmp_path / "o", **kwargs)
    with pytest.raises(r2r.ConfigError, match="suite.toml"):
        r2r.run_suite(tmp_path / "missing" / "suite.toml", out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_mppi_kf_runs_from_python(suite, tmp_path):
    sc = r2r.Scenario.load(str(tmp_path / "tiny-step.toml"))
    tr = r2r.run(sc, "mppi+kf", seed=3, samples=64)
    assert tr.u.shape[0] == 80 and np.isfinite(tr.u).all()
    # The seeded factory: the same run as r2r.run_experiment's job (kind, seed).
    res = r2r.run_experiment(sc, [r2r.ControllerSpec("kf", kind="mppi+kf", samples=64)], [3])
    np.testing.assert_array_equal(res.runs[0].trajectory.u, tr.u)


def test_a_bad_kind_is_refused_with_the_same_rule_everywhere(cli, suite, tmp_path):
    for kind in ("mppi+foo", "lmpc+kff", "pi+drive", "mppi+kf+kf"):
        with pytest.raises(r2r.ConfigError) as e:
            r2r.parse_controller_kind(kind)
        rule = str(e.value).split(": ", 1)[1]  # '--controller = "kind": RULE'
        sc = r2r.Scenario.load(str(tmp_path / "tiny-step.toml"))
        with pytest.raises(r2r.ConfigError) as e:
            r2r.make_controller(sc, kind)
        assert rule in str(e.value)
        bad = tmp_path / "bad.toml"
        bad.write_text(SUITE.replace('kind = "mppi+kf"', 'kind = "%s"' % kind), encoding="utf-8")
        with pytest.raises(r2r.ConfigError) as e:
            r2r.run_suite(bad, out=tmp_path / "o")
        assert rule in str(e.value) and "controller[2].kind" in str(e.value)
        res = _cli(cli, "study", str(bad), "--out", str(tmp_path / "o"))
        assert res.returncode == 2 and rule in res.stderr and "controller[2].kind" in res.stderr
        res = _cli(cli, "run", "-s", str(tmp_path / "tiny-step.toml"), "-c", kind)
        assert res.returncode == 2 and rule in res.stderr, res.stderr
    assert not (tmp_path / "o").exists()
