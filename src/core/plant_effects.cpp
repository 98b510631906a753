// The plant with line effects (docs/model.md, "Line effects"): slack web, drive lag / rate limit /
// delay, load-cell noise and encoder quantisation, a rewind roll, backlash.
#include "plant_effects.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "r2r/plant.hpp"

namespace r2r::detail {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
double sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
}  // namespace

double backlash_shaft_torque(const BacklashSettings& bl, double d, double dd) {
  if (d > bl.gap) return std::max(0.0, bl.stiffness * (d - bl.gap) + bl.damping * dd);
  if (d < -bl.gap) return std::min(0.0, bl.stiffness * (d + bl.gap) + bl.damping * dd);
  return 0.0;
}

EffectsPlant::EffectsPlant(const LineModel& model, const LineEffects& fx, bool rk4, int substeps, bool noise,
                           std::uint64_t seed)
    : model_(model), fx_(fx), rk4_(rk4), m_(substeps), n_(model.n()), noise_(noise), seed_(seed) {
  fx_.validate(model.params());
  int nz = 2 * n_;
  if (fx_.rewind.enabled) ir_ = nz++;
  encoders_ = false;
  for (int i = 0; i < n_; ++i)
    if (per_roller_value(fx_.measurement.encoder_counts, i) > 0.0) encoders_ = true;
  if (encoders_) {
    ith_ = nz;
    nz += n_;
  }
  bl_slot_.assign(static_cast<std::size_t>(n_), -1);
  if (fx_.backlash.enabled()) {
    ibl_ = nz;
    for (std::size_t j = 0; j < fx_.backlash.rollers.size(); ++j)
      bl_slot_[static_cast<std::size_t>(fx_.backlash.rollers[j] - 1)] = static_cast<int>(j);
    nz += 2 * static_cast<int>(fx_.backlash.rollers.size());
  }
  z_.setZero(nz);
  k1_ = k2_ = k3_ = k4_ = tmp_ = z_;
  x_.setZero(2 * n_);
  y_.setZero(2 * n_);
  ua_.setZero(n_);
  ucmd_prev_.setZero(n_);
  urate_.setZero(n_);
  target_.setZero(n_);
  counts_.assign(static_cast<std::size_t>(n_), 0.0);
  if (fx_.backlash.motor_encoder) {
    ym_.setZero(static_cast<Eigen::Index>(fx_.backlash.rollers.size()));
    counts_m_.assign(fx_.backlash.rollers.size(), 0.0);
  }
}

void EffectsPlant::true_effects(EffectsState& out) const {
  const auto nb = static_cast<Eigen::Index>(fx_.backlash.rollers.size());
  if (out.tension.size() != n_) out.tension.resize(n_);
  if (out.applied.size() != n_) out.applied.resize(n_);
  if (out.motor_speed.size() != nb) out.motor_speed.resize(nb);
  if (out.twist.size() != nb) out.twist.resize(nb);
  out.tension = z_.head(n_);
  out.applied = ua_;
  out.rewind_radius = rewind_radius();
  for (Eigen::Index j = 0; j < nb; ++j) {
    out.motor_speed[j] = z_[ibl_ + 2 * j];
    out.twist[j] = z_[ibl_ + 2 * j + 1];
  }
}

double EffectsPlant::radius(const Eigen::VectorXd& z, int i) const {
  return (ir_ >= 0 && i == n_ - 1) ? z[ir_] : model_.params().R[static_cast<std::size_t>(i)];
}

double EffectsPlant::rewind_radius() const { return ir_ >= 0 ? z_[ir_] : 0.0; }

double EffectsPlant::rewind_inertia() const {
  if (ir_ < 0) return 0.0;
  const RewindSettings& w = fx_.rewind;
  const double r = z_[ir_];
  return w.core_inertia + 0.5 * std::numbers::pi * w.density * w.width *
                              (r * r * r * r - std::pow(w.core_radius, 4));
}

double EffectsPlant::tension(const Eigen::VectorXd& z, int i) const {
  if (i < 0 || i >= n_) return 0.0;
  return fx_.slack.enabled ? std::max(0.0, z[i]) : z[i];
}

