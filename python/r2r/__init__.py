"""r2r: MPPI control of roll-to-roll web lines, from Python and numpy (docs/python.md).

The C++ core (model, plant, MPPI, LMPC, PI, NMPC, metrics, experiment runner) compiled into
r2r._r2r, with numpy arrays in and out and the GIL released while C++ runs. Units are SI: tensions
[N], speeds [m/s], torques [N m], times [s].

    import r2r
    sc = r2r.paper_tension_step()                      # or r2r.Scenario.load("file.toml")
    ctrl = r2r.make_controller(sc, "mppi", samples=3000, cost="quadratic+l1")
    tr = r2r.run_closed_loop(sc, ctrl, seed=1)          # tr.T, tr.u, ... numpy views
    m = r2r.metrics(tr, sc)                             # the paper's metrics
    tr.to_csv("mppi.csv")                               # the CLI's CSV
"""
import os as _os

from . import _r2r
from ._r2r import (  # noqa: F401  (re-exported API)
    AntiWindup,
    CallbackError,
    CollapseRemedy,
    ComputeTimeStats,
    ConfigError,
    Controller,
    ControlCostReference,
    CostBatch,
    CostIntegration,
    CostSpec,
    CostTerm,
    Equilibrium,
    ExperimentGroup,
    ExperimentResult,
    FillRule,
    Integrator,
    JobResult,
    L1Tension,
    LineModel,
    LineParams,
    LmpcController,
    LmpcSettings,
    LmpcSolver,
    LmpcVariant,
    MetricOptions,
    MppiBackend,
    MppiController,
    MppiIsa,
    MppiSettings,
    NormalTransform,
    PiController,
    PiSettings,
    Plant,
    PlantOptions,
    QpSettings,
    QuadraticTracking,
    ReferencePoint,
    ReferenceWindow,
    RunMetrics,
    RunMetricsStats,
    Scenario,
    ScenarioError,
    SpanMetrics,
    SpanMetricsStats,
    Stat,
    StepResult,
    TensionBand,
    TensionLimits,
    Trajectory,
    UncertaintyDistribution,
    UncertaintyRisk,
    aggregate,
    bryson_q,
    controller_kinds,
    mppi_backend,
    mppi_cuda_compiled,
    mppi_cuda_devices,
    mppi_isas_built,
    parse_controller_kind,
    percentile,
    reduction_pct,
    simulate_open_loop,
)

if _r2r.HAVE_NMPC:
    from ._r2r import NmpcController, NmpcSettings  # noqa: F401

from ._r2r import excite, identify  # noqa: F401  (identification, issue 21: docs/identification.md)
from ._r2r import controller_sections, settings_keys, settings_sections  # noqa: F401  (the key tables)
# The settings of [controller], [cost], [quality], [estimator], [effects.*] and [layout.*] (issue 17).
from ._r2r import (  # noqa: F401
    BacklashSettings, CostSettings, Criterion, DancerSettings, DriveSettings, EstimatorSettings, LeadRollSettings,
    MeasurementSettings, QualitySettings, RewindLoopSettings, RewindSettings, SharedSettings, SlackSettings,
    UnwindSettings,
)
from ._experiment import ControllerSpec, run_experiment, summary  # noqa: F401
from ._study import Study, merge_suite, run_suite, wins  # noqa: F401  (the study engine, docs/study.md)

from ._settings_view import read_only_settings as _read_only_settings

for _cls in (MppiController, LmpcController, PiController) + ((NmpcController,) if _r2r.HAVE_NMPC else ()):
    if hasattr(_cls, "settings"):
        _read_only_settings(_cls)

__version__ = _r2r.__version__
HAVE_NMPC = _r2r.HAVE_NMPC
#: Trajectory.status codes -> names (r2r::ControlStatus).
STATUS_NAMES = ("ok", "invalid_state", "solver_failed", "max_iterations")

_SCENARIO_DIR = _os.path.join(_os.path.dirname(__file__), "scenarios")


