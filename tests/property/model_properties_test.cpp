// Properties of the line model (include/r2r/line.hpp, docs/model.md) on random lines, set-points
// and states: eq. (15) equilibria are fixed points of the discrete step, the sign structure of
// eqs. (1)-(2), the rollers' power balance (friction only dissipates) and the analytic Jacobians
// against central differences.
#include <algorithm>
#include <cmath>

#include "property/property_util.hpp"
#include "r2r/controller.hpp"
#include "r2r/line.hpp"

namespace {

using r2r::LineModel;
using namespace r2r::prop;  // the generators of property_util.hpp (coin, int_in, uniform, ...)

/// A valid state: 0 <= T_i <= 0.3 min_j E_j A_j (no span holds more than the next could take up),
/// |v_i| <= 5 m/s.
Eigen::VectorXd random_state(const LineModel& m) {
  Eigen::VectorXd x(m.nx());
  for (int i = 0; i < m.n(); ++i) {
    x[i] = uniform(0.0, 0.3) * m.ea().minCoeff();
    x[m.n() + i] = uniform(-5.0, 5.0);
  }
  return x;
}

Eigen::VectorXd random_torque(int n) {
  Eigen::VectorXd u(n);
  for (int i = 0; i < n; ++i) u[i] = uniform(-50.0, 50.0);
  return u;
}

// Eq. (15) and its torques: the noiseless step leaves the equilibrium where it is, to the round-off
// of the terms that cancel in each component.
R2R_PROPERTY(PropertyModel, EquilibriumIsAFixedPointOfTheStep, 300, ()) {
  const int n = int_in(1, 8);
  const LineModel m(random_line(n));
  const Eigen::VectorXd T_ref = r2r::prop::random_setpoints(m);
  const double v0 = coin() ? uniform(0.0, 5.0) : log_uniform(1e-4, 1.0);
  const double dt = log_uniform(1e-4, 0.05);
  const r2r::Equilibrium e = m.equilibrium(T_ref, v0);
  RC_ASSERT(e.T == T_ref);
  RC_ASSERT(r2r::state_is_valid(m, e.x()));
  const Eigen::VectorXd x = e.x();
  const Eigen::VectorXd xn = m.step(x, e.u, v0, dt);
  const auto& p = m.params();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double vp = i > 0 ? e.v[i - 1] : v0, Tp = i > 0 ? e.T[i - 1] : 0.0, Tn = i + 1 < n ? e.T[i + 1] : 0.0;
    // Sizes of the terms that cancel (the speeds carry the round-off of i ratios).
    const double scale_T = (m.ea()[i] * (std::abs(e.v[i]) + std::abs(vp)) + std::abs(Tp * vp) + std::abs(e.T[i] * e.v[i])) / p.L[k];
    const double scale_v = (p.R[k] * p.R[k] * (std::abs(Tn) + std::abs(e.T[i])) + p.f[k] * std::abs(e.v[i]) +
                            p.R[k] * std::abs(e.u[i])) / p.J[k];
    const double tol = 16.0 * (n + 2) * kEps;
    RC_ASSERT(std::abs(xn[i] - x[i]) <= dt * tol * scale_T + 2 * kEps * std::abs(x[i]));
    RC_ASSERT(std::abs(xn[n + i] - x[n + i]) <= dt * tol * scale_v + 2 * kEps * std::abs(x[n + i]));
    // Eq. (15): with v0 > 0 a span tighter than the one before it runs its roller faster.
    if (v0 > 0.0) {
      RC_ASSERT(e.v[i] > 0.0);
      if (e.T[i] > Tp) RC_ASSERT(e.v[i] > vp);
      if (e.T[i] < Tp) RC_ASSERT(e.v[i] < vp);
      if (e.T[i] == Tp) RC_ASSERT(e.v[i] == vp);
    }
  }
}

