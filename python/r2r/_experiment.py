"""The experiment runner from Python: scenarios x controllers x seeds with common random numbers.

Jobs run on the C++ runner's thread pool (r2r::run_experiment); a job's plant noise seed is its
seed, and a controller built by name gets the same seed as `r2r run --seed` gives it, so a job
(scenario, controller, seed) is the run `r2r run -s FILE -c NAME --seed SEED`.
"""
from . import _r2r

#: Fields of RunMetricsStats that come from wall-clock timings (they differ between any two runs).
TIMING_FIELDS = ("compute_median", "compute_p99", "compute_max", "deadline_misses")


class ControllerSpec:
    """ControllerSpec(label, kind=None, factory=None, **overrides): one controller configuration.

    Either kind (a make_controller name, with the CLI's overrides: samples=, iterations=, cost=, ...)
    or factory (a callable seed -> r2r.Controller, e.g. a Python controller class; called from the
    runner's threads with the GIL held). label names the configuration in results.
    """

    def __init__(self, label, kind=None, factory=None, **overrides):
        if (kind is None) == (factory is None):
            raise TypeError("ControllerSpec(%r): give exactly one of kind= or factory=" % (label,))
        if factory is not None and overrides:
            raise TypeError("ControllerSpec(%r): overrides apply to kind= only" % (label,))
        if factory is not None and not callable(factory):
            raise TypeError("ControllerSpec(%r): factory must be callable (seed -> r2r.Controller)" % (label,))
        if kind is not None:
            if not isinstance(kind, str):
                raise TypeError("ControllerSpec(%r): kind must be a str, got %r" % (label, type(kind).__name__))
            # The C++ grammar (base kind; +kf, +drive, +effects, +oracle, +startup each at most once): ConfigError naming the rule.
            _r2r.parse_controller_kind(kind, "ControllerSpec(%r): kind" % (label,))
        self.label = str(label)
        self.kind = kind
        self.factory = factory
        self.overrides = dict(overrides)

    def spec(self):
        """What the C++ runner gets: (kind, overrides) or the factory."""
        return (self.kind, self.overrides) if self.kind is not None else self.factory

    def __repr__(self):
        if self.kind is not None:
            args = "".join(", %s=%r" % kv for kv in sorted(self.overrides.items()))
            return "ControllerSpec(%r, kind=%r%s)" % (self.label, self.kind, args)
        return "ControllerSpec(%r, factory=%r)" % (self.label, self.factory)


def _as_spec(c):
    if isinstance(c, ControllerSpec):
        return c
    if isinstance(c, str):
        return ControllerSpec(c, kind=c)
    if isinstance(c, tuple) and len(c) == 2 and isinstance(c[0], str):
        label, what = c
        return ControllerSpec(label, kind=what) if isinstance(what, str) else ControllerSpec(label, factory=what)
    raise TypeError("controllers: each must be a ControllerSpec, a kind name, or (label, kind or factory); got %r" % (c,))


def _seeds(seeds):
    if isinstance(seeds, int):
        if seeds < 1:
            raise _r2r.ConfigError("seeds = %d: must be >= 1 (seeds 1..n) or a list of seeds" % seeds)
        return list(range(1, seeds + 1))
    out = [int(s) for s in seeds]
    if not out or any(s < 0 for s in out):
        raise _r2r.ConfigError("seeds: must be a non-empty list of non-negative integers")
    seen = set()
    for s in out:
        if s in seen:
            # Results are grouped by (scenario, controller, seed): a repeated seed would be merged.
            raise _r2r.ConfigError("seeds: seed %d appears more than once; each seed at most once" % s)
        seen.add(s)
    return out


def make_jobs(scenarios, controllers, seeds):
    """The full factorial in the C++ runner's order (scenario-major, then controller, then seed):
    a list of (scenario, label, spec, seed)."""
    if isinstance(scenarios, _r2r.Scenario):
        scenarios = [scenarios]
    specs = [_as_spec(c) for c in controllers]
    seeds = _seeds(seeds)
    for s in scenarios:
        if not isinstance(s, _r2r.Scenario):
            raise TypeError("scenarios: each must be an r2r.Scenario, got %r" % type(s).__name__)
    if not scenarios or not specs:
        raise _r2r.ConfigError("run_experiment: needs at least one scenario and one controller")
    # Results are grouped by scenario name and controller label: repeated ones would be merged.
    labels, names = set(), set()
    for c in specs:
        if c.label in labels:
            raise _r2r.ConfigError("controllers: label %r appears more than once; each label at most once "
                                   "(give the configurations different labels)" % (c.label,))
        labels.add(c.label)
    for s in scenarios:
        if s.name in names:
            raise _r2r.ConfigError("scenarios: name %r appears more than once; each scenario name at most once"
                                   % (s.name,))
        names.add(s.name)
    return [(s, c.label, c.spec(), seed) for s in scenarios for c in specs for seed in seeds]


def run_experiment(scenarios, controllers, seeds, *, workers=0, keep_trajectories=True, stop_on_error=True,
                   progress=None, **metric_options):
    """run_experiment(scenarios, controllers, seeds, *, workers=0, ...) -> ExperimentResult.

    scenarios: a Scenario or a list; controllers: ControllerSpecs (or kind names, or (label, kind or
    factory) pairs); seeds: n (seeds 1..n) or a list. workers: threads (0 = all cores); results do
    not depend on it. keep_trajectories: keep each run's Trajectory. stop_on_error: raise the first
    failure (in job order) instead of recording it in JobResult.error. progress: callable
    (done, total, elapsed_s, failed). metric_options: MetricOptions (band=, event_time=, ...).
    Refused (ConfigError, a ValueError): a repeated controller label, scenario name or seed, and a
    factory that returns the same controller object for two jobs (each job needs its own). Kinds that
    are not thread-safe (nmpc) run one at a time whatever workers is.
    The summary of the result: r2r.summary(result).
    """
    jobs = make_jobs(scenarios, controllers, seeds)
    return _r2r._run_experiment(jobs, int(workers), _r2r.MetricOptions(**metric_options), bool(keep_trajectories),
                                bool(stop_on_error), progress)


def summary(result, deterministic=False):
    """summary(result, deterministic=False) -> list of dicts, one per scenario x controller group
    (ExperimentResult.groups(), aggregated by the C++ code): scenario, controller, runs, failed and
    every field of RunMetricsStats. deterministic=True drops the fields measured from wall-clock
    time (TIMING_FIELDS), which differ between any two executions."""
    rows = []
    for g in result.groups():
        d = {"scenario": g.scenario, "controller": g.controller, "runs": len(g.runs),
             "failed": sum(1 for j in g.runs if not result.runs[j].ok)}
        stats = g.stats.to_dict()
        if deterministic:
            for k in TIMING_FIELDS:
                stats.pop(k, None)
        d["stats"] = stats
        rows.append(d)
    return rows
