// LmpcSettings::l1_band (the dead-zone L1 surrogate of the band criterion): limit cases, and at
// bands in between the promise of the term itself: its slack is max(0, |e| - band) for every
// predicted tension error e, above the band, below it and inside it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

// A band wider than every error switches the L1 term off: lmpc-l1 = the quadratic LMPC. A zero
// band is the plain L1 (bit-identical to the default).
TEST(LmpcDeadZone, WideBandIsTheQuadraticLmpcAndZeroBandThePlainL1) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 1.0;
  const r2r::LineModel model(sc.line);
  r2r::LmpcSettings l1;
  l1.variant = r2r::LmpcVariant::kL1;
  r2r::LmpcSettings wide = l1;
  wide.l1_band = 1e3;
  r2r::LmpcSettings zero = l1;
  zero.l1_band = 0.0;
  r2r::LmpcController quad(model, sc.dt), c_wide(model, sc.dt, wide), c_l1(model, sc.dt, l1), c_zero(model, sc.dt, zero);
  const r2r::Trajectory tq = r2r::run_closed_loop(sc, quad);
  const r2r::Trajectory tw = r2r::run_closed_loop(sc, c_wide);
  const r2r::Trajectory t1 = r2r::run_closed_loop(sc, c_l1);
  const r2r::Trajectory t0 = r2r::run_closed_loop(sc, c_zero);
  EXPECT_LT((tq.u - tw.u).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(t1.u, t0.u);
  EXPECT_GT((t1.u - tw.u).cwiseAbs().maxCoeff(), 1e-2);  // the L1 term does act when there is no band
  r2r::LmpcSettings bad = l1;
  bad.l1_band = -1.0;
  EXPECT_THROW({ r2r::LmpcController c(model, sc.dt, bad); }, r2r::ConfigError);
}

// The linear prediction the LMPC plans with (docs/baselines.md: linearised at reference[0], here a
// constant reference at an equilibrium), built here from LineModel::drift by central differences
// (exact up to round-off: eqs. 1-2 are at most bilinear), nothing of the controller's matrices:
// dx_{k+1} = (I + dt df/dx) dx_k + dt df/du du_k + dt f(x_ref, u_eq), e_k = tension part of dx_k.
std::vector<Eigen::VectorXd> predicted_tension_errors(const r2r::LineModel& model, double dt, const r2r::ReferencePoint& r,
                                                      const Eigen::VectorXd& x0, const Eigen::MatrixXd& plan) {
  const int n = model.n(), nx = 2 * n;
  const Eigen::VectorXd xr = r.x();
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(nx, nx), b(nx, n);
  for (int j = 0; j < nx; ++j) {
    const double h = j < n ? 1e-3 : 1e-7;
    Eigen::VectorXd xp = xr, xm = xr;
    xp[j] += h;
    xm[j] -= h;
    a.col(j) += dt * (model.drift(xp, r.u_eq, r.v0) - model.drift(xm, r.u_eq, r.v0)) / (2 * h);
  }
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd up = r.u_eq, um = r.u_eq;
    up[j] += 1e-3;
    um[j] -= 1e-3;
    b.col(j) = dt * (model.drift(xr, up, r.v0) - model.drift(xr, um, r.v0)) / 2e-3;
  }
  const Eigen::VectorXd c = dt * model.drift(xr, r.u_eq, r.v0);
  std::vector<Eigen::VectorXd> e;
  Eigen::VectorXd dx = x0 - xr;
  for (int k = 0; k < plan.rows(); ++k) {
    dx = a * dx + b * (plan.row(k).transpose() - r.u_eq) + c;
    e.push_back(dx.head(n));  // e_{k+1}
  }
  return e;
}