// The sign structure of eqs. (1)-(2) at any valid state (|T| < E A): a faster downstream roller
// raises the span's tension rate by EA - T_i per L, a faster upstream roller (or unwind) lowers it;
// more torque accelerates the roller; a tighter span decelerates its downstream roller and
// accelerates its upstream one.
R2R_PROPERTY(PropertyModel, SpeedsTorquesAndTensionsMoveTheRatesTheRightWay, 300, ()) {
  const int n = int_in(1, 6);
  const LineModel m(random_line(n));
  const Eigen::VectorXd x = random_state(m), u = random_torque(n);
  const double v0 = uniform(0.0, 5.0);
  const int i = int_in(0, n - 1);
  const auto k = static_cast<std::size_t>(i);
  const double L = m.params().L[k], R = m.params().R[k], J = m.params().J[k];
  const Eigen::VectorXd d = m.drift(x, u, v0);
  const double dv = log_uniform(1e-3, 1.0);

  Eigen::VectorXd x2 = x;
  x2[n + i] += dv;  // roller i (downstream end of span i) faster
  const Eigen::VectorXd d_down = m.drift(x2, u, v0);
  const double gain = (d_down[i] - d[i]) / dv;
  RC_ASSERT(gain > 0.0);
  RC_ASSERT(std::abs(gain - (m.ea()[i] - x[i]) / L) <= 1e-6 * (m.ea()[i] / L));

  // Upstream: roller i-1, or the unwind for span 1.
  Eigen::VectorXd d_up;
  if (i > 0) {
    x2 = x;
    x2[n + i - 1] += dv;
    d_up = m.drift(x2, u, v0);
  } else {
    d_up = m.drift(x, u, v0 + dv);
  }
  RC_ASSERT(d_up[i] < d[i]);

  Eigen::VectorXd u2 = u;
  const double du = log_uniform(1e-3, 10.0);
  u2[i] += du;
  const Eigen::VectorXd d_u = m.drift(x, u2, v0);
  RC_ASSERT(d_u[n + i] > d[n + i]);
  RC_ASSERT(std::abs((d_u[n + i] - d[n + i]) - du * R / J) <= 1e-9 * (std::abs(d[n + i]) + du * R / J));
  for (int j = 0; j < m.nx(); ++j)
    if (j != n + i) RC_ASSERT(d_u[j] == d[j]);  // the torque acts on its roller only

  x2 = x;
  x2[i] += log_uniform(1e-3, 1.0) * m.ea()[i] * 0.01;  // span i tighter
  const Eigen::VectorXd d_T = m.drift(x2, u, v0);
  RC_ASSERT(d_T[n + i] < d[n + i]);                 // pulls back on roller i
  if (i > 0) RC_ASSERT(d_T[n + i - 1] > d[n + i - 1]);  // pulls roller i-1 forward
}

