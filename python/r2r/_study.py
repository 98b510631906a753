"""Study suites from Python: the engine of `r2r study` and `r2r merge` (r2r::study, docs/study.md).

run_suite(path, out) is `r2r study path --out out`; with shard="I/N" it runs the I-th of N
deterministic slices (run CSVs and a manifest only), and merge_suite(dirs, out) is `r2r merge`: the
same library calls as the CLI, so summary.csv, tables.md, the manifest and the run CSVs are the
CLI's byte for byte (the compute_time_s column of a run CSV aside: a wall time).
"""
import os

from . import _r2r


def _shard_text(shard):
    if isinstance(shard, str):
        return shard
    if isinstance(shard, (tuple, list)) and len(shard) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) for v in shard):
        return "%d/%d" % (shard[0], shard[1])
    raise _r2r.ConfigError("run_suite: shard = %r: must be \"I/N\" or a pair (I, N) of integers" % (shard,))


def _int_in(name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, int):
        raise _r2r.ConfigError("run_suite: %s = %r: must be an integer in [%d, %d]" % (name, value, lo, hi))
    if not lo <= value <= hi:
        raise _r2r.ConfigError("run_suite: %s = %d: must be in [%d, %d]" % (name, value, lo, hi))
    return value


def _path(name, value):
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError("%s must be a path (str or os.PathLike), got %s" % (name, type(value).__name__))
    return os.fspath(value)


def run_suite(suite, out, shard="1/1", seeds=None, workers=0, plot_script=None, verbose=False):
    """run_suite(suite, out, shard="1/1", seeds=None, workers=0, plot_script=None, verbose=False) -> dict

    `r2r study SUITE --out OUT [--shard I/N] [--seeds N] [--workers W]`: runs the suite file's
    scenarios x controller rows x seeds (the rows take every kind `r2r run -c` takes: "mppi+kf",
    ...) into OUT (staged beside it and moved into place, as the CLI does). shard: "I/N" or (I, N):
    only the I-th of N deterministic slices runs, writing its run CSVs and manifest.txt (combine
    all N with merge_suite); unsharded, OUT also gets summary.csv and tables.md. seeds: seeds 1..N
    instead of the suite's (1..100000). workers: parallel runs (0: all cores; at most 256).
    plot_script: scripts/plot_paper.py for a suite with plots = "paper" (None: no figures, as
    --no-plots). verbose: print the progress and tables as the CLI does.

    Returns {"out", "shard", "runs" (this shard's), "total_jobs", "figures", "wall_s"}. Bad input
    raises r2r.ConfigError with the CLI's message (file:line: key: rule) before anything is written.
    """
    suite = _path("run_suite: suite", suite)
    out = _path("run_suite: out", out)
    if seeds is not None:
        seeds = _int_in("seeds", seeds, 1, 100000)
    workers = _int_in("workers", workers, 0, 256)
    script = "" if plot_script is None else _path("run_suite: plot_script", plot_script)
    return _r2r._run_suite(suite, out, _shard_text(shard), seeds, workers, script, bool(verbose))


def merge_suite(dirs, out, plot_script=None, verbose=False):
    """merge_suite(dirs, out, plot_script=None, verbose=False) -> dict: `r2r merge DIR... --out OUT`.

    Combines the outputs of run_suite(..., shard="I/N") (or `r2r study --shard`) for I = 1..N into
    OUT: the run CSVs, and summary.csv and tables.md identical to those of one unsharded run.
    Incomplete, duplicated or foreign shards raise r2r.ConfigError (the CLI's messages).
    """
    if isinstance(dirs, (str, os.PathLike)):
        raise TypeError("merge_suite: dirs must be a list of shard directories, not one path")
    dirs = [_path("merge_suite: dirs[%d]" % i, d) for i, d in enumerate(dirs)]
    out = _path("merge_suite: out", out)
    script = "" if plot_script is None else _path("merge_suite: plot_script", plot_script)
    return _r2r._merge_suite(dirs, out, script, bool(verbose))


_WINS_DEFAULT = ("pi", "lmpc", "lmpc+kf", "lmpc-l1", "lmpc-l1+kf", "mppi", "mppi+kf")  # `r2r wins -c`'s default


def _number(text):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


