// Properties of the line effects (include/r2r/line_effects.hpp, src/core/model/plant_effects.cpp) and
// their limit cases on random lines, states and command sequences: a taut web with slack on is
// the ideal plant, a slack web never pushes; the rate limit holds in both directions and is the
// only change; the lag approaches its target exactly and never overshoots; the delay is the ideal
// plant fed the previous command; backlash holds the equilibrium for any dead band, decouples
// inside it and is a linear shaft outside it; exact measurements equal the state and encoder
// speeds are whole counts; a rewind roll of vanishing web thickness is the ideal roller.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <vector>

#include "model/plant_effects.hpp"
#include "property/property_util.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/plant.hpp"

namespace {

using r2r::LineEffects;
using r2r::LineModel;
using r2r::detail::EffectsPlant;
using namespace r2r::prop;  // the generators of property_util.hpp (coin, int_in, uniform, ...)

/// A period short enough for the explicit integrators on this line: h omega <= 0.2 for the
/// fastest tension-speed oscillation, omega^2 <= EA/L (R_i^2/J_i + R_{i-1}^2/J_{i-1}). With an
/// unstable step the two plants' round-off (a fused multiply-add here or there) grows without bound.
double stable_dt(const LineModel& m, int substeps, double dt) {
  const auto& p = m.params();
  double w2 = 0.0;
  for (int i = 0; i < m.n(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double g = p.R[k] * p.R[k] / p.J[k] + (i > 0 ? p.R[k - 1] * p.R[k - 1] / p.J[k - 1] : 0.0);
    w2 = std::max(w2, m.ea()[i] / p.L[k] * g + p.f[k] / p.J[k] * p.f[k] / p.J[k]);
  }
  return std::min(dt, 0.2 * substeps / std::sqrt(w2));
}

struct Line {
  LineModel model;
  r2r::Equilibrium eq;
  double v0;
};

/// A random line at a random equilibrium with tensions of at least 20 % of the largest set-point
/// scale (so that small torque steps keep it taut).
Line random_equilibrium(int n) {
  LineModel m(random_line(n));
  const double v0 = uniform(0.01, 2.0);
  Eigen::VectorXd T(n);
  for (int i = 0; i < n; ++i) T[i] = uniform(0.01, 0.05) * m.ea().minCoeff();
  r2r::Equilibrium e = m.equilibrium(T, v0);
  return {std::move(m), std::move(e), v0};
}

/// A per-roller setting: one value for all, or N values (some 0 = off where `zeros`).
std::vector<double> per_roller(int n, double lo, double hi, bool zeros) {
  std::vector<double> v;
  const int count = coin() ? 1 : n;
  for (int i = 0; i < count; ++i) v.push_back(zeros && int_in(0, 2) == 0 ? 0.0 : log_uniform(lo, hi));
  return v;
}

/// The ideal plant (no effect) with a random integrator, 1-3 sub-steps, noise on or off.
r2r::PlantOptions random_ideal_plant() {
  r2r::PlantOptions o;
  o.integrator = coin() ? r2r::Integrator::kEuler : r2r::Integrator::kRk4;
  o.substeps = int_in(1, 3);
  o.noise = coin();
  return o;
}

/// u with each torque moved by up to 5 % of 1 + |u_i| (the web stays taut).
Eigen::VectorXd near_torque(Eigen::VectorXd u) {
  for (int i = 0; i < u.size(); ++i) u[i] += uniform(-0.05, 0.05) * (1.0 + std::abs(u[i]));
  return u;
}

bool near(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double rel) {
  if (a.size() != b.size()) return false;
  for (int i = 0; i < a.size(); ++i)
    if (!(std::abs(a[i] - b[i]) <= rel * (1.0 + std::abs(a[i]) + std::abs(b[i])))) return false;
  return true;
}

// Slack on while every span stays taut: the plant is the ideal one (eqs. 1-2), any integrator,
// sub-steps and noise.
R2R_PROPERTY(PropertyEffects, SlackOnWhileTautIsTheIdealPlant, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  r2r::PlantOptions ideal = random_ideal_plant();
  ideal.seed = static_cast<std::uint64_t>(int_in(1, 1 << 20));
  r2r::PlantOptions slack = ideal;
  slack.effects.slack.enabled = true;
  r2r::Plant a(l.model.params(), ideal), b(l.model.params(), slack);
  a.reset(l.eq.x());
  b.reset(l.eq.x());
  const double dt = stable_dt(l.model, ideal.substeps, log_uniform(1e-4, 1e-2));
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd u = near_torque(l.eq.u);
    a.advance(u, l.v0, dt);
    b.advance(u, l.v0, dt);
    // The case is about a taut web: well clear of 0 at the period's end, so also within it.
    RC_PRE(a.state().head(n).minCoeff() > 0.2 * l.eq.T.minCoeff());
    RC_LOG() << std::setprecision(17) << "k " << k << "\nideal " << a.state().transpose() << "\nslack " << b.state().transpose() << "\n";
    RC_ASSERT(near(a.state(), b.state(), 1e-12));
    RC_ASSERT(b.measured() == b.state());
  }
}

// Slack on: the physical tension is max(0, virtual tension) whatever the torques, so a slack span
// never pushes; and the virtual tension keeps integrating the strain (it is not clipped).
R2R_PROPERTY(PropertyEffects, SlackWebNeverPushes, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  LineEffects fx;
  fx.slack.enabled = true;
  EffectsPlant p(l.model, fx, coin(), int_in(1, 3), coin(), 5);
  // A nearly slack start (virtual tensions around 0, some already slack) with speeds far from
  // the equilibrium's, so that spans go slack and taut again.
  Eigen::VectorXd x0 = l.eq.x();
  for (int i = 0; i < n; ++i) {
    x0[i] = uniform(-0.001, 0.002) * l.model.ea().minCoeff();
    x0[n + i] *= uniform(0.0, 2.0);
  }
  p.reset(x0);
  bool went_slack = false;
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd u(n);
    for (int i = 0; i < n; ++i) u[i] = l.eq.u[i] + uniform(-50.0, 50.0);  // hard torque steps
    p.advance(u, l.v0, 1e-4, k);
    RC_ASSERT(p.extended().allFinite());
    for (int i = 0; i < n; ++i) {
      RC_ASSERT(p.state()[i] >= 0.0);
      RC_ASSERT(p.state()[i] == std::max(0.0, p.extended()[i]));
      went_slack = went_slack || p.extended()[i] < 0.0;
    }
  }
  RC_TAG(went_slack ? "went slack" : "stayed taut");
}