void EffectsPlant::derivative(const Eigen::VectorXd& z, const Eigen::VectorXd& u, double v0,
                              Eigen::VectorXd& dz) const {
  const LineParams& p = model_.params();
  dz.setZero(z.size());
  for (int i = 0; i < n_; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const double v_prev = i > 0 ? z[n_ + i - 1] : v0;
    const double v = z[n_ + i];
    // (1) with the physical tensions in the transport terms; the virtual tension integrates the
    // strain of the unstretched length, so it goes negative while the span is slack.
    dz[i] = (model_.ea()[i] * (v - v_prev) + (tension(z, i - 1) * v_prev - tension(z, i) * v)) / p.L[s];
    const double r = radius(z, i);
    const double dT = tension(z, i + 1) - tension(z, i);
    const int slot = bl_slot_[s];
    if (i == n_ - 1 && ir_ >= 0) {
      // Rewind roll: J w' = R dT + u - f w - J' w (w = v / R); v' = R w' + w R'.
      const RewindSettings& w = fx_.rewind;
      const double rdot = w.thickness * v / (kTwoPi * r);
      const double jr = w.core_inertia + 0.5 * std::numbers::pi * w.density * w.width *
                                             (r * r * r * r - std::pow(w.core_radius, 4));
      const double jdot = kTwoPi * w.density * w.width * r * r * r * rdot;
      dz[n_ + i] = (r * r * dT - p.f[s] * v + r * u[i] - jdot * v) / jr + v * rdot / r;
      dz[ir_] = rdot;
    } else if (slot >= 0) {
      const BacklashSettings& bl = fx_.backlash;
      const double jm = bl.motor_fraction * p.J[s], jl = p.J[s] - jm;
      const double wm = z[ibl_ + 2 * slot], d = z[ibl_ + 2 * slot + 1];
      const double wl = v / r;
      const double ts = backlash_shaft_torque(bl, d, wm - wl);
      dz[n_ + i] = (r * r * dT - p.f[s] * v + r * ts) / jl;
      dz[ibl_ + 2 * slot] = (u[i] - ts) / jm;
      dz[ibl_ + 2 * slot + 1] = wm - wl;
    } else {
      dz[n_ + i] = (r * r * dT - p.f[s] * v + r * u[i]) / p.J[s];
    }
    if (ith_ >= 0) dz[ith_ + i] = v / r;
  }
}

void EffectsPlant::reset(const Eigen::VectorXd& x0) {
  z_.setZero();
  z_.head(2 * n_) = x0;
  if (ir_ >= 0) z_[ir_] = fx_.rewind.radius;
  // The torques holding x0 (f v / R + R (T_i - T_{i+1})): the drives' history before t = 0.
  for (int i = 0; i < n_; ++i) {
    const double r = radius(z_, i);
    ua_[i] = model_.params().f[static_cast<std::size_t>(i)] * z_[n_ + i] / r + r * (tension(z_, i) - tension(z_, i + 1));
  }
  ucmd_prev_ = ua_;
  urate_ = ua_;
  for (std::size_t j = 0; j < fx_.backlash.rollers.size(); ++j) {
    const int i = fx_.backlash.rollers[j] - 1;
    const double wl = z_[n_ + i] / radius(z_, i);
    z_[ibl_ + 2 * static_cast<int>(j)] = wl;
    // Steady twist: the shaft transmits the holding torque, k dz(d) = u.
    z_[ibl_ + 2 * static_cast<int>(j) + 1] = ua_[i] / fx_.backlash.stiffness + fx_.backlash.gap * sign(ua_[i]);
  }
  std::fill(counts_.begin(), counts_.end(), 0.0);
  std::fill(counts_m_.begin(), counts_m_.end(), 0.0);
  update_outputs(0, 0.0);
}

void EffectsPlant::set_extended(const Eigen::VectorXd& z, const Eigen::VectorXd& applied) {
  z_ = z;
  ua_ = applied;
  urate_ = applied;
  ucmd_prev_ = applied;
}

