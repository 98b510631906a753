#pragma once
// The safety supervisor between a controller and the drives (docs/fieldbus.md, "Safety
// supervisor"). It sits after the controller in every period and, whatever the controller
// computed, sends the drives a finite torque within the limits:
//
//  - a measurement that is not finite or not physical (a failed load cell) is not passed to the
//    controller's output: the last applied torque is held and the fault counted; after
//    `invalid_limit` consecutive ones it trips;
//  - tension trips per span: T_i > t_max_i (tear) trips at once; T_i < t_min_i for `slack_time`
//    (slack or a web break; "web break" when the speed error of the span's roller also exceeds
//    `break_speed_error`) trips;
//  - a deadline watchdog: `miss_limit` consecutive deadline misses trip;
//  - a non-finite controller torque is replaced by the held torque (counted);
//  - every torque is clamped to [u_min, u_max] and its change per period to du_max.
//
// A trip latches: from then on the fallback runs, either the PI controller (`on_trip = pi`,
// started from reset with the equilibrium feed-forward of the reference; the rate limiter ramps
// from the last applied torque, so the switch is bumpless within du_max) or the equilibrium
// torque of the current reference (`on_trip = hold`). Each action is an event (step, cause)
// and a bit of flags() for the CSV status.
//
// No I/O; allocates at construction only (events are kept up to a fixed count, then counted).
#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"

namespace r2r {

enum class TripAction {
  kPi,    ///< bumpless switch to the PI controller (default)
  kHold,  ///< hold the equilibrium torque of the current reference
};
const char* to_string(TripAction a);

struct SupervisorSettings {
  std::vector<double> u_min = {-50.0};  ///< [N m] torque limits (1 entry or N)
  std::vector<double> u_max = {50.0};
  double du_max = 0.0;                  ///< [N m per period] torque-rate limit; 0 = none
  std::vector<double> t_max;            ///< [N] tear trip per span (1 or N); empty = off
  std::vector<double> t_min;            ///< [N] slack threshold per span (1 or N); empty = off
  double slack_time = 0.05;             ///< [s] below t_min this long trips
  double break_speed_error = 0.05;      ///< [m/s] speed error that marks a slack trip a web break
  int miss_limit = 5;                   ///< consecutive deadline misses that trip; 0 = never
  int invalid_limit = 3;                ///< consecutive invalid measurements that trip; 0 = never
  TripAction on_trip = TripAction::kPi;
  /// Throws ConfigError naming the field (supervisor.<name>) and rule. n = rollers.
  void validate(int n) const;
};

/// Bits of Supervisor::flags() (this period's actions).
namespace supervisor_flag {
inline constexpr std::uint32_t kClamped = 1u << 0;        ///< torque clamped to [u_min, u_max]
inline constexpr std::uint32_t kRateLimited = 1u << 1;    ///< torque change limited to du_max
inline constexpr std::uint32_t kNonFinite = 1u << 2;      ///< controller torque non-finite, held
inline constexpr std::uint32_t kInvalidMeasurement = 1u << 3;  ///< measurement rejected, held
inline constexpr std::uint32_t kDeadlineMiss = 1u << 4;   ///< the controller missed its deadline
inline constexpr std::uint32_t kTripped = 1u << 5;        ///< the fallback is running (latched)
inline constexpr std::uint32_t kTripTear = 1u << 6;       ///< this period: a tension above t_max
inline constexpr std::uint32_t kTripSlack = 1u << 7;      ///< this period: slack / web break trip
inline constexpr std::uint32_t kTripMisses = 1u << 8;     ///< this period: repeated deadline misses
inline constexpr std::uint32_t kTripInvalid = 1u << 9;    ///< this period: repeated invalid measurements
}  // namespace supervisor_flag

/// "ok" or the set bits joined with '|' ("clamped|tripped"), for the CSV.
std::string supervisor_flags_text(std::uint32_t flags);

struct SupervisorEvent {
  long step = 0;
  double t = 0.0;
  std::uint32_t flag = 0;  ///< one bit of supervisor_flag
  int index = -1;          ///< span or roller (0-based) where it applies, else -1
  std::string cause;       ///< one line: what and why
};

class Supervisor {
 public:
  /// fallback: the PI controller for on_trip = pi (may be null for hold). Throws ConfigError.
  Supervisor(const LineModel& model, double dt, SupervisorSettings settings,
             std::unique_ptr<Controller> fallback = nullptr);
  ~Supervisor();
  Supervisor(Supervisor&&) noexcept;