// Rate limit, any delay: the applied torque a_k = clamp(c_k, a_{k-1} - r dt, a_{k-1} + r dt) with
// c_k the command acting in period k (the previous one with the delay); so |a_k - a_{k-1}| <= r dt
// both ways, and a command within reach is applied exactly.
R2R_PROPERTY(PropertyEffects, RateLimitHoldsInBothDirections, 250, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  LineEffects fx;
  fx.drive.rate_limit = per_roller(n, 0.1, 1e3, true);
  fx.drive.delay = coin();
  RC_PRE(fx.drive.enabled());
  EffectsPlant p(l.model, fx, false, int_in(1, 2), false, 1);
  p.reset(l.eq.x());
  const double dt = log_uniform(1e-3, 2e-2);
  Eigen::VectorXd a_prev = p.applied(), c_prev = p.applied();
  int up = 0, down = 0;
  for (int k = 0; k < 15; ++k) {
    Eigen::VectorXd cmd(n);
    for (int i = 0; i < n; ++i) cmd[i] = a_prev[i] + (coin() ? uniform(-3.0, 3.0) : uniform(-1e-3, 1e-3));
    p.advance(cmd, l.v0, dt, k);
    const Eigen::VectorXd& a = p.applied();
    for (int i = 0; i < n; ++i) {
      const double r = r2r::per_roller_value(fx.drive.rate_limit, i);
      const double c = fx.drive.delay ? c_prev[i] : cmd[i];
      const double want = r > 0.0 ? std::clamp(c, a_prev[i] - r * dt, a_prev[i] + r * dt) : c;
      RC_ASSERT(std::abs(a[i] - want) <= 4 * kEps * (1.0 + std::abs(want)));
      if (r > 0.0) RC_ASSERT(std::abs(a[i] - a_prev[i]) <= r * dt * (1.0 + 1e-12) + 4 * kEps * std::abs(a[i]));
      up += a[i] > a_prev[i];
      down += a[i] < a_prev[i];
    }
    a_prev = a;
    c_prev = cmd;
  }
  RC_TAG(up > 0 && down > 0 ? "both directions" : "one direction");
}

