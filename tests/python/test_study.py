"""Issue 17 item 4: r2r.Study over the study library (r2r::study): a suite file's jobs, its run, shards
and merge are the CLI's (`r2r study`, `r2r merge`) byte for byte; Study.wins / r2r.wins are `r2r wins`
(a study with layout "wins"), cell for cell with the wall-clock columns aside."""
import csv
import io
import os

import pytest

import r2r
from test_run_suite import _cli, suite  # noqa: F401  (the suite fixture: tiny-step x lmpc, mppi_kf, pi x 2 seeds)

TIMING = {"compute_median_ms", "compute_p99_ms", "deadline_misses", "realtime_factor"}


def _cells(path):
    return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(io.StringIO(path.read_text()))]


def test_study_lists_runs_and_equals_the_cli_byte_for_byte(cli, suite, tmp_path):  # noqa: F811
    st = r2r.Study(suite)
    assert (st.name, st.layout, st.seeds, st.scenarios) == ("py", "plain", 2, ["tiny-step"])
    assert [r["label"] for r in st.rows] == ["lmpc", "mppi_kf", "pi"] and st.rows[1]["kind"] == "mppi+kf"
    jobs = st.runs()
    assert jobs == [("tiny-step", row, seed) for row in ("lmpc", "mppi_kf", "pi") for seed in (1, 2)]
    assert st.runs("2/2") == jobs[1::2] and st.runs((1, 2)) == jobs[0::2]
    assert r2r.Study(suite, seeds=1).runs() == jobs[0::2]

    res = _cli(cli, "study", str(suite), "--out", str(tmp_path / "cli"), "--workers", "2")
    assert res.returncode == 0, res.stderr
    want = (tmp_path / "cli" / "summary.csv").read_bytes()
    got = st.run(tmp_path / "py", workers=2)
    assert got["runs"] == got["total_jobs"] == 6
    assert (tmp_path / "py" / "summary.csv").read_bytes() == want
    s1 = st.run(tmp_path / "s1", shard="1/2", workers=2)
    res = _cli(cli, "study", str(suite), "--out", str(tmp_path / "s2"), "--shard", "2/2", "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert s1["runs"] == 3 and sorted(os.listdir(tmp_path / "s1" / "runs")) == sorted(
        "%s__%s__seed%d.csv" % j for j in st.runs("1/2"))
    r2r.Study.merge([tmp_path / "s1", tmp_path / "s2"], tmp_path / "m")
    assert (tmp_path / "m" / "summary.csv").read_bytes() == want
    rows = r2r.Study.summary(tmp_path / "m")
    assert len(rows) == 3 * 6  # rows x spans
    assert rows[0]["scenario"] == "tiny-step" and rows[0]["span"] == 1 and isinstance(rows[0]["iae_mean"], float)


def test_wins_from_python_is_the_cli_s_wins(cli, suite, tmp_path):  # noqa: F811
    scenario = str(tmp_path / "tiny-step.toml")
    st = r2r.Study.wins([scenario], "pi,lmpc+kf", seeds=2)
    assert (st.layout, st.seeds, [r["label"] for r in st.rows]) == ("wins", 2, ["pi", "lmpc+kf"])
    assert st.runs("2/2") == [("tiny-step", "pi", 2), ("tiny-step", "lmpc+kf", 2)]
    res = _cli(cli, "wins", "-s", scenario, "-c", "pi,lmpc+kf", "--seeds", "2", "-o", str(tmp_path / "cli"))
    assert res.returncode == 0, res.stderr
    want = _cells(tmp_path / "cli" / "summary.csv")
    assert [(r["controller"], r["runs"]) for r in want] == [("pi", "2"), ("lmpc+kf", "2")]
    got = r2r.wins(scenario, tmp_path / "py", controllers=["pi", "lmpc+kf"], seeds=2)
    assert got["runs"] == 4
    assert _cells(tmp_path / "py" / "summary.csv") == want
    assert sorted(os.listdir(tmp_path / "py" / "runs")) == sorted(os.listdir(tmp_path / "cli" / "runs"))
    st.run(tmp_path / "w1", shard=(1, 2))
    st.run(tmp_path / "w2", shard=(2, 2))
    res = _cli(cli, "merge", str(tmp_path / "w1"), str(tmp_path / "w2"), "--out", str(tmp_path / "wm"))
    assert res.returncode == 0, res.stderr
    assert _cells(tmp_path / "wm" / "summary.csv") == want


def test_study_refuses_bad_input_with_the_cli_s_messages(suite, tmp_path):  # noqa: F811
    with pytest.raises(r2r.ConfigError, match="suite.toml"):
        r2r.Study(tmp_path / "missing" / "suite.toml")
    with pytest.raises(r2r.ConfigError, match="is given twice"):
        r2r.Study.wins([str(tmp_path / "tiny-step.toml")], "pi,pi")
    with pytest.raises(r2r.ConfigError, match="--shard"):
        r2r.Study(suite).runs("3/2")
    with pytest.raises(r2r.ConfigError, match="seeds = 0"):
        r2r.Study(suite, seeds=0)
    assert not (tmp_path / "o").exists()
