// Decentralised PI tension control (see include/r2r/pi.hpp, docs/baselines.md).
#include "r2r/pi.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include "r2r/diagnostics.hpp"
#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "util/clock.hpp"
#include "util/infinity.hpp"

namespace r2r {

namespace {
using util::kInf;


const PiSettings& validated(const PiSettings& s, int n, double dt) {
  check::positive("pi.dt", dt);
  s.validate(n);
  return s;
}
}  // namespace

const char* to_string(AntiWindup a) {
  switch (a) {
    case AntiWindup::kClamping: return "clamping";
    case AntiWindup::kBackCalculation: return "back_calculation";
  }
  return "unknown";
}

void PiSettings::validate(int n) const {
  check::per_roller_size("pi.kp", kp, n, false);
  check::per_roller_size("pi.ki", ki, n, false);
  for (std::size_t i = 0; i < kp.size(); ++i) check::non_negative("pi.kp[" + std::to_string(i + 1) + "]", kp[i]);
  for (std::size_t i = 0; i < ki.size(); ++i) check::non_negative("pi.ki[" + std::to_string(i + 1) + "]", ki[i]);
  check::per_roller_size("pi.kv", kv, n, false);
  for (std::size_t i = 0; i < kv.size(); ++i) check::non_negative("pi.kv[" + std::to_string(i + 1) + "]", kv[i]);
  check::torque_bounds("pi", u_min, u_max, n);
  check::non_negative("pi.tracking_time", tracking_time);
}

PiController::PiController(const LineModel& model, double dt, PiSettings settings)
    : model_(model), dt_(dt), settings_(validated(settings, model.n(), dt)), n_(model.n()) {
  const int n = n_;
  kp_ = expand_per_roller(settings_.kp, n, 0.0);
  ki_ = expand_per_roller(settings_.ki, n, 0.0);
  kv_ = expand_per_roller(settings_.kv, n, 0.0);
  u_min_ = settings_.u_min.empty() ? Eigen::VectorXd::Constant(n, -kInf) : expand_per_roller(settings_.u_min, n, 0.0);
  u_max_ = settings_.u_max.empty() ? Eigen::VectorXd::Constant(n, kInf) : expand_per_roller(settings_.u_max, n, 0.0);
  tt_.resize(n);
  for (int i = 0; i < n; ++i) {
    // T_t = T_i = kp / ki by default; with kp = 0 (pure I) fall back to one period.
    const double ti = ki_(i) > 0 ? kp_(i) / ki_(i) : 0.0;
    tt_(i) = settings_.tracking_time > 0 ? settings_.tracking_time : (ti > 0 ? ti : dt_);
  }
  integ_.setZero(n);
  u_last_.setZero(n);
  out_.u.setZero(n);
}

void PiController::adapt_to_rewind(const RewindSettings& rewind) {
  check::positive("pi.rewind.core_radius", rewind.core_radius);
  check::positive("pi.rewind.core_inertia", rewind.core_inertia);
  check::positive("pi.rewind.density", rewind.density);
  check::positive("pi.rewind.width", rewind.width);
  rewind_ = rewind;
  rewind_.enabled = true;
}

Eigen::Vector3d PiController::rewind_gains(double r) const {
  const int N = n_ - 1;
  if (!rewind_.enabled || !(r > 0.0) || !std::isfinite(r)) return {kp_(N), ki_(N), kv_(N)};
  const double R0 = model_.params().R[static_cast<std::size_t>(N)];
  const double J0 = model_.params().J[static_cast<std::size_t>(N)];
  const double rc = rewind_.core_radius;
  const double J = rewind_.core_inertia + 0.5 * std::numbers::pi * rewind_.density * rewind_.width *
                                              (r * r * r * r - rc * rc * rc * rc);
  // Roller N's torque reaches its speed through R/J (dv_N/dt = R u_N / J + ...): every loop gain of
  // the fixed PI (tension and speed) grows with r / J(r); scheduling on it keeps the bandwidths tuned
  // at the controller's line.
  const double s = (J / J0) * (R0 / r);
  return {kp_(N) * s, ki_(N) * s, kv_(N) * s};
}

void PiController::step_diagnostics(StepDiagnostics& out) const {
  out.clear();
  out.add("integrator_max_abs", integ_.size() > 0 ? integ_.cwiseAbs().maxCoeff() : 0.0);
}

void PiController::reset() {
  integ_.setZero();
  have_last_ = false;
  out_ = ControlOutput{};
  out_.u.setZero(n_);
}

const ControlOutput& PiController::step(const ControlInput& in) {
  const auto t0 = util::Clock::now();
  const int n = n_;
  out_.iterations = 0;
  out_.cost = 0.0;
  const bool ref_ok = !in.reference.empty() && in.reference[0].T.size() == n && in.reference[0].u_eq.size() == n &&
                      in.reference[0].v.size() == n && in.reference[0].T.allFinite() &&
                      in.reference[0].u_eq.allFinite() && in.reference[0].v.allFinite();
  if (in.x == nullptr || !ref_ok || !state_is_valid(model_, *in.x)) {
    // Safe control: hold the last torque, else the equilibrium torque, else zero; no integration.
    out_.status = ControlStatus::kInvalidState;
    if (have_last_) out_.u = u_last_;
    else if (ref_ok) out_.u = in.reference[0].u_eq.cwiseMax(u_min_).cwiseMin(u_max_);
    else out_.u.setZero();
  } else {
    const ReferencePoint& r = in.reference[0];
    const Eigen::VectorXd& x = *in.x;
    double cost = 0.0;
    // The rewind roll (roller N) at its measured radius, when adapted (adapt_to_rewind).
    const bool adapt = rewind_.enabled && in.rewind_radius > 0.0 && std::isfinite(in.rewind_radius);
    const Eigen::Vector3d gN = adapt ? rewind_gains(in.rewind_radius) : Eigen::Vector3d(kp_(n - 1), ki_(n - 1), kv_(n - 1));
    for (int i = 0; i < n; ++i) {
      const bool wound = adapt && i == n - 1;
      const double kp = wound ? gN(0) : kp_(i), ki = wound ? gN(1) : ki_(i), kv = wound ? gN(2) : kv_(i);
      const double e = r.T(i) - x(i);  // [N]
      double ff = settings_.feed_forward ? r.u_eq(i) : 0.0;
      if (wound && settings_.feed_forward) {  // u_eq = f v / R + R T_N at the measured radius
        const auto k = static_cast<std::size_t>(i);
        const double R0 = model_.params().R[k], rr = in.rewind_radius;
        ff += (rr - R0) * r.T(i) + model_.params().f[k] * r.v(i) * (1.0 / rr - 1.0 / R0);
      }
      const double ev = r.v(i) - x(n + i);  // [m/s]
      const double v = ff + kp * e + integ_(i) + kv * ev;  // unsaturated torque [N m]
      const double u = std::min(std::max(v, u_min_(i)), u_max_(i));
      if (settings_.anti_windup == AntiWindup::kBackCalculation) {
        integ_(i) += dt_ * (ki * e + (u - v) / tt_(i));
      } else {
        const bool pushing = (v > u_max_(i) && e > 0) || (v < u_min_(i) && e < 0);
        if (!pushing) integ_(i) += dt_ * ki * e;
      }
      out_.u(i) = u;
      cost += e * e;
    }
    out_.cost = cost;
    out_.status = ControlStatus::kOk;
    if (!out_.u.allFinite() || !integ_.allFinite()) {
      out_.status = ControlStatus::kSolverFailed;
      integ_.setZero();
      out_.u = r.u_eq.cwiseMax(u_min_).cwiseMin(u_max_);
    }
  }
  if (!out_.u.allFinite()) out_.u.setZero();
  u_last_ = out_.u;
  have_last_ = true;
  out_.compute_time_s = util::seconds_since(t0);
  return out_;
}

}  // namespace r2r