// Current-loop lag tau (no rate limit): over a period the applied torque moves from a_{k-1} to
// c + (a_{k-1} - c) exp(-dt / tau), never past the command.
R2R_PROPERTY(PropertyEffects, LagApproachesTheCommandWithoutOvershoot, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  LineEffects fx;
  fx.drive.lag = per_roller(n, 1e-4, 1.0, true);
  RC_PRE(fx.drive.enabled());
  EffectsPlant p(l.model, fx, coin(), int_in(1, 4), false, 1);
  p.reset(l.eq.x());
  const double dt = log_uniform(1e-3, 2e-2);
  Eigen::VectorXd a_prev = p.applied();
  for (int k = 0; k < 10; ++k) {
    Eigen::VectorXd cmd(n);
    for (int i = 0; i < n; ++i) cmd[i] = l.eq.u[i] + uniform(-5.0, 5.0);
    p.advance(cmd, l.v0, dt, k);
    for (int i = 0; i < n; ++i) {
      const double tau = r2r::per_roller_value(fx.drive.lag, i);
      const double a = p.applied()[i], c = cmd[i], a0 = a_prev[i];
      const double want = tau > 0.0 ? c + (a0 - c) * std::exp(-dt / tau) : c;
      const double tol = 1e-12 * (1.0 + std::abs(a0) + std::abs(c));
      RC_ASSERT(std::abs(a - want) <= tol);
      RC_ASSERT(a >= std::min(a0, c) - tol);
      RC_ASSERT(a <= std::max(a0, c) + tol);
    }
    a_prev = p.applied();
  }
}

// The one-period delay alone: the plant is the ideal plant fed the previous command (the holding
// torque of x0 first).
R2R_PROPERTY(PropertyEffects, DelayIsTheIdealPlantOnThePreviousCommand, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  r2r::PlantOptions ideal = random_ideal_plant();
  r2r::PlantOptions delayed = ideal;
  delayed.effects.drive.delay = true;
  r2r::Plant a(l.model.params(), ideal), b(l.model.params(), delayed);
  Eigen::VectorXd x0 = l.eq.x();
  for (int i = 0; i < n; ++i) x0[n + i] *= uniform(0.99, 1.01);
  a.reset(x0);
  b.reset(x0);
  Eigen::VectorXd prev = l.model.equilibrium_torque(x0.head(n), x0.tail(n));
  const double dt = stable_dt(l.model, ideal.substeps, log_uniform(1e-4, 1e-2));
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd u = near_torque(l.eq.u);
    a.advance(prev, l.v0, dt);
    b.advance(u, l.v0, dt);
    RC_LOG() << std::setprecision(17) << "k " << k << "\nideal " << a.state().transpose() << "\ndelayed " << b.state().transpose() << "\n";
    RC_ASSERT(near(a.state(), b.state(), 1e-12));
    prev = u;
  }
}

r2r::BacklashSettings random_backlash(int n) {
  r2r::BacklashSettings bl;
  for (int i = 1; i <= n; ++i)
    if (coin()) bl.rollers.push_back(i);
  if (bl.rollers.empty()) bl.rollers.push_back(int_in(1, n));
  bl.gap = coin() ? 0.0 : log_uniform(1e-4, 0.05);
  bl.stiffness = log_uniform(10.0, 1e5);
  bl.damping = coin() ? 0.0 : uniform(0.0, 20.0);
  bl.motor_fraction = uniform(0.05, 0.95);
  return bl;
}

/// A random line at a random equilibrium with random backlash (and no other effect), its plant
/// (explicit Euler, one sub-step, no noise) reset there.
struct BacklashLine {
  int n = int_in(1, 4);
  Line l = random_equilibrium(n);
  LineEffects fx = with_backlash(random_backlash(n));
  EffectsPlant p{l.model, fx, false, 1, false, 1};
  BacklashLine() { p.reset(l.eq.x()); }
  static LineEffects with_backlash(const r2r::BacklashSettings& bl) {
    LineEffects f;
    f.backlash = bl;
    return f;
  }
};

