// LMPC baselines: settings validation, Bryson R, an independent dense condensing oracle, exact
// L1 slacks, safe controls on bad input, the calibration helper, and closed loops on both paper
// case studies.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "lmpc_oracle.hpp"
#include "config_error.hpp"
#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::ControlStatus;
using r2r::LmpcController;
using r2r::LmpcSettings;
using r2r::LmpcVariant;

std::string config_error(const LmpcSettings& s, double dt = 0.01) {
  const r2r::LineModel model(r2r::LineParams::paper(6));
  return r2r_test::config_error_of([&] { LmpcController c(model, dt, s); });
}

std::vector<r2r::ReferencePoint> reference_points(const r2r::Scenario& sc, double t, int count) {
  const r2r::Reference ref = sc.reference();
  std::vector<r2r::ReferencePoint> pts;
  for (int k = 0; k < count; ++k) pts.push_back(ref.at(t + k * sc.dt));
  return pts;
}

TEST(Lmpc, BadSettingsNameTheField) {
  LmpcSettings s;
  s.horizon = 1;
  EXPECT_NE(config_error(s).find("lmpc.horizon"), std::string::npos);
  s = {};
  s.q = LmpcSettings::default_q(6);
  s.q[3] = -1.0;
  EXPECT_NE(config_error(s).find("lmpc.q[4]"), std::string::npos);
  s.q = {1.0, 2.0};
  EXPECT_NE(config_error(s).find("lmpc.q size"), std::string::npos);
  s = {};
  s.r_scale = std::nan("");
  EXPECT_NE(config_error(s).find("lmpc.r_scale"), std::string::npos);
  s = {};
  s.du_max = {0.0};
  EXPECT_NE(config_error(s).find("lmpc.du_max[1]"), std::string::npos);
  s = {};
  s.u_min = {10.0};
  s.u_max = {5.0};
  EXPECT_NE(config_error(s).find("lmpc.u_min[1]"), std::string::npos);
  s = {};
  s.u_max = {1.0, 2.0};  // neither 1 nor N entries
  EXPECT_NE(config_error(s).find("lmpc.u_max"), std::string::npos);
  EXPECT_NE(config_error(LmpcSettings{}, 0.0).find("lmpc.dt"), std::string::npos);
  EXPECT_EQ(config_error(LmpcSettings{}), "");
}

TEST(Lmpc, BrysonRDefaultEqualsMppiR) {
  // du_max default D_ii = b J / R = 0.01 * 0.95 / 0.04 = 0.2375 N m, so R = 1 / 0.2375^2
  // = 17.7285 = (G_c / B_c)^2 = ((0.04 / 0.95) / 0.01)^2, eq. (8) with lambda = 1.
  const r2r::LineModel model(r2r::LineParams::paper(6));
  LmpcController c(model, 0.01, {});
  const double expected = std::pow(0.04 / 0.95 / 0.01, 2);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.r_diag()(i), expected, 1e-10);
  LmpcSettings s;
  s.du_max = {2.0};
  s.r_weight = 3.0;
  s.r_scale = 5.0;
  LmpcController c2(model, 0.01, s);
  EXPECT_NEAR(c2.r_diag()(0), 5.0 * 3.0 / 4.0, 1e-14);  // r_scale * w / du_max^2
  // Q default: w_T / 30^2 = 3e5 / 900, w_v / 0.01^2 = 1e4.
  EXPECT_NEAR(c.q_diag()(0), 3e5 / 900.0, 1e-12);
  EXPECT_NEAR(c.q_diag()(6), 1e4, 1e-9);
}

