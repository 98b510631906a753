#pragma once
// What happened in a run, in words: the findings a run summary prints after the metrics (weight
// collapse, solver trouble, invalid measurements, deadline misses, torque saturation), each with
// its count and the remedy where one exists (docs/metrics.md "Diagnostics"). A divergence is
// RunMetrics::diverged (the summary's DIVERGED line).
//
// Per step, every controller reports its own diagnostics as plain data through the base class
// (Controller::step_diagnostics -> StepDiagnostics: named numbers), so callers need not downcast to
// MppiController / LmpcController to read the ESS or the QP's iterations.
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/metrics.hpp"
#include "r2r/simulation.hpp"

namespace r2r {

/// One named number of a controller's last step. `name` points to a string with static storage
/// (a literal): snake_case, with the unit as a suffix where it has one ("_s").
struct StepDiagnostic {
  const char* name = "";
  double value = 0.0;
};

/// The diagnostics of one step as a fixed-capacity list of (name, value), filled by
/// Controller::step_diagnostics without allocation. Flags are 0/1, counts and enum codes whole
/// numbers (the enum's value, e.g. "qp_status" = qp::QpStatus). Names a controller reports
/// (docs/metrics.md "Step diagnostics"):
///  * MPPI (and mppi-reference): iterations, ess, temperature, r_factor, min_cost, mean_cost,
///    low_ess_run, collapsed, collapsed_steps, remedy_active, time_sampling_s, time_rollout_s,
///    time_update_s, time_total_s (MppiDiagnostics);
///  * LMPC family: qp_status, qp_iterations, active_constraints, qp_solve_time_s, build_time_s,
///    relinearized, sparse, fallback (LmpcDiagnostics);
///  * NMPC: ipopt_status;  PI: integrator_max_abs [N m];
///  * +kf, +startup, supervised: the inner controller's, then +startup's tension_control and the
///    supervisor's supervisor_flags (the step's bit set).
class StepDiagnostics {
 public:
  static constexpr int kCapacity = 32;
  void clear() { size_ = dropped_ = 0; }
  /// Appends (name, value); past kCapacity the entry is dropped (dropped() counts them).
  void add(const char* name, double value) {
    if (size_ < kCapacity) items_[static_cast<std::size_t>(size_++)] = {name, value};
    else ++dropped_;
  }
  std::span<const StepDiagnostic> items() const { return {items_.data(), static_cast<std::size_t>(size_)}; }
  int size() const { return size_; }
  bool empty() const { return size_ == 0; }
  int dropped() const { return dropped_; }
  /// The value of the first entry called `name` (nullopt: none).
  std::optional<double> find(std::string_view name) const {
    for (const StepDiagnostic& d : items())
      if (name == d.name) return d.value;
    return std::nullopt;
  }

 private:
  std::array<StepDiagnostic, kCapacity> items_{};
  int size_ = 0, dropped_ = 0;
};

struct RunFinding {
  std::string what;    ///< "weight_collapse", "solver_failed", "max_iterations", "invalid_state",
                       ///< "deadline_misses", "torque_saturation"
  int count = 0;       ///< steps concerned
  std::string message; ///< one line: what happened, how often, and the remedy
};

/// The findings of a closed-loop run, in a fixed order (empty: nothing to report). `limits` are
/// the controller's (Controller::torque_limits()); a roller counts as saturated at a step when its
/// torque is within 1e-9 relative of a limit. `metrics` is compute_metrics() of the same run (its
/// deadline and dt).
std::vector<RunFinding> run_findings(const Trajectory& tr, const RunMetrics& metrics, const TorqueBounds& limits);

}  // namespace r2r