// Backlash at any dead band holds an equilibrium (reset() twists each shaft to transmit the holding
// torque): the extended state's drift vanishes to the round-off of its terms.
R2R_PROPERTY(PropertyEffects, BacklashHoldsTheEquilibriumForAnyDeadBand, 250, ()) {
  BacklashLine c;
  auto& [n, l, fx, p] = c;
  const r2r::BacklashSettings& bl = fx.backlash;
  Eigen::VectorXd dz;
  p.derivative(p.extended(), l.eq.u, l.v0, dz);
  RC_ASSERT(dz.size() == 2 * n + 2 * static_cast<int>(bl.rollers.size()));
  const auto& pr = l.model.params();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double vp = i > 0 ? l.eq.v[i - 1] : l.v0, Tp = i > 0 ? l.eq.T[i - 1] : 0.0;
    const double Tn = i + 1 < n ? l.eq.T[i + 1] : 0.0;
    const double scale_T = (l.model.ea()[i] * (std::abs(l.eq.v[i]) + vp) + Tp * vp + l.eq.T[i] * l.eq.v[i]) / pr.L[k];
    RC_ASSERT(std::abs(dz[i]) <= 64 * kEps * scale_T);
    const auto it = std::find(bl.rollers.begin(), bl.rollers.end(), i + 1);
    const double shaft = std::abs(l.eq.u[i]) + bl.stiffness * bl.gap;  // size of the shaft torque's terms
    const double j_roller = it == bl.rollers.end() ? pr.J[k] : (1.0 - bl.motor_fraction) * pr.J[k];
    const double scale_v = (pr.R[k] * pr.R[k] * (Tn + l.eq.T[i]) + pr.f[k] * std::abs(l.eq.v[i]) + pr.R[k] * shaft) / j_roller;
    RC_ASSERT(std::abs(dz[n + i]) <= 64 * kEps * scale_v);
    if (it != bl.rollers.end()) {
      const int slot = static_cast<int>(it - bl.rollers.begin());
      RC_ASSERT(std::abs(dz[2 * n + 2 * slot]) <= 64 * kEps * shaft / (bl.motor_fraction * pr.J[k]));  // motor
      RC_ASSERT(dz[2 * n + 2 * slot + 1] == 0.0);  // the twist holds: motor and roller turn together
    }
  }
}

