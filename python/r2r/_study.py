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
