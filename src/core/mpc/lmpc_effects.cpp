// LmpcController, dense path: "+effects" (issue 19 item 3; include/r2r/lmpc.hpp LmpcSettings::effects,
// docs/baselines.md "lmpc+effects"): the drive's current-loop lag as extra linear states and the
// model rebuilt from the measured rewind radius.
//
// Lag (per lagged roller i, state u_a,i = the torque the drive applies): over one period with the
// command u held, u_a+ = a u_a + (1 - a) u, a = exp(-dt/tau) (exact). The plant applies the lag
// first on each of its sub-steps and then steps the line with u_a (EffectsPlant::advance), so with
// one sub-step the period's torque is u_a+ itself; with m model sub-steps the mean of the sub-step
// torques, u + w (u_a - u), w = 1/m sum_{j=1..m} exp(-j h/tau), h = dt/m. In deviation coordinates
//   [dx+ ; du_a+] = [A2  B2_i w ; 0  a] [dx ; du_a] + [B2_i (1 - w) ; (1 - a)] du_i
// with A2, B2 the 2N model; the other rollers keep B2's column. tau -> 0 gives a = w = 0: the plain
// model exactly.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"

namespace r2r {

namespace {
// J(R) of the rewind roll as the plant has it (EffectsPlant::derivative).
double rewind_inertia(const RewindSettings& w, double r) {
  return w.core_inertia + 0.5 * std::numbers::pi * w.density * w.width * (r * r * r * r - std::pow(w.core_radius, 4));
}
}  // namespace

bool LmpcSettings::effects_model_any() const {
  return effects.rewind.enabled ||
         std::any_of(effects.drive.lag.begin(), effects.drive.lag.end(), [](double v) { return v > 0.0; });
}

void LmpcController::init_effects() {
  base_line_ = model_.params();
  if (!settings_.effects_model_any()) return;
  const LineEffects& fx = settings_.effects;
  const int m = settings_.model_substeps;
  const double h = dt_ / m;
  std::vector<double> a, w;
  for (int i = 0; i < n_; ++i) {
    const double tau = per_roller_value(fx.drive.lag, i);
    if (!(tau > 0.0)) continue;
    lag_roller_.push_back(i);
    a.push_back(std::exp(-dt_ / tau));
    double mean = 0.0;
    for (int j = 1; j <= m; ++j) mean += std::exp(-j * h / tau);
    w.push_back(mean / m);
  }
  lag_a_ = Eigen::Map<const Eigen::VectorXd>(a.data(), static_cast<Eigen::Index>(a.size()));
  lag_w_ = Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size()));
  lag_u0_.setZero(n_);
  observer_ = std::make_unique<EffectsObserver>(base_line_, fx, dt_, settings_.effects_oracle);
}

std::span<const ReferencePoint> LmpcController::effects_update(const ControlInput& in, bool& model_changed) {
  const EffectsState& e = observer_->update(in);
  lag_u0_ = e.applied;
  const RewindSettings& rw = settings_.effects.rewind;
  if (!rw.enabled) return in.reference;
  // The measured radius (the observer's: the initial one where none is measured), held within the
  // range LineEffects::validate checks J(R) over.
  const double r = std::clamp(std::isfinite(e.rewind_radius) ? e.rewind_radius : rw.radius, rw.core_radius, 10.0);
  const int last = n_ - 1;
  if (r != r_model_) {
    LineParams p = base_line_;
    p.R[static_cast<std::size_t>(last)] = r;
    p.J[static_cast<std::size_t>(last)] = rewind_inertia(rw, r);
    model_ = LineModel(std::move(p));
    r_model_ = r;
    model_changed = true;
  }
  // The reference's equilibrium torque of the roll: f v/R + R T_N with the measured R, plus the
  // growth terms (J' w and the R' v/R of v = R w): 0 = R^2 dT - f v + R u - J' v + J v R'/R.
  const double jr = rewind_inertia(rw, r), f = base_line_.f[static_cast<std::size_t>(last)];
  if (ref_fx_.size() != in.reference.size()) ref_fx_.resize(in.reference.size());
  for (std::size_t k = 0; k < in.reference.size(); ++k) {
    ReferencePoint& q = ref_fx_[k];
    q = in.reference[k];
    const double v = q.v(last);
    const double rdot = rw.thickness * v / (2.0 * std::numbers::pi * r);
    const double jdot = 2.0 * std::numbers::pi * rw.density * rw.width * r * r * r * rdot;
    q.u_eq(last) = r * q.T(last) + (f + jdot) * v / r - jr * v * rdot / (r * r);
  }
  return ref_fx_;
}

void LmpcController::command_sent(const Eigen::VectorXd& u) {
  if (observer_) observer_->commanded(u);
}

const EffectsState* LmpcController::effects_state() const { return observer_ ? &observer_->state() : nullptr; }

void LmpcController::augment_model(const ReferencePoint& ref0) {
  const int n = n_, n2 = 2 * n, nl = static_cast<int>(lag_roller_.size());
  if (nl == 0) {  // the 2N model as it is
    a_ = a2_;
    b_ = b2_;
    c_ = c2_;
    e_v0_ = e2_;
  } else {
    a_.setZero(nx_, nx_);
    a_.topLeftCorner(n2, n2) = a2_;
    b_.setZero(nx_, n);
    b_.topRows(n2) = b2_;
    for (int j = 0; j < nl; ++j) {
      const int i = lag_roller_[static_cast<std::size_t>(j)];
      a_.block(0, n2 + j, n2, 1) = lag_w_(j) * b2_.col(i);
      b_.col(i).head(n2) = (1.0 - lag_w_(j)) * b2_.col(i);
      a_(n2 + j, n2 + j) = lag_a_(j);
      b_(n2 + j, i) = 1.0 - lag_a_(j);
    }
    c_.setZero(nx_);
    c_.head(n2) = c2_;
    e_v0_.setZero(nx_);
    e_v0_.head(n2) = e2_;
  }
  // The rewind roll's growth terms at the linearisation point (the 2N model has none):
  // v' += v R'/R - J' v / J.
  const RewindSettings& rw = settings_.effects.rewind;
  if (rw.enabled && r_model_ > 0.0) {
    const int last = n - 1;
    const double r = r_model_, v = ref0.v(last);
    const double rdot = rw.thickness * v / (2.0 * std::numbers::pi * r);
    const double jdot = 2.0 * std::numbers::pi * rw.density * rw.width * r * r * r * rdot;
    c_(n + last) += dt_ * (v * rdot / r - jdot * v / rewind_inertia(rw, r));
  }
}

void LmpcController::set_lag_state(Eigen::Ref<Eigen::VectorXd> x) const {
  const int n2 = 2 * n_;
  for (std::size_t j = 0; j < lag_roller_.size(); ++j) {
    const int i = lag_roller_[j];
    x(n2 + static_cast<Eigen::Index>(j)) = lag_u0_(i) - u_lin_(i);
  }
}

}  // namespace r2r