// Backlash on a random state: inside the dead band (|d| <= gap) the roller is free (the ideal
// roller with no torque, on the roller's share of the inertia) and the motor accelerates at u / J_m;
// outside it the shaft is a spring-damper, tau = k (d - gap sign d) + c (w_m - w_l), that pushes but
// never pulls (tau never of the sign opposite to d; docs/model.md) -- with gap = 0 a compliant shaft.
R2R_PROPERTY(PropertyEffects, BacklashDecouplesInsideTheDeadBandAndIsALinearShaftOutside, 250, ()) {
  BacklashLine c;
  auto& [n, l, fx, p] = c;
  const r2r::BacklashSettings& bl = fx.backlash;
  Eigen::VectorXd z = p.extended();
  for (int i = 0; i < n; ++i) z[n + i] *= uniform(0.9, 1.1);
  std::vector<bool> inside(bl.rollers.size());
  for (std::size_t s = 0; s < bl.rollers.size(); ++s) {
    const int base = 2 * n + 2 * static_cast<int>(s);
    z[base] = uniform(-5.0, 5.0);  // motor speed
    inside[s] = bl.gap > 0.0 && coin();
    // Inside: |d| <= gap, its edge included (the shaft engages beyond it).
    const double edge = coin() ? 1.0 : uniform(-0.999, 0.999);
    z[base + 1] = inside[s] ? bl.gap * edge * (coin() ? 1.0 : -1.0) : (coin() ? 1.0 : -1.0) * (bl.gap + log_uniform(1e-6, 0.1));
  }
  Eigen::VectorXd u(n);
  for (int i = 0; i < n; ++i) u[i] = uniform(-20.0, 20.0);
  Eigen::VectorXd dz;
  p.derivative(z, u, l.v0, dz);
  const auto& pr = l.model.params();
  const Eigen::VectorXd ideal = l.model.drift(z.head(2 * n), u, l.v0);
  for (int i = 0; i < n; ++i) RC_ASSERT(std::abs(dz[i] - ideal[i]) <= 1e-12 * (1.0 + std::abs(ideal[i])));  // spans as ever
  for (std::size_t s = 0; s < bl.rollers.size(); ++s) {
    const int i = bl.rollers[s] - 1;
    const auto k = static_cast<std::size_t>(i);
    const int base = 2 * n + 2 * static_cast<int>(s);
    const double jm = bl.motor_fraction * pr.J[k], jl = pr.J[k] - jm;
    const double wm = z[base], d = z[base + 1], wl = z[n + i] / pr.R[k];
    // In contact the spring-damper torque, never of the sign opposite to the twist (no pull).
    const double shaft = bl.stiffness * (d - bl.gap * (d > 0 ? 1.0 : -1.0)) + bl.damping * (wm - wl);
    const double tau = inside[s] ? 0.0 : (d > 0 ? std::max(0.0, shaft) : std::min(0.0, shaft));
    // The ideal roller's acceleration with the shaft torque in place of the motor's.
    const double Tn = i + 1 < n ? z[i + 1] : 0.0;
    const double free = pr.R[k] * pr.R[k] * (Tn - z[i]) - pr.f[k] * z[n + i];
    const double want_v = (free + pr.R[k] * tau) / jl;
    const double sv = (std::abs(free) + pr.R[k] * std::abs(tau) + pr.R[k] * pr.R[k] * (std::abs(Tn) + std::abs(z[i]))) / jl;
    RC_ASSERT(std::abs(dz[n + i] - want_v) <= 1e-12 * (1.0 + sv));
    RC_ASSERT(std::abs(dz[base] - (u[i] - tau) / jm) <= 1e-12 * (1.0 + (std::abs(u[i]) + std::abs(tau)) / jm));
    RC_ASSERT(dz[base + 1] == wm - wl);
  }
  // Rollers without backlash: the ideal roller.
  for (int i = 0; i < n; ++i)
    if (std::find(bl.rollers.begin(), bl.rollers.end(), i + 1) == bl.rollers.end())
      RC_ASSERT(std::abs(dz[n + i] - ideal[n + i]) <= 1e-12 * (1.0 + std::abs(ideal[n + i])));
}

// Measurement: spans with sigma 0 and rollers with no encoder are measured exactly; an encoder's
// speed is a whole number of counts per period, R (2 pi / cpr) / dt each.
R2R_PROPERTY(PropertyEffects, ExactChannelsAreExactAndEncoderSpeedsAreWholeCounts, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  LineEffects fx;
  fx.measurement.tension_sigma = per_roller(n, 1e-3, 5.0, true);
  std::vector<double> counts;
  const int n_counts = coin() ? 1 : n;
  for (int i = 0; i < n_counts; ++i) counts.push_back(coin() ? 0.0 : static_cast<double>(int_in(16, 100000)));
  fx.measurement.encoder_counts = counts;
  RC_PRE(fx.any());
  EffectsPlant p(l.model, fx, false, 1, coin(), static_cast<std::uint64_t>(int_in(1, 1000)));
  p.reset(l.eq.x());
  const double dt = log_uniform(1e-3, 2e-2);
  const bool encoders = std::any_of(counts.begin(), counts.end(), [](double c) { return c > 0.0; });
  std::vector<double> counted(static_cast<std::size_t>(n), 0.0);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd z_before = p.extended();
    p.advance(l.eq.u, l.v0, dt, k);
    for (int i = 0; i < n; ++i) {
      if (r2r::per_roller_value(fx.measurement.tension_sigma, i) == 0.0) RC_ASSERT(p.measured()[i] == p.state()[i]);
      const double cpr = r2r::per_roller_value(fx.measurement.encoder_counts, i);
      if (cpr == 0.0) {
        RC_ASSERT(p.measured()[n + i] == p.state()[n + i]);
      } else {
        const double q = l.model.params().R[static_cast<std::size_t>(i)] * (2.0 * std::numbers::pi / cpr) / dt;
        const double c = p.measured()[n + i] / q;
        RC_ASSERT(std::abs(c - std::round(c)) <= 1e-9 * (1.0 + std::abs(c)));
        // And the counts are the true travel's: within one count of the period's average speed,
        // R (theta_k - theta_{k-1}) / dt (theta: the extended state's roller angles).
        RC_ASSERT(encoders);
        const double avg = l.model.params().R[static_cast<std::size_t>(i)] *
                           (p.extended()[2 * n + i] - z_before[2 * n + i]) / dt;
        RC_ASSERT(std::abs(p.measured()[n + i] - avg) <= q * (1.0 + 1e-9));
        // The counts since reset (angle 0) are the whole count widths the roller has turned through.
        counted[static_cast<std::size_t>(i)] += std::round(c);
        RC_ASSERT(counted[static_cast<std::size_t>(i)] == std::floor(p.extended()[2 * n + i] / (2.0 * std::numbers::pi / cpr)));
      }
    }
  }
}

