// Start-up from slack: take-up in speed control at a crawl, then tension control
// (include/r2r/startup.hpp, docs/baselines.md).
#include "r2r/startup.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "util/clock.hpp"

namespace r2r {

void StartupSettings::validate() const {
  check::positive("startup.crawl_speed", crawl_speed);
  check::in_range("startup.take_up_fraction", take_up_fraction, 1e-9, 1.0);
  check::positive("startup.kv", kv);
  if (hold_steps < 1) check::fail("startup.hold_steps", hold_steps, "must be >= 1");
}

StartupSequence::StartupSequence(std::unique_ptr<Controller> inner, const LineModel& model, StartupSettings settings)
    : ControllerWrapper(std::move(inner), "startup"), model_(model), s_(settings),
      switch_time_(std::numeric_limits<double>::quiet_NaN()) {
  s_.validate();
  out_.u = Eigen::VectorXd::Zero(model_.n());
  // The inner controller's torque limits, read once (step() does not allocate).
  const TorqueBounds lim = inner_->torque_limits();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int n = model_.n();
  lo_ = expand_per_roller(lim.lo, n, -kInf);
  hi_ = expand_per_roller(lim.hi, n, kInf);
  hold_.resize(n);
}

void StartupSequence::step_diagnostics(StepDiagnostics& out) const {
  inner_->step_diagnostics(out);
  out.add("tension_control", switched_ ? 1.0 : 0.0);
}

void StartupSequence::reset() {
  inner_->reset();
  switched_ = false;
  taut_steps_ = 0;
  switch_time_ = std::numeric_limits<double>::quiet_NaN();
  out_ = ControlOutput{};
  out_.u = Eigen::VectorXd::Zero(model_.n());
}

const ControlOutput& StartupSequence::step(const ControlInput& in) {
  if (switched_) return inner_->step(in);
  const auto t0 = util::Clock::now();
  const int n = model_.n();
  const bool ok = in.x != nullptr && !in.reference.empty() && in.reference[0].T.size() == n &&
                  in.reference[0].v.size() == n && in.reference[0].T.allFinite() && in.reference[0].v.allFinite() &&
                  state_is_valid(model_, *in.x);
  if (!ok) {  // no take-up on a bad measurement: hold the last torque (zero before the first)
    out_.status = ControlStatus::kInvalidState;
    out_.compute_time_s = util::seconds_since(t0);
    return out_;
  }
  const ReferencePoint& r = in.reference[0];
  const Eigen::VectorXd& x = *in.x;
  bool all_taut = true;
  for (int i = 0; i < n; ++i) all_taut = all_taut && x(i) >= s_.take_up_fraction * r.T(i);
  taut_steps_ = all_taut ? taut_steps_ + 1 : 0;
  if (taut_steps_ >= s_.hold_steps) {
    switched_ = true;
    switch_time_ = in.t;
    return inner_->step(in);
  }
  // The torque holding the measured tensions at the reference speeds (into hold_: no allocation).
  model_.equilibrium_torque(x.head(n), r.v, hold_);
  for (int i = 0; i < n; ++i) {
    const double hold = hold_[i];
    const double crawl = x(i) < s_.take_up_fraction * r.T(i) ? s_.crawl_speed : 0.0;
    const double u = hold + s_.kv * (r.v(i) + crawl - x(n + i));
    out_.u(i) = std::clamp(u, lo_[i], hi_[i]);
  }
  if (!out_.u.allFinite()) out_.u.setZero();
  out_.status = ControlStatus::kOk;
  out_.iterations = 0;
  out_.cost = 0.0;
  out_.compute_time_s = util::seconds_since(t0);
  return out_;
}

}  // namespace r2r