class Study:
    """Study(suite): a study suite file (docs/study.md), read and checked at once (r2r.ConfigError
    with the CLI's file:line: key: rule before anything runs). Study.wins(scenarios, controllers)
    is the study `r2r wins` runs (layout "wins", one row per controller kind).

    Attributes: name, title, layout ("plain" | "paper" | "wins"), seeds, scenarios (names), rows
    (dicts: label, kind, description). runs(shard) lists a shard's jobs; run(out, ...) is
    `r2r study SUITE --out OUT` (or `r2r wins ... -o OUT`); Study.merge(dirs, out) is `r2r merge`;
    Study.summary(out) reads OUT/summary.csv. The same library calls as the CLI: the outputs are the
    CLI's byte for byte (wall-clock columns aside).
    """

    def __init__(self, suite, seeds=None):
        self._suite = _path("Study: suite", suite)
        self._wins = None
        self._seeds = None if seeds is None else _int_in("seeds", seeds, 1, 100000)
        self._info = _r2r._suite_info(self._suite, "1/1", self._seeds)

    @classmethod
    def wins(cls, scenarios, controllers=_WINS_DEFAULT, seeds=10):
        """Study.wins(scenarios, controllers=("pi", ..., "mppi+kf"), seeds=10): `r2r wins -s ... -c ...
        --seeds N` as a Study: scenario files x controller kinds (any of `r2r run -c`'s) x seeds."""
        if isinstance(scenarios, (str, os.PathLike)):
            scenarios = [scenarios]
        if isinstance(controllers, str):
            controllers = [c for c in controllers.split(",") if c]
        self = cls.__new__(cls)
        self._suite = None
        self._seeds = _int_in("seeds", seeds, 1, 1000)
        self._wins = ([_path("Study.wins: scenarios[%d]" % i, s) for i, s in enumerate(scenarios)],
                      [str(c) for c in controllers])
        self._info = _r2r._wins_info(self._wins[0], self._wins[1], self._seeds, "1/1")
        return self

    name = property(lambda self: self._info["name"])
    title = property(lambda self: self._info["title"])
    layout = property(lambda self: self._info["layout"])
    seeds = property(lambda self: self._info["seeds"])
    scenarios = property(lambda self: list(self._info["scenarios"]))
    rows = property(lambda self: [dict(r) for r in self._info["rows"]])

    def __repr__(self):
        return "Study(%r: %d scenarios x %d rows x %d seeds, layout %r)" % (
            self.name, len(self.scenarios), len(self.rows), self.seeds, self.layout)

    def runs(self, shard="1/1"):
        """The jobs of a shard ("I/N" or (I, N)) as (scenario, row, seed) tuples, in job order."""
        if self._wins is not None:
            info = _r2r._wins_info(self._wins[0], self._wins[1], self._seeds, _shard_text(shard))
        else:
            info = _r2r._suite_info(self._suite, _shard_text(shard), self._seeds)
        return [tuple(j) for j in info["jobs"]]

    def run(self, out, shard="1/1", workers=None, plot_script=None, verbose=False):
        """Runs the study (or the shard "I/N" / (I, N) of it) into out, as the CLI does; returns
        {"out", "shard", "runs", "total_jobs", "figures", "wall_s"}. workers: parallel runs (default:
        all cores for a suite, 2 for a wins study, as the CLI's defaults)."""
        out = _path("Study.run: out", out)
        if self._wins is None:
            return run_suite(self._suite, out, shard=shard, seeds=self._seeds,
                             workers=0 if workers is None else workers, plot_script=plot_script, verbose=verbose)
        workers = _int_in("workers", 2 if workers is None else workers, 1, 256)
        return _r2r._run_wins(self._wins[0], self._wins[1], self._seeds, out, _shard_text(shard), workers, bool(verbose))

    @staticmethod
    def merge(dirs, out, plot_script=None, verbose=False):
        """`r2r merge DIR... --out OUT` (merge_suite): every shard's output into one."""
        return merge_suite(dirs, out, plot_script=plot_script, verbose=verbose)

    @staticmethod
    def summary(out):
        """OUT/summary.csv of a finished (unsharded or merged) study as a list of dicts, numbers as
        int or float ("nan" included)."""
        import csv
        path = os.path.join(_path("Study.summary: out", out), "summary.csv")
        with open(path, newline="", encoding="utf-8") as f:
            return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]


def wins(scenarios, out, controllers=_WINS_DEFAULT, seeds=10, workers=2, shard="1/1", verbose=False):
    """wins(scenarios, out, controllers=..., seeds=10, workers=2, shard="1/1", verbose=False) -> dict:
    `r2r wins -s S... -c C,... --seeds N --workers W -o OUT` (Study.wins(...).run(out, ...)); the
    `--band` flag has no keyword (set the band in the scenario files)."""
    return Study.wins(scenarios, controllers, seeds).run(out, shard=shard, workers=workers, verbose=verbose)
