#pragma once
// Up-front memory estimates of a run and of a study (docs/scenarios.md, "Limits"): what a
// configuration will need, so that a plan over a limit is refused with the figure before it runs
// instead of failing with std::bad_alloc in the middle.
#include <cstddef>
#include <vector>

namespace r2r {

/// Bytes one closed-loop run of N spans and `steps` control periods holds while it runs and is
/// written: per trajectory row the 5N + 4 doubles of the Trajectory, their CSV text (about 25 bytes
/// a cell) and the reference point of that step (3N doubles and their headers):
///   steps x ((5N + 4) x 33 + 24 N + 100) bytes.
/// The same figure the scenario reader bounds a single run with.
double run_memory_bytes(int n, double steps);

/// Bytes a Scenario's own data hold (line and plant parameters, the set-point schedules): what a
/// plan pays per scenario it keeps.
struct Scenario;
double scenario_memory_bytes(const Scenario& sc);

struct StudyMemoryInput {
  struct Run {
    int n = 0;           ///< spans
    double steps = 0;    ///< control periods
  };
  std::vector<Run> runs;     ///< one per distinct scenario (the largest one bounds a run)
  int workers = 1;           ///< runs alive at once (the study's effective worker count)
  std::size_t jobs = 0;      ///< total jobs; 0 = unknown (workers bound the runs alive at once)
  double plan_bytes = 0.0;   ///< scenarios, rows and jobs the plan keeps (scenario_memory_bytes, ...)
};

struct StudyMemoryEstimate {
  double per_run_bytes = 0.0;  ///< run_memory_bytes of the largest run
  int concurrent_runs = 0;     ///< min(workers, jobs)
  double total_bytes = 0.0;    ///< per_run_bytes x concurrent_runs + plan_bytes
};

/// A study's peak memory: the largest run's bytes x the runs alive at once + the plan. The study
/// holds at most `workers` trajectories (each written to its run file and dropped when its batch of
/// `workers` runs ends) and one scenario per scenario.
StudyMemoryEstimate estimate_study_memory(const StudyMemoryInput& in);

}  // namespace r2r