  /// Starts a run; the held torque starts at u0 (e.g. the equilibrium torque at t = 0).
  void reset(const Eigen::VectorXd& u0);
  /// One period: `in` is what the controller saw (measurement and reference), u_ctrl what it
  /// returned (may be non-finite, ignored once tripped or when `missed` is true: `u_fallback`
  /// is then the controller's own fallback, e.g. the next control of its previous plan; null =
  /// hold the last torque). Returns the torque to send: finite and within the limits.
  const Eigen::VectorXd& filter(long step, const ControlInput& in, const Eigen::VectorXd& u_ctrl, bool missed,
                                const Eigen::VectorXd* u_fallback = nullptr);
  /// The safe command outside the loop (shutdown): the equilibrium torque of `ref`, limited.
  Eigen::VectorXd safe_torque(const ReferencePoint& ref) const;

  std::uint32_t flags() const { return flags_; }
  bool tripped() const { return tripped_; }
  const std::vector<SupervisorEvent>& events() const { return events_; }
  long events_dropped() const { return dropped_; }  ///< events past the kept count
  long count(std::uint32_t flag) const;             ///< periods with this bit since reset()
  const SupervisorSettings& settings() const { return s_; }
  static constexpr std::size_t kMaxEvents = 1000;

 private:
  void event(long step, double t, std::uint32_t flag, int index, std::string cause);
  void trip(long step, double t, std::uint32_t flag, int index, std::string cause);
  LineModel model_;
  double dt_;
  SupervisorSettings s_;
  std::unique_ptr<Controller> pi_;
  int n_;
  Eigen::VectorXd u_min_, u_max_, t_max_, t_min_, u_, cand_, slack_s_;
  int misses_ = 0, invalid_ = 0;
  bool tripped_ = false;
  std::uint32_t flags_ = 0;
  std::vector<SupervisorEvent> events_;
  long dropped_ = 0;
  std::vector<long> counts_;  // per bit
};

/// A controller with the supervisor after it (`r2r run --supervise`): step() runs the inner
/// controller, treats a step slower than budget_s (> 0) as a deadline miss (its output is then
/// replaced by the held torque, as the service does), filters, and records flags per step.
class SupervisedController final : public Controller {
 public:
  SupervisedController(std::unique_ptr<Controller> inner, Supervisor supervisor, double budget_s = 0.0);
  std::string name() const override { return inner_->name(); }
  int n() const override { return inner_->n(); }
  int horizon() const override { return inner_->horizon(); }
  /// The inner controller's, then supervisor_flags (this step's flags(), 0 before the first step).
  void step_diagnostics(StepDiagnostics& out) const override;
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  bool thread_safe() const override { return inner_->thread_safe(); }
  const Controller* instance() const override { return inner_->instance(); }
  TorqueBounds torque_limits() const override { return inner_->torque_limits(); }
  std::vector<double> rate_limits() const override { return inner_->rate_limits(); }
  void command_sent(const Eigen::VectorXd& u) override { inner_->command_sent(u); }
  const Supervisor& supervisor() const { return sup_; }
  /// flags() of every step since reset().
  const std::vector<std::uint32_t>& step_flags() const { return flags_; }

 private:
  std::unique_ptr<Controller> inner_;
  Supervisor sup_;
  double budget_s_;
  long k_ = 0;
  bool first_ = true;
  std::vector<std::uint32_t> flags_;
  ControlOutput out_;
};

}  // namespace r2r
