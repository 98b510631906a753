// Settings derived from the line (include/r2r/tuning.hpp, docs/tuning.md).
#include "r2r/tuning.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "r2r/error.hpp"
#include "r2r/prediction.hpp"

namespace r2r {

namespace {
std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}
}  // namespace

void TuningOptions::validate() const {
  if (lambda) check::positive("tune.lambda", *lambda);
  check::at_least("tune.mppi_samples", static_cast<long>(mppi_samples), 1L);
  check::positive("tune.target_ess_fraction", target_ess_fraction);
  if (target_ess_fraction > 1.0) check::fail("tune.target_ess_fraction", target_ess_fraction, "must be <= 1");
  check::positive("tune.tension_weight", tension_weight);
  check::positive("tune.velocity_weight", velocity_weight);
  check::positive("tune.r_weight", r_weight);
  check::positive("tune.exploration_fraction", exploration_fraction);
  check::positive("tune.pi_bandwidth", pi_bandwidth);
  check::positive("tune.pi_damping", pi_damping);
  check::positive("tune.pi_integral_ratio", pi_integral_ratio);
}

TunedSettings tune_line(const Scenario& sc, const TuningOptions& opt) {
  opt.validate();
  sc.validate();
  const LineParams& p = sc.line;
  const int n = p.n();
  const LineModel model(p);
  TunedSettings t;

  // ---- Bryson scales from the set-points at t = 0.
  Eigen::VectorXd T0(n);
  for (int i = 0; i < n; ++i) T0(i) = sc.tension[static_cast<std::size_t>(i)].at(0.0);
  double v0 = sc.v0.at(0.0);
  std::string v_rule = "v0 at t = 0";
  if (!(v0 > 0.0)) {
    v0 = sc.v0.max_value();
    v_rule = "the largest v0 of the schedule (v0 = 0 at t = 0)";
  }
  t.tension_max = T0.mean();
  std::string t_rule = "the mean tension set-point at t = 0";
  if (!(t.tension_max > 0.0)) {
    double hi = 0.0;
    for (const auto& s : sc.tension) hi = std::max(hi, s.max_value());
    t.tension_max = hi > 0.0 ? hi : 1.0;
    t_rule = hi > 0.0 ? "the largest tension set-point (all 0 at t = 0)" : "1 N (every set-point is 0)";
  }
  if (v0 > 0.0) {
    t.velocity_max = v0;
  } else {
    // A line at rest: the speed difference that moves a span's tension by tension_max in one period.
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += t.tension_max * p.L[static_cast<std::size_t>(i)] / (model.ea()(i) * sc.dt);
    t.velocity_max = s / n;
    v_rule = "tension_max L / (E A dt), the span mean (v0 = 0 throughout)";
  }
  t.tension_weight = opt.tension_weight;
  t.velocity_weight = opt.velocity_weight;
  t.notes.push_back("cost.tension_max = " + g(t.tension_max) + " N: " + t_rule);
  t.notes.push_back("cost.velocity_max = " + g(t.velocity_max) + " m/s: " + v_rule);
  t.notes.push_back("cost.tension_weight = " + g(t.tension_weight) + ", velocity_weight = " + g(t.velocity_weight) +
                    ": the project's priority (FINDINGS.md), Q_T = " + g(t.tension_weight / (t.tension_max * t.tension_max)) +
                    " N^-2, Q_v = " + g(t.velocity_weight / (t.velocity_max * t.velocity_max)) + " (s/m)^2");

  // ---- LMPC R: Bryson with a torque scale of the line's own dynamics (not of b): the torque
  // deviation that, held for one period, swings span i's tension by tension_max (an impulse on
  // roller i excites the span's mode sqrt(k_s R^2 / J) with a tension peak omega_n du dt / R_i),
  // weighted like the tensions (r_weight = tension_weight x the option's r_weight).
  Eigen::VectorXd T0e(n);
  for (int i = 0; i < n; ++i) T0e(i) = T0(i);
  const Equilibrium eq0 = model.equilibrium(T0e, sc.v0.at(0.0));
  t.du_max.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double wn = std::sqrt((model.ea()(i) - eq0.T(i)) / p.L[k] * p.R[k] * p.R[k] / p.J[k]);
    t.du_max[k] = p.R[k] * t.tension_max / (wn * sc.dt);
  }
  t.r_weight = opt.r_weight * opt.tension_weight;
  t.exploration_std.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    t.exploration_std[static_cast<std::size_t>(i)] = opt.exploration_fraction * t.du_max[static_cast<std::size_t>(i)];
  t.notes.push_back("lmpc.du_max = R_i tension_max / (omega_n,i dt) = " + g(*std::min_element(t.du_max.begin(), t.du_max.end())) +
                    " .. " + g(*std::max_element(t.du_max.begin(), t.du_max.end())) +
                    " N m (held one period, it swings the span's tension by tension_max), r_weight = " + g(t.r_weight) +
                    " (" + g(opt.r_weight) + " x the tensions' weight): R_ii = r_weight / du_max_i^2, independent of b");
  t.notes.push_back("mppi.exploration_std = " + g(opt.exploration_fraction) + " du_max_i = " +
                    g(*std::min_element(t.exploration_std.begin(), t.exploration_std.end())) + " .. " +
                    g(*std::max_element(t.exploration_std.begin(), t.exploration_std.end())) +
                    " N m: held one period, one standard deviation swings the span's tension by " +
                    g(opt.exploration_fraction) + " tension_max (instead of b J / (R sqrt(dt)), eq. 9)");

  // ---- MPPI temperature.
  if (opt.lambda) {
    t.lambda = *opt.lambda;
    t.target_ess = 0.0;
    t.notes.push_back("mppi.lambda = " + g(*opt.lambda) + ": given by the file, kept (no target ESS)");
  } else {
    const double k = static_cast<double>(opt.mppi_samples);
    t.target_ess = std::min(k, std::max(kMinTargetEss, std::round(opt.target_ess_fraction * k)));
    t.notes.push_back("mppi.target_ess = " + g(t.target_ess) + ": max(" + g(kMinTargetEss) + ", " +
                      g(opt.target_ess_fraction) + " K) with K = " + std::to_string(opt.mppi_samples) +
                      " (the temperature is chosen per step; lambda is not given)");
  }

  // ---- PI by pole placement on each span's second-order model at the set-point equilibrium.
  const Equilibrium eq = model.equilibrium(T0, sc.v0.at(0.0));
  const double w = opt.pi_bandwidth / sc.dt;
  const double z = opt.pi_damping, a = opt.pi_integral_ratio;
  const double c2 = (a + 2.0 * z) * w, c1 = (1.0 + 2.0 * z * a) * w * w, c0 = a * w * w * w;
  t.kp.resize(static_cast<std::size_t>(n));
  t.ki.resize(static_cast<std::size_t>(n));
  t.kv.resize(static_cast<std::size_t>(n));
  t.natural_frequency.resize(static_cast<std::size_t>(n));
  t.pi_frequency.assign(static_cast<std::size_t>(n), w);
  int clamped = 0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double ks = (model.ea()(i) - eq.T(i)) / p.L[k];  // dT_i/dv_i [N s/m]
    const double aT = eq.v(i) / p.L[k];                   // -dT_i/dT_i [1/s]
    const double gT = p.R[k] * p.R[k] / p.J[k];           // -dv_i/dT_i
    const double gu = p.R[k] / p.J[k];                    // dv_i/du_i
    const double af = p.f[k] / p.J[k];                    // -dv_i/dv_i [1/s]
    double kv = (c2 - aT - af) / gu;
    if (kv < 0.0) {
      kv = 0.0;
      ++clamped;
    }
    double kp = ((c1 - aT * (af + gu * kv)) / ks - gT) / gu;
    if (kp < 0.0) {
      kp = 0.0;
      ++clamped;
    }
    t.kv[k] = kv;
    t.kp[k] = kp;
    t.ki[k] = c0 / (ks * gu);
    t.natural_frequency[k] = std::sqrt(ks * gT);
  }
  const auto [nmin, nmax] = std::minmax_element(t.natural_frequency.begin(), t.natural_frequency.end());
  t.notes.push_back("pi: pole placement per span (Astrom & Hagglund 1995, ch. 4): (s + " + g(a) + " w)(s^2 + 2 " + g(z) +
                    " w s + w^2), w = " + g(opt.pi_bandwidth) + " / dt = " + g(w) + " rad/s; the spans' own frequency " +
                    "sqrt((EA - T) R^2 / (L J)) is " + g(*nmin) + " .. " + g(*nmax) + " rad/s" +
                    (clamped ? "; " + std::to_string(clamped) + " gain(s) would be negative and are 0" : std::string()));
  return t;
}