def _paper(name):
    with open(_os.path.join(_SCENARIO_DIR, name + ".toml"), encoding="utf-8") as f:
        return Scenario._paper(name, f.read())


def paper_tension_step():
    """paper_tension_step() -> Scenario: section 5.2, web-3 tension step 20 -> 44 N at t = 0.5 s, 3 s.

    The scenario data is the C++ r2r::paper_tension_step(); the controller sections ([mppi], [cost])
    are those of scenarios/paper-tension-step.toml, so make_controller builds what
    `r2r run -s scenarios/paper-tension-step.toml -c NAME` builds.
    """
    return _paper("paper-tension-step")


def paper_speed_up():
    """paper_speed_up() -> Scenario: section 5.3, unwind speed 0.01 -> 0.10 m/s at t = 0.5 s, 3 s.

    Controller sections from scenarios/paper-speed-up.toml (see paper_tension_step).
    """
    return _paper("paper-speed-up")


def make_controller(scenario, name, **overrides):
    """make_controller(scenario, name, **overrides) -> Controller.

    Builds exactly what `r2r run -s FILE -c name` builds from the scenario's sections ([mppi],
    [cost], [lmpc], [lmpc_l1], [pi], [controller], [quality], [estimator]) with the C++ factory.
    name: one of controller_kinds() ("mppi", "lmpc", "lmpc-l1", "pi", "ff", and "nmpc" when built
    with Ipopt), with the suffixes of parse_controller_kind. overrides:
      * the CLI's flags (`r2r run --help`), with their rules: samples, horizon (control moves, for
        every controller), threads, iterations, lambda (or lambda_), nu, target_ess,
        r_follows_temperature, on_collapse, r_scale, cost ("quadratic" | "quadratic+l1"), seed (the
        controller part of `--seed`);
      * any other key of a controller section (`r2r keys`), bare when one section has it
        (make_controller(sc, "pi", kp=0.3)) or as sections={"pi": {"kp": [0.3] * 6}}; the value is
        set in a copy of the scenario's section and read with the file's rules.
    Unknown names or broken rules raise ConfigError naming the key and the rule.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError("make_controller: scenario must be an r2r.Scenario, got %r" % type(scenario).__name__)
    if not isinstance(name, str):
        raise TypeError("make_controller: name must be a str (one of %s)" % ", ".join(controller_kinds()))
    return _r2r._make_controller(scenario, name, dict(overrides))


def run_closed_loop(scenario, controller, seed=None, noise=None):
    """run_closed_loop(scenario, controller, seed=None, noise=None) -> Trajectory.

    Resets the controller and runs it on the scenario's plant (C++ or Python controller; the GIL is
    released while C++ runs). seed: plant noise seed (default: the scenario's); noise: True/False
    overrides the scenario's plant noise. `r2r run --seed S` is make_controller(..., seed=S) plus
    run_closed_loop(..., seed=S).
    """
    return _r2r._run_closed_loop(scenario, controller, seed, noise)


def run(scenario, name, seed=None, noise=None, **overrides):
    """run(scenario, name, seed=None, noise=None, **overrides) -> Trajectory: what `r2r run` does.

    `r2r run -s FILE -c name [--seed S] [--noise off] [--samples K ...]` in one call: the controller
    from make_controller (with seed=S keying its sampling, as the CLI's --seed does) on the plant
    with noise seed S.
    """
    if seed is not None:
        overrides["seed"] = seed
    ctrl = make_controller(scenario, name, **overrides)
    return run_closed_loop(scenario, ctrl, seed=seed, noise=noise)


def metrics(trajectory, scenario, **options):
    """metrics(trajectory, scenario, **options) -> RunMetrics: the paper's metrics (docs/metrics.md).

    options (MetricOptions): band [N] (0.5), event_time [s] (the scenario's), dt [s], deadline [s],
    step_tolerance [N], u_min / u_max [N m] (torque limits for torque_limit_steps; default none).
    Torque activity: torque_tv, du_max, torque_limit_steps (docs/metrics.md "Torque activity").
    """
    return _r2r._metrics(trajectory, scenario, MetricOptions(**options))
