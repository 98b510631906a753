// The line effects as a controller models them: which effects a rollout holds, and the hidden
// states reconstructed from measurements and commands (include/r2r/effects_model.hpp).
#include "r2r/effects_model.hpp"

#include <algorithm>
#include <cmath>

#include "model/plant_effects.hpp"
#include "r2r/error.hpp"

namespace r2r {

namespace {
double sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
bool any_lag(const DriveSettings& d) {
  return std::any_of(d.lag.begin(), d.lag.end(), [](double v) { return v > 0.0; });
}
}  // namespace

bool rollout_effects_any(const LineEffects& fx) {
  return fx.slack.enabled || any_lag(fx.drive) || fx.rewind.enabled || fx.backlash.enabled();
}

LineEffects rollout_effects(const LineEffects& fx) {
  LineEffects r;
  r.slack = fx.slack;
  if (any_lag(fx.drive)) r.drive.lag = fx.drive.lag;
  r.rewind = fx.rewind;
  r.backlash = fx.backlash;
  return r;
}

int effects_min_substeps(const LineEffects& fx, double dt) {
  if (!fx.backlash.enabled()) return 1;
  const BacklashSettings& b = fx.backlash;
  if (!(b.damping > 0.0))
    throw ConfigError("effects.backlash.damping = 0: a rollout of the backlash shaft needs damping > 0 "
                      "(explicit Euler is unstable on an undamped shaft at any step)");
  const double hmax = b.damping / (2.0 * b.stiffness);
  const double m = std::ceil(dt / hmax - 1e-9);
  if (!(m <= 1e6)) throw ConfigError("effects.backlash.stiffness: needs more than 1e6 rollout sub-steps per period (c / (2 k) too small)");
  return std::max(1, static_cast<int>(m));
}

EffectsObserver::EffectsObserver(const LineParams& line, const LineEffects& fx, double dt, bool oracle)
    : p_(line), fx_(fx), dt_(dt), n_(line.n()), oracle_(oracle) {
  fx_.validate(n_);
  reset();
}

void EffectsObserver::reset() {
  started_ = have_cmd_ = have_twist_ = false;
  s_.tension.setZero(n_);
  s_.applied.setZero(n_);
  s_.rewind_radius = 0.0;
  const auto nb = static_cast<Eigen::Index>(fx_.backlash.rollers.size());
  s_.motor_speed.setZero(nb);
  s_.twist.setZero(nb);
  o_ = s_;
  wm_prev_.setZero(nb);
  cmd_.setZero(n_);
  cmd_prev_.setZero(n_);
  urate_.setZero(n_);
  y_prev_.setZero(2 * n_);
  v0_prev_ = 0.0;
}

void EffectsObserver::commanded(const Eigen::VectorXd& u) {
  cmd_ = u;
  have_cmd_ = true;
}

bool EffectsObserver::usable(const ControlInput& in) const {
  if (!oracle_) return true;
  const EffectsState* t = in.plant_effects;
  return t != nullptr && t->tension.size() == n_ && t->applied.size() == n_ &&
         t->twist.size() == s_.twist.size() && t->motor_speed.size() == s_.motor_speed.size();
}

const EffectsState& EffectsObserver::update(const ControlInput& in) {
  const Eigen::VectorXd& y = *in.x;
  update(y, in.rewind_radius, in.reference[0].v0, in.motor_speed);
  if (!oracle_ || !usable(in)) return s_;
  const EffectsState& t = *in.plant_effects;
  for (int i = 0; i < n_; ++i) o_.tension[i] = fx_.slack.enabled && t.tension[i] <= 0.0 ? t.tension[i] : y[i];
  o_.applied = t.applied;
  o_.rewind_radius = fx_.rewind.enabled ? t.rewind_radius : 0.0;
  o_.motor_speed = t.motor_speed;
  o_.twist = t.twist;
  return o_;
}

const EffectsState& EffectsObserver::update(const Eigen::VectorXd& y, double rewind_radius, double v0,
                                            const Eigen::VectorXd* motor_speed) {
  const int n = n_;
  auto phys = [&](double t) { return fx_.slack.enabled ? std::max(0.0, t) : t; };
  // The measured radius (a line without the measurement: the roll's initial radius).
  s_.rewind_radius = fx_.rewind.enabled ? (rewind_radius > 0.0 ? rewind_radius : fx_.rewind.radius) : 0.0;
  auto radius = [&](int i) {
    return (fx_.rewind.enabled && i == n - 1) ? s_.rewind_radius : p_.R[static_cast<std::size_t>(i)];
  };
  if (!started_) {
    // The plant's history before t = 0 (EffectsPlant::reset): the torques holding the state,
    // f v / R + R (T_i - T_{i+1}), with the controller's line and the measured state.
    for (int i = 0; i < n; ++i) {
      const double tn = i + 1 < n ? phys(y[i + 1]) : 0.0;
      s_.applied[i] = p_.f[static_cast<std::size_t>(i)] * y[n + i] / radius(i) + radius(i) * (phys(y[i]) - tn);
    }
    urate_ = s_.applied;
    cmd_prev_ = s_.applied;
    s_.tension = y.head(n);
    started_ = true;
  } else {
    // The period that just ended: delay, rate limit (per period), lag (exact over the period).
    const DriveSettings& d = fx_.drive;
    const Eigen::VectorXd cmd = have_cmd_ ? cmd_ : cmd_prev_;
    for (int i = 0; i < n; ++i) {
      const double u = detail::drive_command(d, i, cmd[i], cmd_prev_[i], urate_[i], dt_);
      const double tau = per_roller_value(d.lag, i);
      s_.applied[i] = tau > 0.0 ? u + (s_.applied[i] - u) * std::exp(-dt_ / tau) : u;
    }
    // Tensions: the load cell's while it reads > 0; otherwise eq. (1) of the virtual tension with
    // the measured speeds (trapezoid over the period) and the upstream span's measured tension.
    for (int i = 0; i < n; ++i) {
      if (!fx_.slack.enabled || y[i] > 0.0) {
        s_.tension[i] = y[i];
        continue;
      }
      const auto k = static_cast<std::size_t>(i);
      const double v = 0.5 * (y[n + i] + y_prev_[n + i]);
      const double vp = i > 0 ? 0.5 * (y[n + i - 1] + y_prev_[n + i - 1]) : v0_prev_;  // held over the period
      const double tp = i > 0 ? 0.5 * (phys(y[i - 1]) + phys(y_prev_[i - 1])) : 0.0;
      const double ea = p_.E[k] * p_.A[k];
      const double tv = s_.tension[i] + dt_ * (ea * (v - vp) + tp * vp) / p_.L[k];
      s_.tension[i] = std::min(0.0, tv);  // the load cell reads zero: not taut
    }
  }
  // Backlash. With a motor encoder: the motor speed as measured, the twist integrated from the
  // loaded initial state. Without one: the shaft taken as loaded (in contact, turning with the roller).
  const bool menc = fx_.backlash.motor_encoder && motor_speed != nullptr &&
                    motor_speed->size() == static_cast<Eigen::Index>(fx_.backlash.rollers.size());
  for (std::size_t j = 0; j < fx_.backlash.rollers.size(); ++j) {
    const int i = fx_.backlash.rollers[j] - 1;
    const auto jj = static_cast<Eigen::Index>(j);
    if (!menc || !have_twist_) {
      s_.motor_speed[jj] = menc ? (*motor_speed)[jj] : y[n + i] / radius(i);
      s_.twist[jj] = s_.applied[i] / fx_.backlash.stiffness + fx_.backlash.gap * sign(s_.applied[i]);
    } else {
      const double wm = (*motor_speed)[jj], wl = y[n + i] / radius(i);
      // Encoder counts: the speeds are count differences over the period (their sum telescopes to
      // the count difference); exact speeds: the trapezoid of the two samples.
      const bool counted = per_roller_value(fx_.measurement.encoder_counts, i) > 0.0;
      const double rate = counted ? wm - wl : 0.5 * (wm + wm_prev_[jj] - wl - y_prev_[n + i] / radius(i));
      s_.motor_speed[jj] = wm;
      s_.twist[jj] += dt_ * rate;
    }
    if (menc) wm_prev_[jj] = (*motor_speed)[jj];
  }
  have_twist_ = menc;
  y_prev_ = y;
  v0_prev_ = v0;
  return s_;
}

}  // namespace r2r
