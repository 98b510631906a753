#pragma once
// Closed-loop experiment runner: jobs (scenario x controller x seed) run in parallel on a pool of
// std::threads, one job per worker at a time. Common random numbers: a job's plant noise seed is
// plant_noise_seed(job.seed), a function of the seed alone, so every controller of a seed meets the
// same disturbance realisation. Results are stored in job order and do not depend on the worker
// count (for controllers that are deterministic given their seed).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/metrics.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

/// Makes a fresh controller for one job. Accepts a callable taking the job's seed
/// (`[](std::uint64_t seed) { ... }`, e.g. to key a controller's own sampling noise) or no argument.
/// It is called from worker threads, possibly concurrently: it must be thread-safe (lambdas that
/// capture settings by value are).
class ControllerFactory {
 public:
  using Fn = std::function<std::unique_ptr<Controller>(std::uint64_t seed)>;
  ControllerFactory() = default;
  template <class F>
    requires(!std::is_same_v<std::remove_cvref_t<F>, ControllerFactory> &&
             std::is_invocable_r_v<std::unique_ptr<Controller>, const F&, std::uint64_t>)
  ControllerFactory(F f) : fn_(std::move(f)) {}  // NOLINT: implicit on purpose
  template <class F>
    requires(!std::is_same_v<std::remove_cvref_t<F>, ControllerFactory> &&
             !std::is_invocable_r_v<std::unique_ptr<Controller>, const F&, std::uint64_t> &&
             std::is_invocable_r_v<std::unique_ptr<Controller>, const F&>)
  ControllerFactory(F f)  // NOLINT: implicit on purpose
      : fn_([g = std::move(f)](std::uint64_t) -> std::unique_ptr<Controller> { return g(); }) {}
  std::unique_ptr<Controller> operator()(std::uint64_t seed) const { return fn_(seed); }
  explicit operator bool() const { return static_cast<bool>(fn_); }

 private:
  Fn fn_;
};

/// A named controller configuration.
struct ControllerSpec {
  std::string name;  ///< label in results, tables and file names (e.g. "mppi_l1")
  ControllerFactory make;
};

struct ExperimentJob {
  Scenario scenario;             ///< plant.seed is overwritten with plant_noise_seed(seed)
  std::string controller;        ///< label
  ControllerFactory make_controller;
  std::uint64_t seed = 1;
};

/// The plant noise seed of a job: the job seed itself (so `seed = k` here is the same noise as a
/// single run with plant.seed = k). Depends on nothing else: common random numbers.
inline std::uint64_t plant_noise_seed(std::uint64_t seed) { return seed; }

/// Full factorial, ordered scenario-major, then controller, then seed.
std::vector<ExperimentJob> make_jobs(const std::vector<Scenario>& scenarios,
                                     const std::vector<ControllerSpec>& controllers,
                                     const std::vector<std::uint64_t>& seeds);
/// Seeds 1..count.
std::vector<std::uint64_t> seed_range(int count, std::uint64_t first = 1);

struct ExperimentProgress {
  int done = 0;            ///< finished jobs (successful or not)
  int total = 0;
  double elapsed_s = 0.0;  ///< [s] wall time since the start
  int failed = 0;
};
/// Called on the thread that called run_experiment (never concurrently): once at the start
/// (done = 0) and after each finished job.
using ProgressCallback = std::function<void(const ExperimentProgress&)>;

struct ExperimentOptions {
  int workers = 0;  ///< worker threads; 0: std::thread::hardware_concurrency(). Capped at the job count.
  ProgressCallback progress;
  MetricOptions metrics;           ///< event_time/dt default to each job's scenario
  bool keep_trajectories = true;   ///< false: drop each Trajectory after its metrics (saves memory)
  /// true: after the first failure no new job starts, and run_experiment rethrows it (ConfigError
  /// stays ConfigError) with the job named. false: failures are recorded in JobResult::error.
  bool stop_on_error = true;
  void validate() const;
};

struct JobResult {
  std::string scenario;    ///< Scenario::name
  std::string controller;  ///< label
  std::uint64_t seed = 0;
  std::uint64_t plant_seed = 0;
  bool ok = false;
  std::string error;       ///< what() of the failure when !ok
  Trajectory trajectory;   ///< empty when keep_trajectories is false or the job failed
  RunMetrics metrics;
  bool diverged = false;     ///< ok, but the run diverged (metrics.diverged: NaN figures)
  double wall_time_s = 0.0;  ///< [s] controller construction + run + metrics
};

/// The runs of one scenario x controller over seeds, with their aggregate.
struct ExperimentGroup {
  std::string scenario, controller;
  std::vector<int> runs;  ///< indices into ExperimentResult::runs, in job order
  RunMetricsStats stats;  ///< over the successful runs (runs = 0 if none succeeded)
  int diverged = 0;       ///< successful runs that diverged (= stats.diverged_runs)
};

struct ExperimentResult {
  std::vector<JobResult> runs;  ///< in job order
  int workers = 0;
  double wall_time_s = 0.0;     ///< [s]
  int failed() const;
  int diverged() const;  ///< runs that finished but diverged (non-finite state or torque)
  /// Groups by (scenario, controller), in order of first appearance.
  std::vector<ExperimentGroup> groups() const;
  /// The run of (scenario, controller, seed), or nullptr.
  const JobResult* find(const std::string& scenario, const std::string& controller, std::uint64_t seed) const;
};

/// Runs every job (each: make the controller from the factory with the job's seed, run_closed_loop
/// on the scenario with plant.seed = plant_noise_seed(seed), compute_metrics). Throws ConfigError for
/// invalid options or a job without a factory, and (stop_on_error) rethrows the first failure in job
/// order.
ExperimentResult run_experiment(const std::vector<ExperimentJob>& jobs, const ExperimentOptions& opt = {});

}  // namespace r2r
