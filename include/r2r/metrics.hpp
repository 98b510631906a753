#pragma once
// The paper's performance metrics (section 5.2: convergence time into a +/-0.5 N band and maximum
// tension deviation in % of the reference), plus IAE, RMS deviation, control effort, time outside
// the band and compute time per step; averages over spans and aggregation over seeds.
// Definitions, with the exact rules (windows, the overshoot rule of the stepped span, sampling):
// docs/metrics.md.
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "r2r/band.hpp"
#include "r2r/controller.hpp"
#include "r2r/line.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

struct MetricOptions {
  /// The convergence band around T_ref (include/r2r/band.hpp); default: the scenario's band
  /// ([quality] band, band_unit), else +/-0.5 N (the paper's).
  std::optional<ToleranceBand> band;
  /// [s] start of the evaluation window ("after the event"); default: the scenario's event_time
  /// (0 when computed without a scenario).
  std::optional<double> event_time;
  /// [s] control period (IAE, time outside the band, never-settled time, default deadline);
  /// default: the scenario's dt, else the trajectory's mean sample spacing.
  std::optional<double> dt;
  /// [s] compute-time deadline per step; default: dt.
  std::optional<double> deadline;
  /// [N] a span whose tension reference at the end of the run differs from the one just before the
  /// event by more than this is "stepped": its maximum deviation is the overshoot rule.
  double step_tolerance = 1e-6;
  /// [N m] the torque limits the time at the limit is counted against (1 entry or N per side;
  /// both empty: none, the count is 0). The experiment runner and `r2r run` fill it from the
  /// controller's Controller::torque_limits() when it is left empty.
  TorqueBounds torque_limits;
  /// Throws ConfigError naming the field ("metrics.band", ...) and rule.
  void validate() const;
};

/// Metrics of one span i (tension T_i, roller i's torque u_i) over rows with t_k >= event time.
struct SpanMetrics {
  int span = 0;                     ///< 1-based span index
  double convergence_time = 0.0;    ///< [s] from the event until T stays in the band (0: never left)
  bool settled = true;              ///< false: still outside at the end; convergence_time = time to end
  double max_deviation_pct = 0.0;   ///< [%] paper's max deviation (overshoot rule if stepped)
  bool stepped = false;             ///< the set-point itself changed after the event
  double step = 0.0;                ///< [N] T_ref(end) - T_ref(just before the event)
  double max_abs_deviation = 0.0;   ///< [N] max |T - T_ref| after the event (no overshoot rule)
  double iae = 0.0;                 ///< [N s] sum |T - T_ref| dt
  double rms_deviation = 0.0;       ///< [N] sqrt(mean (T - T_ref)^2)
  double time_outside_band = 0.0;   ///< [s] (rows with |T - T_ref| > band) * dt
  int band_exits = 0;               ///< times T went from inside to outside the band
  double effort_rms = 0.0;          ///< [N m] RMS of u - u_eq(ref)
  double effort_max = 0.0;          ///< [N m] max |u - u_eq(ref)| (torque amplitude)
  double du_rms = 0.0;              ///< [N m] RMS of u(k) - u(k-1) (chatter)
  // Torque activity (docs/metrics.md "Torque activity"): the changes u(k) - u(k-1) applied at the
  // window's rows k >= k_e (k >= 1), the first one included (the reaction to the event).
  double torque_tv = 0.0;           ///< [N m] total variation: sum of |u(k) - u(k-1)|
  double du_max = 0.0;              ///< [N m] largest |u(k) - u(k-1)| (change within one period)
  int torque_limit_steps = 0;       ///< window rows with u at one of MetricOptions::torque_limits
};

/// Controller step() wall time over all rows of a run.
struct ComputeTimeStats {
  int steps = 0;              ///< rows with a recorded time
  double mean = 0.0;          ///< [s]
  double median = 0.0;        ///< [s]
  double p99 = 0.0;           ///< [s] 99th percentile (linear interpolation, see percentile())
  double max = 0.0;           ///< [s]
  double deadline = 0.0;      ///< [s]
  int deadline_misses = 0;    ///< rows with compute time > deadline
  double miss_fraction = 0.0; ///< deadline_misses / steps
  int non_ok_status = 0;      ///< rows whose ControlStatus is not kOk
};

