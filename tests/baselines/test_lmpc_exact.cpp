// Exact LMPC forms of the limit and max criteria (LmpcSettings limit_weight / max_weight): the QP's
// solution against the nonsmooth objective it stands for, evaluated independently by simulating
// the linear model: the epigraph variable equals the predicted max |e|, each limit slack equals
// max(0, T - t_max, t_min - T), and no random perturbation of the torques lowers the objective.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

struct Case {
  r2r::LineModel model{r2r::LineParams::paper(6)};
  double dt = 0.01;
  r2r::ReferencePoint ref;
  Eigen::VectorXd x;
  Eigen::MatrixXd a, b;
  Eigen::VectorXd c, xe;
  Case() {
    Eigen::VectorXd t(6);
    t << 28, 36, 20, 40, 24, 32;
    const r2r::Equilibrium e = model.equilibrium(t, 0.01);
    ref.v0 = 0.01;
    ref.T = e.T;
    ref.v = e.v;
    ref.u_eq = e.u;
    xe.resize(12);
    xe << e.T, e.v;
    x = xe;
    x[8] += 0.05;  // roller 3 fast: the tension errors grow over the horizon
    x[10] -= 0.03;
    model.jacobians(xe, 0.01, dt, a, b);
    c.resize(12);
    model.drift(xe, e.u, 0.01, c);
    c *= dt;
  }
  // Predicted tension errors e_k (k = 1..H, 6 each) of the torque deviations du (6 H).
  std::vector<Eigen::VectorXd> predict(const Eigen::VectorXd& du, int h) const {
    std::vector<Eigen::VectorXd> xs;
    Eigen::VectorXd dx = x - xe;
    for (int k = 0; k < h; ++k) {
      dx = (a * dx + b * du.segment(6 * k, 6) + c).eval();
      xs.push_back(dx);
    }
    return xs;
  }
};

// The objective the QP stands for: the quadratic tracking and control cost, the L1 term (lmpc-l1),
// the exact limit penalty and the max epigraph, with the QP's small slack regularisation.
double objective(const Case& cs, const r2r::LmpcController& ctl, const Eigen::VectorXd& du) {
  const r2r::LmpcSettings& s = ctl.settings();
  const int h = s.horizon;
  const Eigen::VectorXd& q = ctl.q_diag();
  const Eigen::VectorXd& r = ctl.r_diag();
  const double eps = s.l1_regularization * q.head(6).minCoeff();
  constexpr double kReg = r2r::LmpcController::kExactSlackRegularization;
  const double ql1 = s.q_l1 > 0 ? s.q_l1 : 100.0 * q[0];
  const auto xs = cs.predict(du, h);
  double f = 0.0, mx = 0.0;
  for (int k = 1; k <= h; ++k) {
    const double wk = k == h ? s.terminal_weight : 1.0;
    const Eigen::VectorXd& dx = xs[static_cast<std::size_t>(k - 1)];  // x_ref = x_e: error = dx
    f += wk * dx.cwiseProduct(q).dot(dx);
    for (int i = 0; i < 6; ++i) {
      const double e = dx[i], t = cs.xe[i] + dx[i];
      if (s.variant == r2r::LmpcVariant::kL1) f += ql1 * wk * std::abs(e) + 0.5 * eps * e * e;
      if (s.limit_weight > 0) {
        const double p = std::max({0.0, t - s.t_max, s.t_min - t});
        f += s.limit_weight * (wk * p + 0.5 * kReg * p * p);
      }
      mx = std::max(mx, std::abs(e));
    }
    f += 0.5 * du.segment(6 * (k - 1), 6).cwiseProduct(r).dot(du.segment(6 * (k - 1), 6));
  }
  if (s.max_weight > 0) f += s.max_weight * (mx + 0.5 * kReg * mx * mx);
  return f;
}

// No perturbation at scales 1e-4..1e-1 N m lowers the objective (convex: local = global), to
// 1e-10 of it (round-off of the objective's large constant part).
void expect_optimal(const Case& cs, const r2r::LmpcController& ctl, const Eigen::VectorXd& du) {
  const double f0 = objective(cs, ctl, du);
  std::uint64_t st = 0x9E3779B97F4A7C15ull;
  auto uni = [&] {
    st ^= st << 13;
    st ^= st >> 7;
    st ^= st << 17;
    return static_cast<double>(st >> 11) / 9007199254740992.0 * 2.0 - 1.0;
  };
  int tries = 0;
  for (double scale : {1e-4, 1e-3, 1e-2, 1e-1})
    for (int t = 0; t < 100; ++t, ++tries) {
      Eigen::VectorXd d(du.size());
      for (int j = 0; j < d.size(); ++j) d[j] = scale * uni();
      const double f1 = objective(cs, ctl, du + d);
      ASSERT_GE(f1, f0 - 1e-10 * std::abs(f0)) << "scale " << scale << " f0 - f1 = " << f0 - f1;
    }
  EXPECT_EQ(tries, 400);
}