TEST(Lmpc, AtEquilibriumTheTorqueIsTheEquilibriumTorque) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  for (auto variant : {LmpcVariant::kQuadratic, LmpcVariant::kL1}) {
    LmpcSettings s;
    s.variant = variant;
    LmpcController c(model, sc.dt, s);
    const auto pts = reference_points(sc, 0.0, c.horizon());
    Eigen::VectorXd x = pts[0].x();
    const auto& out = c.step({0.0, &x, pts});
    ASSERT_EQ(out.status, ControlStatus::kOk);
    EXPECT_TRUE(c.diagnostics().relinearized);
    EXPECT_LE((out.u - pts[0].u_eq).lpNorm<Eigen::Infinity>(), 1e-7) << c.name();
    // A second identical step reuses the linearisation.
    c.step({0.0, &x, pts});
    EXPECT_FALSE(c.diagnostics().relinearized);
  }
}

// Independent oracle: the dense prediction matrix Gamma built block by block from A^m B, the
// condensed Hessian 2 Gamma' Qbar Gamma + R and gradient 2 Gamma' Qbar x_free, solved with LDLT
// (no bounds active). The controller uses a backward recursion instead of forming Gamma.
TEST(Lmpc, UnconstrainedPlanMatchesDenseCondensing) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.horizon = 5;
  s.terminal_weight = 3.0;
  s.u_min.clear();
  s.u_max.clear();
  LmpcController c(model, sc.dt, s);
  const auto pts = reference_points(sc, 0.0, c.horizon());
  const Eigen::VectorXd xe = pts[0].x();
  Eigen::VectorXd x = xe;
  x(1) += 0.7;    // [N]
  x(8) -= 1e-4;   // [m/s]
  const auto& out = c.step({0.0, &x, pts});
  ASSERT_EQ(out.status, ControlStatus::kOk);

  const int n = 6, nx = 12, H = s.horizon;
  Eigen::MatrixXd A, B;
  model.jacobians(xe, pts[0].v0, sc.dt, A, B);
  Eigen::MatrixXd Gamma = Eigen::MatrixXd::Zero(nx * H, n * H);
  for (int k = 1; k <= H; ++k)
    for (int j = 0; j < k; ++j) {
      Eigen::MatrixXd P = B;
      for (int m = 0; m < k - 1 - j; ++m) P = A * P;
      Gamma.block((k - 1) * nx, j * n, nx, n) = P;
    }
  Eigen::VectorXd qbar(nx * H), xfree(nx * H), rbar(n * H);
  Eigen::VectorXd dx = x - xe;
  for (int k = 1; k <= H; ++k) {
    qbar.segment((k - 1) * nx, nx) = (k == H ? 3.0 : 1.0) * c.q_diag();
    dx = A * dx;  // constant reference: the free response is A^k (x - x_e)
    xfree.segment((k - 1) * nx, nx) = dx;
  }
  for (int j = 0; j < H; ++j) rbar.segment(j * n, n) = c.r_diag();
  const Eigen::MatrixXd Hd = 2.0 * Gamma.transpose() * qbar.asDiagonal() * Gamma + Eigen::MatrixXd(rbar.asDiagonal());
  const Eigen::VectorXd gd = 2.0 * Gamma.transpose() * qbar.asDiagonal() * xfree;
  const Eigen::VectorXd z = -Hd.ldlt().solve(gd);
  for (int k = 0; k < H; ++k)
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(c.diagnostics().plan(k, i), pts[0].u_eq(i) + z(k * n + i), 1e-8 * (1 + std::abs(z(k * n + i))));
  // The reported plan cost is J = sum ||x_k - x_ref||_Q + 1/2 du'R du at the plan.
  const Eigen::VectorXd xk = xfree + Gamma * z;
  const double J = xk.dot(qbar.asDiagonal() * xk) + 0.5 * z.dot(rbar.asDiagonal() * z);
  EXPECT_NEAR(out.cost, J, 1e-8 * J);
}