struct RunMetrics {
  double event_time = 0.0;   ///< [s] window start actually used
  double band = 0.0;         ///< [N] the band's half-width when it is one width in N, else NaN (band_text)
  std::string band_text;     ///< the band in words ("+/-0.5 N", "+/-2 % of T_ref")
  double dt = 0.0;           ///< [s]
  int window_steps = 0;      ///< rows in the evaluation window
  std::vector<SpanMetrics> spans;
  // Averages over the spans (the paper's "average convergence time / maximum deviation").
  double mean_convergence_time = 0.0;   ///< [s]
  double mean_max_deviation_pct = 0.0;  ///< [%]
  double mean_iae = 0.0;                ///< [N s]
  double mean_rms_deviation = 0.0;      ///< [N]
  double mean_time_outside_band = 0.0;  ///< [s]
  double mean_effort_rms = 0.0;         ///< [N m]
  double effort_max = 0.0;  ///< [N m] max over rollers of |u - u_eq| (LMPC R calibration amplitude)
  double max_abs_deviation = 0.0;  ///< [N] max over spans of SpanMetrics::max_abs_deviation
  double mean_torque_tv = 0.0;     ///< [N m] mean over rollers of SpanMetrics::torque_tv
  double du_max = 0.0;             ///< [N m] max over rollers of SpanMetrics::du_max
  int torque_limit_steps = 0;      ///< roller-steps at a torque limit (sum over rollers)
  int unsettled_spans = 0;
  ComputeTimeStats compute;
  /// The run diverged: some row has a non-finite state or torque. Then every deviation, effort and
  /// convergence figure is NaN, every span is unsettled (never "0.00 s, 0 %"), and diverged_time
  /// is the time of the first such row.
  bool diverged = false;
  double diverged_time = 0.0;  ///< [s] NaN when !diverged
};

/// Metrics of a closed- or open-loop run. u_eq(ref) is model.equilibrium_torque(T_ref, v_ref) per
/// row. Throws ConfigError when the trajectory is malformed (sizes), the options are invalid or the
/// window is empty (event time after the last row).
RunMetrics compute_metrics(const Trajectory& tr, const LineModel& model, const MetricOptions& opt = {});
/// Same with the scenario's line, event_time and dt as defaults.
RunMetrics compute_metrics(const Trajectory& tr, const Scenario& sc, const MetricOptions& opt = {});

/// p-quantile (0 <= p <= 1) with linear interpolation between order statistics (numpy's default,
/// Hyndman-Fan type 7): h = (n - 1) p, q = x_(floor h) + (h - floor h)(x_(floor h + 1) - x_(floor h)).
/// Takes a copy (sorted inside). Throws ConfigError for an empty input or p outside [0, 1].
double percentile(std::vector<double> values, double p);

/// Summary of one quantity over runs (seeds).
struct Stat {
  int n = 0;
  double mean = 0.0;
  double std = 0.0;  ///< sample standard deviation (n - 1 denominator); 0 when n = 1
  double min = 0.0;
  double max = 0.0;
};
/// n = 0 gives all zeros; a NaN value (a diverged run) makes mean, std, min and max NaN.
Stat summarize(std::span<const double> values);

struct SpanMetricsStats {
  int span = 0;
  Stat convergence_time, max_deviation_pct, max_abs_deviation, iae, rms_deviation, time_outside_band,
      effort_rms, effort_max, du_rms, torque_tv, du_max, torque_limit_steps;
  int unsettled_runs = 0;  ///< runs in which this span never settled
  bool stepped = false;    ///< stepped in any run
};

struct RunMetricsStats {
  int runs = 0;
  std::vector<SpanMetricsStats> spans;
  Stat mean_convergence_time, mean_max_deviation_pct, mean_iae, mean_rms_deviation,
      mean_time_outside_band, mean_effort_rms, effort_max, max_abs_deviation, mean_torque_tv, du_max,
      torque_limit_steps;
  Stat compute_median, compute_p99, compute_max, deadline_misses;
  int unsettled_spans = 0;  ///< sum over runs
  int diverged_runs = 0;    ///< runs with RunMetrics::diverged (their NaN figures make the Stats NaN)
};

/// Aggregates runs of one scenario x controller over seeds. Throws ConfigError when empty or when
/// the runs have different span counts.
RunMetricsStats aggregate(std::span<const RunMetrics> runs);
RunMetricsStats aggregate(std::span<const RunMetrics* const> runs);

/// 100 (1 - value / baseline) [%]: the reduction of `value` versus `baseline` (e.g. MPPI-with-L1's
/// average convergence time versus LMPC's). NaN when baseline == 0.
double reduction_pct(double value, double baseline);

}  // namespace r2r
