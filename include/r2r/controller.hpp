#pragma once
// The interface every controller (MPPI, LMPC, PI, ...) implements, so that all run in the same
// closed loop. Lifecycle: construct (validates settings, allocates) -> reset() -> step()*.
// step() does not allocate and does not throw.
#include <Eigen/Dense>
#include <span>
#include <string>
#include <vector>

#include "r2r/reference.hpp"

namespace r2r {

enum class ControlStatus {
  kOk = 0,
  kInvalidState,    ///< measured state NaN/inf/out of range: safe control returned
  kSolverFailed,    ///< the optimiser failed: safe control returned
  kMaxIterations,   ///< the optimiser stopped at its iteration limit; its iterate is used
  kWeightCollapse,  ///< MPPI: the weights have collapsed (ESS near 1 for several steps); its update is used
};
const char* to_string(ControlStatus s);

struct EffectsState;     // include/r2r/effects_model.hpp
class StepDiagnostics;  // include/r2r/diagnostics.hpp

/// What a controller sees at one control instant.
struct ControlInput {
  double t = 0.0;                          ///< [s]
  const Eigen::VectorXd* x = nullptr;      ///< measured state [T; v], size 2N
  /// reference[k] is the reference at t + k dt, k = 0..size-1 (size >= horizon()). Whether the
  /// points preview future set-point changes or hold the current one is the closed loop's choice.
  std::span<const ReferencePoint> reference;
  /// [m] measured radius of the rewind roll (last roller), 0 when the line has none.
  double rewind_radius = 0.0;
  /// [rad/s] measured motor speeds of the backlash rollers (LineEffects::backlash.rollers order)
  /// where [effects.backlash] motor_encoder = true (quantised like the roller encoders), else null.
  const Eigen::VectorXd* motor_speed = nullptr;
  /// The plant's TRUE extended state (the hidden states of the line effects), filled by the
  /// simulation only (run_closed_loop); null elsewhere. Only a "+oracle" controller reads it (an
  /// upper bound that no real line has: include/r2r/effects_model.hpp); every other ignores it.
  const EffectsState* plant_effects = nullptr;
};

struct ControlOutput {
  ControlStatus status = ControlStatus::kOk;
  Eigen::VectorXd u;            ///< [N m] torque to apply from t to t + dt
  double compute_time_s = 0.0;  ///< wall time of step()
  int iterations = 0;           ///< solver iterations (QP) or MPPI iterations
  double cost = 0.0;            ///< objective value of the plan (controller-specific meaning)
};

/// Torque limits a controller holds its output to [N m]: 1 entry (every roller) or N; both empty
/// when it has none.
struct TorqueBounds {
  std::vector<double> lo, hi;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  /// Number of rollers (inputs, torques of step()'s output) the controller controls: the line's N
  /// (>= 1). A wrapper reports its inner controller's. (A Python controller that declares no `n`
  /// reports 0: callers then take N from the state.)
  virtual int n() const = 0;
  /// Number of reference points step() wants (>= 1).
  virtual int horizon() const = 0;
  /// Clears warm starts and internal state.
  virtual void reset() = 0;
  /// Computes the control. Never throws, never returns a non-finite torque.
  virtual const ControlOutput& step(const ControlInput& in) = 0;
  /// False when instances share process-wide state that is not thread-safe (NMPC: Ipopt's MUMPS),
  /// so that two of them must not run at the same time. The experiment runner runs the closed loops
  /// of such controllers one at a time, process-wide (docs/study.md "Thread safety, kinds and
  /// duplicates"). A wrapper reports its inner controller's.
  virtual bool thread_safe() const { return true; }
  /// The object whose state step() changes: this one, or for a wrapper, what its inner controller
  /// reports. The experiment runner refuses a job whose controller has the same instance as one
  /// that another job is still running (a factory that hands out one shared instance).
  virtual const Controller* instance() const { return this; }
  /// The torque limits step()'s output stays within (none by default): what a run summary counts
  /// saturation against. A wrapper reports its inner controller's.
  virtual TorqueBounds torque_limits() const { return {}; }
  /// [N m/s] the drive's rate limit the controller plans with (MppiSettings / LmpcSettings
  /// rate_limit under +drive / +effects; 1 or N entries; empty: none): a wrapper that changes the
  /// output (+kf) holds it too. A wrapper reports its inner controller's.
  virtual std::vector<double> rate_limits() const { return {}; }
  /// A wrapper that changes step()'s output (+kf: u - d_u, clamped) reports the torque actually
  /// sent for the period now starting, after step(); a controller that reconstructs the drive's
  /// state from its commands (EffectsObserver) records it instead of its own output. Default: none.
  virtual void command_sent(const Eigen::VectorXd& /*u*/) {}
  /// The last step()'s diagnostics as plain data (include/r2r/diagnostics.hpp): clears `out`, then
  /// adds (name, value) pairs, e.g. MPPI's "ess", the LMPC's "qp_iterations" (docs/metrics.md
  /// "Step diagnostics" lists them). Allocates nothing. A wrapper reports its inner controller's
  /// (and may add its own). Default: none. Before the first step() the values are those of reset().
  virtual void step_diagnostics(StepDiagnostics& out) const;
};

/// True when every entry is finite and tensions/speeds lie within generous physical bounds
/// (|T| < E A, |v| < 1e3 m/s). Controllers use it to reject bad measurements.
bool state_is_valid(const LineModel& model, const Eigen::VectorXd& x);

}  // namespace r2r