// Power balance of the rollers: with E_k = sum J_i v_i^2 / (2 R_i^2), dE_k/dt = the web's power
// sum v_i (T_{i+1} - T_i) plus the motors' sum u_i v_i / R_i minus the friction's sum f_i v_i^2 / R_i^2
// >= 0; more friction on a roller never speeds its magnitude up.
R2R_PROPERTY(PropertyModel, FrictionOnlyDissipates, 300, ()) {
  const int n = int_in(1, 6);
  const r2r::LineParams p = random_line(n);
  const LineModel m(p);
  const Eigen::VectorXd x = random_state(m), u = random_torque(n);
  const double v0 = uniform(0.0, 5.0);
  const Eigen::VectorXd d = m.drift(x, u, v0);
  double dek = 0.0, web = 0.0, motor = 0.0, friction = 0.0, scale = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double v = x[n + i], Tn = i + 1 < n ? x[i + 1] : 0.0;
    dek += p.J[k] * v * d[n + i] / (p.R[k] * p.R[k]);
    web += v * (Tn - x[i]);
    motor += u[i] * v / p.R[k];
    friction += p.f[k] * v * v / (p.R[k] * p.R[k]);
    scale += std::abs(v) * (std::abs(Tn) + std::abs(x[i]) + std::abs(u[i]) / p.R[k] + p.f[k] * std::abs(v) / (p.R[k] * p.R[k]));
  }
  RC_ASSERT(friction >= 0.0);
  RC_ASSERT(std::abs(dek - (web + motor - friction)) <= 1e-12 * (scale + 1e-300));

  // One roller with more friction: its v dv/dt drops by df v^2 / J.
  const int i = int_in(0, n - 1);
  r2r::LineParams p2 = p;
  const double df = log_uniform(1e-2, 10.0);
  p2.f[static_cast<std::size_t>(i)] += df;
  const Eigen::VectorXd d2 = LineModel(p2).drift(x, u, v0);
  const double v = x[n + i];
  RC_ASSERT(v * d2[n + i] <= v * d[n + i] + 4 * kEps * std::abs(v * d[n + i]));
  RC_ASSERT(std::abs(v * (d2[n + i] - d[n + i]) + df * v * v / p.J[static_cast<std::size_t>(i)]) <=
            1e-9 * (std::abs(v * d[n + i]) + df * v * v / p.J[static_cast<std::size_t>(i)]) + 1e-300);
}

// The analytic Jacobians of the discrete step against central differences. The step is quadratic
// in x and affine in u, so central differences are exact up to round-off.
R2R_PROPERTY(PropertyModel, JacobiansMatchCentralDifferences, 300, ()) {
  const int n = int_in(1, 6);
  const LineModel m(random_line(n));
  Eigen::VectorXd x(m.nx());
  for (int i = 0; i < n; ++i) {
    x[i] = uniform(0.0, 0.3) * std::min(m.ea()[i], 1e4);
    x[n + i] = uniform(-5.0, 5.0);
  }
  const Eigen::VectorXd u = random_torque(n);
  const double v0 = uniform(0.0, 5.0), dt = log_uniform(1e-4, 0.05);
  Eigen::MatrixXd A, B;
  m.jacobians(x, v0, dt, A, B);
  RC_ASSERT(A.rows() == m.nx() && A.cols() == m.nx() && B.rows() == m.nx() && B.cols() == n);
  const Eigen::VectorXd x1 = m.step(x, u, v0, dt);
  // Size of the largest intermediate of a step (the terms that cancel inside the drift).
  const auto& p = m.params();
  double rate = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rate = std::max(rate, m.ea()[i] / p.L[k] * (x.tail(n).cwiseAbs().maxCoeff() + v0 + 1.0) +
                              p.R[k] * p.R[k] / p.J[k] * x.head(n).cwiseAbs().maxCoeff());
  }
  const double size = x1.cwiseAbs().maxCoeff() + x.cwiseAbs().maxCoeff() + dt * rate + 1.0;
  // Column j of J against the central difference of step_at (the step as a function of w alone)
  // at h = h_rel (1 + |w_j|).
  const auto expect_columns = [&](const Eigen::VectorXd& w, double h_rel, const Eigen::MatrixXd& J, const auto& step_at) {
    for (int j = 0; j < w.size(); ++j) {
      const double h = h_rel * (1.0 + std::abs(w[j]));
      Eigen::VectorXd wp = w, wm = w;
      wp[j] += h;
      wm[j] -= h;
      const Eigen::VectorXd col = (step_at(wp) - step_at(wm)) / (2 * h);
      for (int r = 0; r < m.nx(); ++r)
        RC_ASSERT(std::abs(col[r] - J(r, j)) <= 64 * kEps * size / h + 1e-12 * std::abs(J(r, j)));
    }
  };
  expect_columns(x, 1e-3, A, [&](const Eigen::VectorXd& xs) { return m.step(xs, u, v0, dt); });
  expect_columns(u, 1e-2, B, [&](const Eigen::VectorXd& us) { return m.step(x, us, v0, dt); });
}

}  // namespace