void EffectsPlant::update_outputs(long k, double dt) {
  for (int i = 0; i < n_; ++i) {
    x_[i] = tension(z_, i);
    x_[n_ + i] = z_[n_ + i];
  }
  y_ = x_;
  const MeasurementSettings& ms = fx_.measurement;
  for (int i = 0; i < n_; ++i) {
    const double sigma = per_roller_value(ms.tension_sigma, i);
    if (sigma > 0.0)
      y_[i] += sigma * philox_normal(seed_, 1u, static_cast<std::uint32_t>(k), 0u, static_cast<std::uint32_t>(i));
    const double cpr = per_roller_value(ms.encoder_counts, i);
    if (cpr > 0.0) {
      const double dth = kTwoPi / cpr;
      // The count as a whole number held in a double: exact below 2^53 (with counts <= 2^32 per
      // revolution, any angle below 2^21 revolutions), never an out-of-range conversion or an
      // overflowing difference; a non-finite angle (diverged plant) gives a non-finite speed.
      // Below 2^53 the difference equals the integer one bit for bit.
      const double c = std::floor(z_[ith_ + i] / dth);
      // Speed from the count difference over the period (the first sample, without history, is exact).
      if (dt > 0.0) y_[n_ + i] = (c - counts_[static_cast<std::size_t>(i)]) * dth * radius(z_, i) / dt;
      counts_[static_cast<std::size_t>(i)] = c;
    }
  }
  // The motor encoders (backlash rollers, motor_encoder): the motor angle theta_l + d counted with
  // the roller's encoder_counts (the speed from the count difference, as the roller's), else exact.
  for (std::size_t j = 0; j < counts_m_.size(); ++j) {
    const int i = fx_.backlash.rollers[j] - 1;
    const auto jj = static_cast<Eigen::Index>(j);
    const double cpr = per_roller_value(ms.encoder_counts, i);
    ym_[jj] = z_[ibl_ + 2 * static_cast<int>(j)];
    if (cpr > 0.0) {
      const double dth = kTwoPi / cpr;
      const double c = std::floor((z_[ith_ + i] + z_[ibl_ + 2 * static_cast<int>(j) + 1]) / dth);
      if (dt > 0.0) ym_[jj] = (c - counts_m_[j]) * dth / dt;
      counts_m_[j] = c;
    }
  }
}

void EffectsPlant::advance(const Eigen::VectorXd& u_cmd, double v0, double dt, long k) {
  const DriveSettings& d = fx_.drive;
  // Delay, then the slew-rate limit (per period), then the current-loop lag (per sub-step).
  for (int i = 0; i < n_; ++i) {
    double u = d.delay ? ucmd_prev_[i] : u_cmd[i];
    ucmd_prev_[i] = u_cmd[i];
    const double rl = per_roller_value(d.rate_limit, i);
    if (rl > 0.0) u = std::clamp(u, urate_[i] - rl * dt, urate_[i] + rl * dt);
    urate_[i] = u;
    target_[i] = u;
  }
  const double h = dt / m_;
  const double sh = std::sqrt(h);
  const int n = n_;
  for (int j = 0; j < m_; ++j) {
    for (int i = 0; i < n; ++i) {
      const double tau = per_roller_value(d.lag, i);
      // Exact step of tau u' = target - u over h (target held).
      ua_[i] = tau > 0.0 ? ua_[i] + (1.0 - std::exp(-h / tau)) * (target_[i] - ua_[i]) : target_[i];
    }
    if (!rk4_) {
      derivative(z_, ua_, v0, k1_);
      z_ += h * k1_;
    } else {
      derivative(z_, ua_, v0, k1_);
      tmp_ = z_ + 0.5 * h * k1_;
      derivative(tmp_, ua_, v0, k2_);
      tmp_ = z_ + 0.5 * h * k2_;
      derivative(tmp_, ua_, v0, k3_);
      tmp_ = z_ + h * k3_;
      derivative(tmp_, ua_, v0, k4_);
      z_ += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    }
    if (noise_)
      for (int i = 0; i < n; ++i)
        z_[n + i] += model_.b_c()[i] * sh *
                     philox_normal(seed_, 0u, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(j),
                                   static_cast<std::uint32_t>(i));
  }
  update_outputs(k + 1, dt);
}

}  // namespace r2r::detail