// At bands between 0 and "wider than every error", from a state with tension errors of both signs
// (+6 N on span 1, -5 N on span 2, ...): every slack s_{k,i} of the solved QP equals
// max(0, |e_{k,i}| - band) with e recomputed from the emitted plan, and the test sees errors above
// +band, below -band (the slack of either side) and inside the band (slack 0) at each band that
// leaves room for them. At a band wider than the quadratic LMPC's predicted errors (those the torques
// can change) the plan is the quadratic LMPC's: inside the band the term does not pull; below it,
// it does.
TEST(LmpcDeadZone, SlackIsTheErrorBeyondTheBandOnBothSides) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const int n = model.n();
  const r2r::Reference ref = sc.reference();
  std::vector<r2r::ReferencePoint> pts;
  r2r::LmpcSettings base;
  base.variant = r2r::LmpcVariant::kL1;
  base.solver = r2r::LmpcSolver::kDense;
  base.u_min.clear();  // no torque limits: the plan is the QP's du, unclamped
  base.u_max.clear();
  for (int k = 0; k <= base.horizon; ++k) pts.push_back(ref.at(0.0));  // constant reference (t = 0, before the step)
  Eigen::VectorXd x = pts[0].x();
  const double offsets[] = {6.0, -5.0, 0.3, -4.0, 2.0, -0.2};
  for (int i = 0; i < n; ++i) x[i] += offsets[i];

  r2r::LmpcSettings quad_settings = base;
  quad_settings.variant = r2r::LmpcVariant::kQuadratic;
  r2r::LmpcController quad(model, sc.dt, quad_settings);
  ASSERT_EQ(quad.step({0.0, &x, pts}).status, r2r::ControlStatus::kOk);
  // The largest error of the quadratic plan the torques can act on (k >= 2: e_1 is fixed by x).
  const std::vector<Eigen::VectorXd> e_quad = predicted_tension_errors(model, sc.dt, pts[0], x, quad.diagnostics().plan);
  double quad_max = 0.0;
  for (std::size_t k = 1; k < e_quad.size(); ++k) quad_max = std::max(quad_max, e_quad[k].cwiseAbs().maxCoeff());
  ASSERT_GT(quad_max, 5.0);

  const double tol = 1e-6;  // [N]
  for (const double band : {0.0, 0.05, 0.5, 1.5, 3.0, 4.5, quad_max + 0.5}) {
    SCOPED_TRACE(::testing::Message() << "band " << band);
    r2r::LmpcSettings s = base;
    s.l1_band = band;
    r2r::LmpcController c(model, sc.dt, s);
    ASSERT_EQ(c.step({0.0, &x, pts}).status, r2r::ControlStatus::kOk);
    ASSERT_FALSE(c.sparse());
    const Eigen::MatrixXd& plan = c.diagnostics().plan;
    ASSERT_EQ(plan.rows(), s.horizon);
    const std::vector<Eigen::VectorXd> e = predicted_tension_errors(model, sc.dt, pts[0], x, plan);
    const Eigen::VectorXd& z = c.solver().x();
    const int nu = n * s.horizon;
    ASSERT_EQ(z.size(), 2 * nu);  // [du_0..du_{H-1}, s_1..s_H], N each, k-major
    int above = 0, below = 0, inside = 0;
    double term = 0.0;
    for (int k = 1; k <= s.horizon; ++k)
      for (int i = 0; i < n; ++i) {
        const double ek = e[static_cast<std::size_t>(k - 1)][i];
        const double slack = z[nu + (k - 1) * n + i];
        EXPECT_NEAR(slack, std::max(0.0, std::abs(ek) - band), tol) << "k = " << k << ", span " << i + 1 << ", e = " << ek;
        term += slack;
        above += ek > band + 1e-3;
        below += ek < -band - 1e-3;
        inside += std::abs(ek) < band - 1e-3;
      }
    if (band < 4.8) {  // span 1 starts 6 N high and span 2 5 N low: e_1 is past the band on either side
      EXPECT_GT(above, 0);
      EXPECT_GT(below, 0);
    }
    if (band >= 0.5) {
      EXPECT_GT(inside, 0);
    }
    if (band > quad_max) {
      EXPECT_LT((plan - quad.diagnostics().plan).cwiseAbs().maxCoeff(), 1e-5) << "inside the band the term pulls";
    } else {
      ASSERT_LT(band, quad_max - 0.3);
      EXPECT_GT(term, 0.0);
      EXPECT_GT((plan - quad.diagnostics().plan).cwiseAbs().maxCoeff(), 1e-3) << "the term beyond the band does not act";
    }
  }
}

}  // namespace