// A rewind roll whose core is roller N (R_core = R_N, J_core = J_N) winding a web of vanishing
// thickness is the ideal roller N; with any thickness its radius never shrinks while it winds.
R2R_PROPERTY(PropertyEffects, RewindOfAVanishingWebIsTheIdealRollerAndKeepsItsMomentumBalance, 200, ()) {
  const int n = int_in(1, 4);
  const Line l = random_equilibrium(n);
  const auto& pr = l.model.params();
  LineEffects fx;
  fx.rewind.enabled = true;
  fx.rewind.core_radius = pr.R.back();
  fx.rewind.radius = pr.R.back();
  fx.rewind.core_inertia = pr.J.back();
  fx.rewind.thickness = 1e-300;
  EffectsPlant thin(l.model, fx, false, 1, false, 1);
  thin.reset(l.eq.x());
  Eigen::VectorXd x = l.eq.x();
  for (int i = 0; i < n; ++i) x[n + i] *= uniform(0.5, 1.5);
  Eigen::VectorXd z = thin.extended();
  z.head(2 * n) = x;
  Eigen::VectorXd u = l.eq.u, dz;
  for (int i = 0; i < n; ++i) u[i] += uniform(-5.0, 5.0);
  thin.derivative(z, u, l.v0, dz);
  const Eigen::VectorXd ideal = l.model.drift(x, u, l.v0);
  RC_ASSERT(near(dz.head(2 * n), ideal, 1e-12));
  RC_ASSERT(dz[2 * n] >= 0.0);

  // Any web: dR/dt = h v_N / (2 pi R), growing while the roll winds on (v_N > 0), shrinking while it
  // unwinds; and the roll's angular momentum balance d(J w)/dt = R (T_{N+1} - T_N) + u - f w
  // (w = v_N / R, J = J_core + pi/2 rho width (R^4 - R_core^4)).
  fx.rewind.thickness = log_uniform(1e-5, 1e-3);
  fx.rewind.radius = pr.R.back() * uniform(1.0, 5.0);
  fx.rewind.density = uniform(500.0, 2000.0);
  fx.rewind.width = uniform(0.05, 1.0);
  EffectsPlant thick(l.model, fx, false, 1, false, 3);
  thick.reset(l.eq.x());
  z = thick.extended();
  z.head(2 * n) = x;
  if (coin()) z[2 * n - 1] = -z[2 * n - 1];  // unwinding
  const double R = fx.rewind.radius * uniform(1.0, 2.0), vN = z[2 * n - 1];
  z[2 * n] = R;
  thick.derivative(z, u, l.v0, dz);
  const double rdot = dz[2 * n];
  RC_ASSERT((vN > 0.0) == (rdot > 0.0));
  RC_ASSERT(std::abs(rdot - fx.rewind.thickness * vN / (2.0 * std::numbers::pi * R)) <= 1e-15 * std::abs(rdot));
  const double k = 0.5 * std::numbers::pi * fx.rewind.density * fx.rewind.width;
  const double J = fx.rewind.core_inertia + k * (std::pow(R, 4) - std::pow(fx.rewind.core_radius, 4));
  const double Jdot = 4.0 * k * R * R * R * rdot;
  const double w = vN / R, wdot = (dz[2 * n - 1] - w * rdot) / R;
  const double TN = z[n - 1], f = pr.f.back(), torque = R * (0.0 - TN) + u[n - 1] - f * w;
  RC_ASSERT(std::abs(Jdot * w + J * wdot - torque) <= 1e-9 * (std::abs(R * TN) + std::abs(u[n - 1]) + f * std::abs(w) +
                                                             std::abs(Jdot * w) + 1e-12));
}

}  // namespace