// The slacks against the tension errors of the sent plan, recomputed by separate code: the
// independent linear prediction of tests/baselines/lmpc_oracle.hpp, not the QP's own rows.
TEST(Lmpc, L1SlacksEqualTheAbsoluteTensionErrors) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.variant = LmpcVariant::kL1;
  LmpcController c(model, sc.dt, s);
  const auto pts = reference_points(sc, 0.6, c.horizon());  // after the web-3 step
  Eigen::VectorXd x = reference_points(sc, 0.0, 1)[0].x();
  const auto& out = c.step({0.6, &x, pts});
  ASSERT_EQ(out.status, ControlStatus::kOk);
  const Eigen::VectorXd& z = c.solver().x();
  const int n = 6, nu = n * s.horizon;
  const auto pred = r2r::test::lmpc_prediction(model, sc.dt, x, pts, s.horizon, c.q_diag(), c.r_diag(), s.terminal_weight);
  const Eigen::VectorXd e = pred.errors(pred.du_of(c.diagnostics().plan));
  int nonzero = 0;
  for (int k = 0; k < s.horizon; ++k)
    for (int i = 0; i < n; ++i) {
      const double et = e(k * 2 * n + i);
      EXPECT_NEAR(z(nu + k * n + i), std::abs(et), 1e-6 * (1 + std::abs(et))) << "slack k " << k << " i " << i;
      nonzero += std::abs(et) > 1e-3;
    }
  EXPECT_GT(nonzero, 0) << "the errors must not all vanish";
  EXPECT_EQ(c.name(), "lmpc-l1");
}

TEST(Lmpc, InvalidStateGivesSafeFiniteControl) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  LmpcController c(model, sc.dt, {});
  const auto pts = reference_points(sc, 0.0, c.horizon());
  Eigen::VectorXd bad = pts[0].x();
  bad(2) = std::nan("");
  const auto& o1 = c.step({0.0, &bad, pts});
  EXPECT_EQ(o1.status, ControlStatus::kInvalidState);
  EXPECT_TRUE(o1.u.allFinite());
  EXPECT_LE((o1.u - pts[0].u_eq).lpNorm<Eigen::Infinity>(), 1e-12);  // no plan yet: equilibrium torque
  // After a good step, the safe control is the previous plan shifted by one step.
  Eigen::VectorXd x = pts[0].x();
  x(0) += 2.0;
  c.step({0.0, &x, pts});
  const Eigen::VectorXd second = c.diagnostics().plan.row(1).transpose();
  const auto& o2 = c.step({0.01, &bad, pts});
  EXPECT_EQ(o2.status, ControlStatus::kInvalidState);
  EXPECT_LE((o2.u - second).lpNorm<Eigen::Infinity>(), 1e-12);
  Eigen::VectorXd huge = pts[0].x();
  huge(0) = 1e9;  // beyond E A: out of range
  EXPECT_EQ(c.step({0.0, &huge, pts}).status, ControlStatus::kInvalidState);
}

TEST(Lmpc, FailedQpGivesSolverFailedAndSafeControl) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  LmpcController c(model, sc.dt, {});
  auto pts = reference_points(sc, 0.0, c.horizon());
  pts[3].u_eq(0) = std::nan("");  // corrupt preview point: the QP bounds become NaN
  Eigen::VectorXd x = pts[0].x();
  const auto& out = c.step({0.0, &x, pts});
  EXPECT_EQ(out.status, ControlStatus::kSolverFailed);
  EXPECT_EQ(c.diagnostics().qp_status, r2r::qp::QpStatus::kInvalidInput);
  EXPECT_TRUE(out.u.allFinite());
  EXPECT_LE((out.u - pts[0].u_eq).lpNorm<Eigen::Infinity>(), 1e-12);
}

TEST(Lmpc, IterationLimitUsesTheClampedIterate) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.qp.max_iter = 1;
  s.u_min = {-5.0};
  s.u_max = {5.0};
  LmpcController c(model, sc.dt, s);
  const auto pts = reference_points(sc, 0.6, c.horizon());
  Eigen::VectorXd x = reference_points(sc, 0.0, 1)[0].x();  // 24 N below the new web-3 set-point
  const auto& out = c.step({0.6, &x, pts});
  EXPECT_EQ(out.status, ControlStatus::kMaxIterations);
  EXPECT_TRUE(out.u.allFinite());
  EXPECT_LE(out.u.maxCoeff(), 5.0);
  EXPECT_GE(out.u.minCoeff(), -5.0);
}