NoiseEstimate estimate_noise_b(const LineModel& model, double dt, const Eigen::MatrixXd& T, const Eigen::MatrixXd& v,
                               const Eigen::MatrixXd& u, const std::vector<double>& v0,
                               const std::vector<int>& segment_start, int substeps) {
  check::positive("estimate_b.dt", dt);
  const int n = model.n();
  const Eigen::Index rows = T.rows();
  if (T.cols() != n || v.cols() != n || u.cols() != n || v.rows() != rows || u.rows() != rows ||
      static_cast<Eigen::Index>(v0.size()) != rows)
    throw ConfigError("estimate_b: the record must have " + std::to_string(n) + " columns each of T, v, u and one v0 per row");
  std::vector<char> starts(static_cast<std::size_t>(rows), 0);
  for (const int s : segment_start)
    if (s >= 0 && s < rows) starts[static_cast<std::size_t>(s)] = 1;
  NoiseEstimate est;
  Eigen::VectorXd x(2 * n), x_next(2 * n), uk(n);
  if (substeps <= 0) {
    x << T.row(0).transpose(), v.row(0).transpose();
    substeps = choose_prediction_substeps(model, x, v0[0], dt).substeps;
  }
  est.substeps = substeps;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(n), sum2 = Eigen::VectorXd::Zero(n);
  int m = 0;
  for (Eigen::Index k = 0; k + 1 < rows; ++k) {
    if (starts[static_cast<std::size_t>(k + 1)]) continue;
    x << T.row(k).transpose(), v.row(k).transpose();
    uk = u.row(k).transpose();
    predict_period(model, x, uk, v0[static_cast<std::size_t>(k)], dt, substeps, x_next);
    const Eigen::VectorXd r = v.row(k + 1).transpose() - x_next.tail(n);
    if (!r.allFinite()) continue;
    sum += r;
    sum2 += r.cwiseProduct(r);
    ++m;
  }
  if (m < 3) throw ConfigError("estimate_b: the record has " + std::to_string(m) + " usable periods, needs at least 3");
  est.residuals = m;
  for (int i = 0; i < n; ++i) {
    const double mean = sum(i) / m;
    const double var = std::max(0.0, (sum2(i) - m * mean * mean) / (m - 1));
    const double b = std::sqrt(var / dt);
    est.b.push_back(b);
    est.std_error.push_back(b / std::sqrt(2.0 * (m - 1)));
    est.mean_residual.push_back(mean);
  }
  return est;
}

}  // namespace r2r