TEST(LmpcExact, MaxEpigraphEqualsThePredictedMaxAndIsOptimal) {
  Case cs;
  r2r::LmpcSettings s;
  s.horizon = 3;
  s.max_weight = 5e4;
  s.u_min.clear();
  s.u_max.clear();
  r2r::LmpcController ctl(cs.model, cs.dt, s);
  std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(ctl.horizon()), cs.ref);
  const r2r::ControlOutput& o = ctl.step({0.0, &cs.x, refs});
  ASSERT_EQ(o.status, r2r::ControlStatus::kOk);
  const Eigen::VectorXd z = ctl.solver().x();
  ASSERT_EQ(z.size(), 6 * 3 + 1);
  const Eigen::VectorXd du = z.head(18);
  double mx = 0.0;
  for (const auto& dx : cs.predict(du, 3)) mx = std::max(mx, dx.head(6).cwiseAbs().maxCoeff());
  EXPECT_NEAR(z[18], mx, 1e-7 * (1 + mx));
  EXPECT_NEAR(o.cost, objective(cs, ctl, du), 1e-6 * std::abs(o.cost));
  expect_optimal(cs, ctl, du);
  // The epigraph changes the plan (the term acts): the max is lower than without it.
  r2r::LmpcSettings plain = s;
  plain.max_weight = 0;
  r2r::LmpcController cp(cs.model, cs.dt, plain);
  (void)cp.step({0.0, &cs.x, refs});
  double mx0 = 0.0;
  for (const auto& dx : cs.predict(cp.solver().x().head(18), 3)) mx0 = std::max(mx0, dx.head(6).cwiseAbs().maxCoeff());
  EXPECT_LE(objective(cs, ctl, z.head(18)), objective(cs, ctl, cp.solver().x().head(18)));
  EXPECT_LT(mx, mx0 - 1e-3);
}

TEST(LmpcExact, LimitSlacksAreTheExactPenaltyAndOptimal) {
  Case cs;
  r2r::LmpcSettings s;
  s.variant = r2r::LmpcVariant::kL1;
  s.horizon = 3;
  s.limit_weight = 1e5;
  s.u_min.clear();  // the perturbations must stay feasible
  s.u_max.clear();
  s.t_min = 21.0;  // span 3 (set-point 20 N) sits below t_min ...
  s.t_max = 38.0;  // ... and span 4 (40 N) above t_max: slacks are active
  r2r::LmpcController ctl(cs.model, cs.dt, s);
  std::vector<r2r::ReferencePoint> refs(static_cast<std::size_t>(ctl.horizon()), cs.ref);
  const r2r::ControlOutput& o = ctl.step({0.0, &cs.x, refs});
  ASSERT_EQ(o.status, r2r::ControlStatus::kOk);
  ASSERT_TRUE(o.u.allFinite());
  const Eigen::VectorXd z = ctl.solver().x();
  ASSERT_EQ(z.size(), 3 * 18);
  const Eigen::VectorXd du = z.head(18);
  const auto xs = cs.predict(du, 3);
  double active = 0.0;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 6; ++i) {
      const double t = cs.xe[i] + xs[static_cast<std::size_t>(k)][i];
      const double p = std::max({0.0, t - s.t_max, s.t_min - t});
      EXPECT_NEAR(z[36 + 6 * k + i], p, 1e-6 * (1 + p)) << "k " << k << " span " << i;
      active += p;
    }
  EXPECT_GT(active, 0.1);  // the limits bind (the plan cannot reach them in 3 steps)
  EXPECT_NEAR(o.cost, objective(cs, ctl, du), 1e-6 * std::abs(o.cost));
  expect_optimal(cs, ctl, du);
  r2r::LmpcSettings bad = s;
  bad.t_max = 10.0;
  EXPECT_THROW({ r2r::LmpcController b(cs.model, cs.dt, bad); }, r2r::ConfigError);
  bad = s;
  bad.solver = r2r::LmpcSolver::kSparse;
  EXPECT_THROW({ r2r::LmpcController b(cs.model, cs.dt, bad); }, r2r::ConfigError);
}

}  // namespace