TEST(Lmpc, CalibrationBisectionFindsTheScale) {
  // amplitude(r) = 10 / sqrt(r): amplitude 5 at r = 4.
  int calls = 0;
  auto amp = [&](double r) {
    ++calls;
    return 10.0 / std::sqrt(r);
  };
  const auto res = r2r::calibrate_r_scale(amp, 5.0, 1e-3, 1e3, 1e-6);
  EXPECT_TRUE(res.bracketed);
  EXPECT_NEAR(res.r_scale, 4.0, 4.0 * 2e-6);
  EXPECT_NEAR(res.amplitude, 5.0, 1e-5);
  EXPECT_EQ(res.evaluations, calls);
  // Target above the amplitude at lo: not bracketed, the result at lo (within the tolerance).
  const auto out = r2r::calibrate_r_scale(amp, 1e6, 1e-3, 1e3);
  EXPECT_FALSE(out.bracketed);
  EXPECT_NEAR(out.r_scale, 1e-3, 1e-3 * 1e-3);
  EXPECT_GE(out.r_scale, 1e-3);
  EXPECT_THROW(r2r::calibrate_r_scale(amp, 5.0, 2.0, 1.0), r2r::ConfigError);
}

// Closed loop on the paper's case studies: after the transient every span is back near its
// reference (mean |T - T_ref| over the last 0.5 s below 0.3 N, noise included, and no excursion
// above 2 N after t_late), no step failed, and no torque left the limits.
void expect_holds_tension(const r2r::Scenario& sc, LmpcVariant variant, double t_late = 1.5) {
  const r2r::LineModel model(sc.line);
  LmpcSettings s;
  s.variant = variant;
  LmpcController c(model, sc.dt, s);
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, c);
  const int steps = tr.steps(), last = static_cast<int>(std::lround(0.5 / sc.dt));
  for (int i = 0; i < 6; ++i) {
    double mean_abs = 0.0, max_late = 0.0;
    for (int k = steps - last; k < steps; ++k) mean_abs += std::abs(tr.x(k, i) - tr.x_ref(k, i)) / last;
    for (int k = 0; k < steps; ++k)
      if (tr.t[static_cast<std::size_t>(k)] >= t_late) max_late = std::max(max_late, std::abs(tr.x(k, i) - tr.x_ref(k, i)));
    EXPECT_LT(mean_abs, 0.3) << sc.name << " " << c.name() << " span " << i + 1;
    EXPECT_LT(max_late, 2.0) << sc.name << " " << c.name() << " span " << i + 1;
  }
  for (auto st : tr.status) EXPECT_EQ(st, ControlStatus::kOk);
  EXPECT_LE(tr.u.maxCoeff(), 50.0 + 1e-9);
  EXPECT_GE(tr.u.minCoeff(), -50.0 - 1e-9);
}

TEST(Lmpc, ClosedLoopTensionStepHoldsTension) {
  expect_holds_tension(r2r::paper_tension_step(), LmpcVariant::kQuadratic);
}
TEST(Lmpc, ClosedLoopSpeedUpHoldsTension) {
  expect_holds_tension(r2r::paper_speed_up(), LmpcVariant::kQuadratic);
}
TEST(Lmpc, ClosedLoopL1BothScenariosHoldTension) {
  r2r::Scenario a = r2r::paper_tension_step(), b = r2r::paper_speed_up();
  a.duration = b.duration = 1.5;  // lmpc-l1 solves ~100-constraint QPs; keep the test short
  expect_holds_tension(a, LmpcVariant::kL1, 1.0);
  expect_holds_tension(b, LmpcVariant::kL1, 1.0);
}

}  // namespace
