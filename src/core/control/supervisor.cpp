// The safety supervisor (include/r2r/supervisor.hpp, docs/fieldbus.md "Safety supervisor").
#include "r2r/supervisor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "util/clock.hpp"

namespace r2r {

const char* to_string(TripAction a) { return a == TripAction::kPi ? "pi" : "hold"; }

namespace {
Eigen::VectorXd per_roller(const std::vector<double>& v, int n, double none) {
  if (v.empty()) return Eigen::VectorXd::Constant(n, none);
  if (v.size() == 1) return Eigen::VectorXd::Constant(n, v[0]);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
void check_list(const char* field, const std::vector<double>& v, int n, bool allow_empty) {
  if (v.empty() && !allow_empty) throw ConfigError(std::string(field) + ": must have 1 or N = " + std::to_string(n) + " entries");
  if (!v.empty() && v.size() != 1 && v.size() != static_cast<std::size_t>(n))
    throw ConfigError(std::string(field) + ": has " + std::to_string(v.size()) + " entries, must have 1 or N = " +
                      std::to_string(n));
  for (double x : v) check::finite(field, x);
}
}  // namespace

void SupervisorSettings::validate(int n) const {
  check_list("supervisor.u_min", u_min, n, false);
  check_list("supervisor.u_max", u_max, n, false);
  const Eigen::VectorXd lo = per_roller(u_min, n, 0.0), hi = per_roller(u_max, n, 0.0);
  for (int i = 0; i < n; ++i)
    if (!(lo[i] < hi[i])) check::fail("supervisor.u_max", hi[i], "must be > supervisor.u_min = " + check::fmt(lo[i]));
  check::non_negative("supervisor.du_max", du_max);
  check_list("supervisor.t_max", t_max, n, true);
  check_list("supervisor.t_min", t_min, n, true);
  for (double x : t_max) check::positive("supervisor.t_max", x);
  for (double x : t_min) check::non_negative("supervisor.t_min", x);
  if (!t_max.empty() && !t_min.empty()) {
    const Eigen::VectorXd a = per_roller(t_min, n, 0.0), b = per_roller(t_max, n, 0.0);
    for (int i = 0; i < n; ++i)
      if (!(a[i] < b[i])) check::fail("supervisor.t_min", a[i], "must be < supervisor.t_max = " + check::fmt(b[i]));
  }
  check::non_negative("supervisor.slack_time", slack_time);
  check::positive("supervisor.break_speed_error", break_speed_error);
  if (miss_limit < 0) check::fail("supervisor.miss_limit", miss_limit, "must be >= 0");
  if (invalid_limit < 0) check::fail("supervisor.invalid_limit", invalid_limit, "must be >= 0");
}

std::string supervisor_flags_text(std::uint32_t flags) {
  static const char* const names[] = {"clamped",     "rate_limited", "nonfinite_torque", "invalid_measurement",
                                      "deadline_miss", "tripped",    "trip_tear",        "trip_slack",
                                      "trip_misses", "trip_invalid"};
  if (flags == 0) return "ok";
  std::string s;
  for (int b = 0; b < 10; ++b)
    if (flags & (1u << b)) {
      if (!s.empty()) s += '|';
      s += names[b];
    }
  return s;
}

Supervisor::Supervisor(const LineModel& model, double dt, SupervisorSettings settings,
                       std::unique_ptr<Controller> fallback)
    : model_(model), dt_(dt), s_(std::move(settings)), pi_(std::move(fallback)), n_(model.n()) {
  check::positive("simulation.dt", dt);
  s_.validate(n_);
  if (s_.on_trip == TripAction::kPi && !pi_)
    throw ConfigError("supervisor.on_trip: pi needs a PI controller (none given)");
  u_min_ = per_roller(s_.u_min, n_, 0.0);
  u_max_ = per_roller(s_.u_max, n_, 0.0);
  t_max_ = per_roller(s_.t_max, n_, INFINITY);
  t_min_ = per_roller(s_.t_min, n_, -INFINITY);
  u_ = Eigen::VectorXd::Zero(n_);
  cand_ = Eigen::VectorXd::Zero(n_);
  slack_s_ = Eigen::VectorXd::Zero(n_);
  events_.reserve(kMaxEvents);
  counts_.assign(32, 0);
}
Supervisor::~Supervisor() = default;
Supervisor::Supervisor(Supervisor&&) noexcept = default;

void Supervisor::reset(const Eigen::VectorXd& u0) {
  u_ = u0.size() == n_ ? Eigen::VectorXd(u0.cwiseMax(u_min_).cwiseMin(u_max_)) : Eigen::VectorXd(0.5 * (u_min_ + u_max_));
  for (int i = 0; i < n_; ++i)
    if (!std::isfinite(u_[i])) u_[i] = 0.5 * (u_min_[i] + u_max_[i]);
  slack_s_.setZero();
  misses_ = invalid_ = 0;
  tripped_ = false;
  flags_ = 0;
  events_.clear();
  dropped_ = 0;
  counts_.assign(32, 0);
  if (pi_) pi_->reset();
}

long Supervisor::count(std::uint32_t flag) const {
  for (int b = 0; b < 32; ++b)
    if (flag == (1u << b)) return counts_[static_cast<std::size_t>(b)];
  return 0;
}

void Supervisor::event(long step, double t, std::uint32_t flag, int index, std::string cause) {
  flags_ |= flag;
  if (events_.size() < kMaxEvents)
    events_.push_back({step, t, flag, index, std::move(cause)});
  else
    ++dropped_;
}

void Supervisor::trip(long step, double t, std::uint32_t flag, int index, std::string cause) {
  if (tripped_) return;
  tripped_ = true;
  event(step, t, flag, index, cause + "; switching to " + (s_.on_trip == TripAction::kPi ? "PI" : "the equilibrium torque"));
  if (pi_) pi_->reset();
}

Eigen::VectorXd Supervisor::safe_torque(const ReferencePoint& ref) const {
  if (ref.u_eq.size() != n_) return 0.5 * (u_min_ + u_max_);
  Eigen::VectorXd u = ref.u_eq.cwiseMax(u_min_).cwiseMin(u_max_);
  for (int i = 0; i < n_; ++i)
    if (!std::isfinite(u[i])) u[i] = 0.5 * (u_min_[i] + u_max_[i]);
  return u;
}

const Eigen::VectorXd& Supervisor::filter(long step, const ControlInput& in, const Eigen::VectorXd& u_ctrl,
                                          bool missed, const Eigen::VectorXd* u_fallback) {
  flags_ = 0;
  const double t = in.t;
  const Eigen::VectorXd& x = *in.x;
  const bool valid = x.size() == 2 * n_ && state_is_valid(model_, x);
  // 1. The measurement.
  if (!valid) {
    ++invalid_;
    event(step, t, supervisor_flag::kInvalidMeasurement, -1,
          "measurement not finite or not physical (load cell or encoder failure?): torque held");
    if (s_.invalid_limit > 0 && invalid_ >= s_.invalid_limit)
      trip(step, t, supervisor_flag::kTripInvalid, -1,
           std::to_string(invalid_) + " consecutive invalid measurements");
  } else {
    invalid_ = 0;
    for (int i = 0; i < n_; ++i) {
      const double T = x[i];
      if (T > t_max_[i])
        trip(step, t, supervisor_flag::kTripTear, i,
             "span " + std::to_string(i + 1) + " tension " + check::fmt(T) + " N above t_max = " + check::fmt(t_max_[i]) +
                 " N (tear risk)");
      if (T < t_min_[i]) {
        slack_s_[i] += dt_;
        if (slack_s_[i] >= s_.slack_time - 1e-9 * dt_) {
          const bool brk = !in.reference.empty() && in.reference[0].v.size() == n_ &&
                           std::abs(x[n_ + i] - in.reference[0].v[i]) > s_.break_speed_error;
          trip(step, t, supervisor_flag::kTripSlack, i,
               "span " + std::to_string(i + 1) + " tension " + check::fmt(T) + " N below t_min = " + check::fmt(t_min_[i]) +
                   " N for " + check::fmt(slack_s_[i]) + " s" + (brk ? " with the roller speed off its reference (web break)" : " (slack)"));
        }
      } else {
        slack_s_[i] = 0.0;
      }
    }
  }
  // 2. The deadline.
  if (missed) {
    ++misses_;
    event(step, t, supervisor_flag::kDeadlineMiss, -1, "controller missed its deadline: fallback torque sent");
    if (s_.miss_limit > 0 && misses_ >= s_.miss_limit)
      trip(step, t, supervisor_flag::kTripMisses, -1, std::to_string(misses_) + " consecutive deadline misses");
  } else {
    misses_ = 0;
  }
  // 3. The candidate torque.
  if (tripped_) {
    flags_ |= supervisor_flag::kTripped;
    if (s_.on_trip == TripAction::kPi && valid) {
      const ControlOutput& o = pi_->step(in);
      cand_ = o.u;
    } else if (!in.reference.empty() && in.reference[0].u_eq.size() == n_) {
      cand_ = in.reference[0].u_eq;
    } else {
      cand_ = u_;
    }
  } else if (!valid) {
    cand_ = u_;
  } else if (missed) {
    cand_ = (u_fallback && u_fallback->size() == n_) ? *u_fallback : u_;
  } else {
    cand_ = u_ctrl;
  }
  bool nonfinite = cand_.size() != n_;
  for (int i = 0; !nonfinite && i < n_; ++i) nonfinite = !std::isfinite(cand_[i]);
  if (nonfinite) {
    event(step, t, supervisor_flag::kNonFinite, -1, "torque not finite (or wrong size): last torque held");
    cand_ = u_;
  }
  // 4. Limits: rate, then magnitude (the magnitude wins).
  for (int i = 0; i < n_; ++i) {
    double u = cand_[i];
    if (s_.du_max > 0.0) {
      const double lo = u_[i] - s_.du_max, hi = u_[i] + s_.du_max;
      if (u < lo || u > hi) {
        u = std::clamp(u, lo, hi);
        flags_ |= supervisor_flag::kRateLimited;
      }
    }
    if (u < u_min_[i] || u > u_max_[i]) {
      u = std::clamp(u, u_min_[i], u_max_[i]);
      flags_ |= supervisor_flag::kClamped;
    }
    u_[i] = u;
  }
  for (int b = 0; b < 32; ++b)
    if (flags_ & (1u << b)) ++counts_[static_cast<std::size_t>(b)];
  return u_;
}

SupervisedController::SupervisedController(std::unique_ptr<Controller> inner, Supervisor supervisor, double budget_s)
    : ControllerWrapper(std::move(inner), "supervisor"), sup_(std::move(supervisor)), budget_s_(budget_s) {
  check::non_negative("supervisor.budget", budget_s);
  flags_.reserve(1 << 16);
}

void SupervisedController::step_diagnostics(StepDiagnostics& out) const {
  inner_->step_diagnostics(out);
  out.add("supervisor_flags", flags_.empty() ? 0.0 : static_cast<double>(flags_.back()));
}

void SupervisedController::reset() {
  inner_->reset();
  k_ = 0;
  first_ = true;
  flags_.clear();
}

const ControlOutput& SupervisedController::step(const ControlInput& in) {
  if (first_) {
    sup_.reset(in.reference.empty() ? Eigen::VectorXd() : in.reference[0].u_eq);
    first_ = false;
  }
  const auto t0 = util::Clock::now();
  const ControlOutput& o = inner_->step(in);
  const double took = util::seconds_since(t0);
  const bool missed = budget_s_ > 0.0 && took > budget_s_;
  out_.status = o.status;
  out_.iterations = o.iterations;
  out_.cost = o.cost;
  out_.u = sup_.filter(k_, in, o.u, missed);
  inner_->command_sent(out_.u);  // what the drive gets (EffectsObserver records it)
  out_.compute_time_s = took;
  flags_.push_back(sup_.flags());
  ++k_;
  return out_;
}

}  // namespace r2r
