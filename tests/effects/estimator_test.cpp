// Steady-state Kalman filter with disturbance states and the estimating wrapper
// (include/r2r/estimator.hpp): the Riccati solution against its equation and a plain recursion,
// and offset-free tracking under a 15 % parameter mismatch.
#include <gtest/gtest.h>

#include <cmath>

#include "r2r/error.hpp"
#include "r2r/estimator.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/simulation.hpp"

namespace {

using r2r::LineModel;
using r2r::LineParams;

// The oracle builds the augmented model itself from the documented disturbance model (header of
// r2r/estimator.hpp): A and B by central differences of LineModel::step (not the analytic
// Jacobians), z = [x; d_u; d_y], y = [T; v + d_y], Q and R from the settings; then it iterates the
// a-priori Riccati recursion from P = Q until it settles (the filter uses a doubling algorithm).
TEST(Estimator, RiccatiSolvesItsEquationAndMatchesTheRecursion) {
  const LineModel m(LineParams::paper(3));
  const int n = 3, nx = 6, na = 12;
  const double dt = 0.01;
  const auto eq = m.equilibrium(Eigen::VectorXd::Constant(3, 30.0), 0.01);
  r2r::EstimatorSettings es;
  es.tension_sigma = {0.05, 0.08, 0.03};  // per roller, so a mixed-up index shows
  es.speed_sigma = {1e-4, 2e-4, 5e-5};
  r2r::SteadyStateKalman kf(m, dt, eq.x(), eq.u, 0.01, es);
  EXPECT_LT(kf.riccati_residual(), 1e-9);
  EXPECT_LT(kf.riccati_iterations(), 60);
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(na, na), C = Eigen::MatrixXd::Zero(nx, na);
  for (int j = 0; j < nx + n; ++j) {
    const double h = j < n ? 1e-3 : (j < nx ? 1e-5 : 1e-3);  // N, m/s, N m
    Eigen::VectorXd xp = eq.x(), xm = eq.x(), up = eq.u, um = eq.u;
    if (j < nx) {
      xp(j) += h;
      xm(j) -= h;
    } else {
      up(j - nx) += h;
      um(j - nx) -= h;
    }
    A.block(0, j, nx, 1) = (m.step(xp, up, 0.01, dt) - m.step(xm, um, 0.01, dt)) / (2 * h);
  }
  C.leftCols(nx).setIdentity();
  C.block(n, nx + n, n, n).setIdentity();
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(na, na), R = Eigen::MatrixXd::Zero(nx, nx);
  for (int i = 0; i < n; ++i) {
    R(i, i) = es.tension_sigma[static_cast<std::size_t>(i)] * es.tension_sigma[static_cast<std::size_t>(i)];
    R(n + i, n + i) = es.speed_sigma[static_cast<std::size_t>(i)] * es.speed_sigma[static_cast<std::size_t>(i)];
    Q(i, i) = es.tension_process_sigma * es.tension_process_sigma;
    const double bv = es.speed_process_scale * m.params().b[static_cast<std::size_t>(i)];
    Q(n + i, n + i) = bv * bv * dt;  // eq. (2)'s velocity noise over one period
    Q(nx + i, nx + i) = es.disturbance_sigma * es.disturbance_sigma;
    Q(nx + n + i, nx + n + i) = es.offset_sigma * es.offset_sigma;
  }
  // The filter's model is the one written here (the Euler step is affine in x up to the bilinear
  // transport term, so central differences are exact to round-off).
  EXPECT_LT((kf.a_aug() - A).cwiseAbs().maxCoeff(), 1e-8 * A.cwiseAbs().maxCoeff());
  EXPECT_EQ(kf.c_aug(), C);
  EXPECT_LT((kf.q_aug() - Q).cwiseAbs().maxCoeff(), 1e-20);
  EXPECT_LT((kf.r_meas() - R).cwiseAbs().maxCoeff(), 1e-20);
  Eigen::MatrixXd P = Q;
  for (int k = 0; k < 200000; ++k) {
    const Eigen::MatrixXd S = C * P * C.transpose() + R;
    const Eigen::MatrixXd Pn = A * (P - P * C.transpose() * S.ldlt().solve(C * P)) * A.transpose() + Q;
    const double ch = (Pn - P).cwiseAbs().maxCoeff();
    P = Pn;
    if (ch < 1e-15 * P.cwiseAbs().maxCoeff()) break;
  }
  EXPECT_LT((P - kf.covariance()).cwiseAbs().maxCoeff(), 1e-6 * P.cwiseAbs().maxCoeff());
  // The gain is the a-priori one of this P: K = P C' (C P C' + R)^-1.
  const Eigen::MatrixXd K = (C * P * C.transpose() + R).ldlt().solve(C * P).transpose();
  EXPECT_LT((K - kf.gain()).cwiseAbs().maxCoeff(), 1e-5 * K.cwiseAbs().maxCoeff());
  // The filter is stable: the spectral radius of (I - K C) A is < 1.
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(na, na);
  const Eigen::MatrixXd F = (I - kf.gain() * C) * A;
  EXPECT_LT(F.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

// A constant torque offset d on the plant: the filter's d_u converges to it (noise off).
TEST(Estimator, EstimatesAConstantInputDisturbance) {
  const LineModel m(LineParams::paper(2));
  const auto eq = m.equilibrium(Eigen::VectorXd::Constant(2, 30.0), 0.01);
  r2r::SteadyStateKalman kf(m, 0.01, eq.x(), eq.u, 0.01, {});
  Eigen::VectorXd x = eq.x();
  kf.reset(x);
  const Eigen::VectorXd d = (Eigen::VectorXd(2) << 0.3, -0.2).finished();
  for (int k = 0; k < 3000; ++k) {
    kf.correct(x);
    kf.predict(eq.u, 0.01);
    x = m.step(x, eq.u + d, 0.01, 0.01);
  }
  kf.correct(x);
  EXPECT_NEAR(kf.d_u()[0], 0.3, 1e-3);
  EXPECT_NEAR(kf.d_u()[1], -0.2, 1e-3);
  EXPECT_LT((kf.x_hat() - x).cwiseAbs().maxCoeff(), 1e-3);
}

double final_offset(const r2r::Trajectory& tr) {
  // Mean |T - T_ref| over the last 0.5 s, max over spans.
  const int n = tr.n, rows = tr.steps(), last = 50;
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = rows - last; k < rows; ++k) s += tr.x(k, i) - tr.x_ref(k, i);
    worst = std::max(worst, std::abs(s / last));
  }
  return worst;
}

// Offset-free: a 15 % mismatch (plant friction +15 %, web stiffness -15 %) leaves the LMPC with a
// steady tension offset; on the filter's estimate, with the disturbance compensated, it is gone.
TEST(Estimator, RemovesTheOffsetOfTheLmpcUnderParameterMismatch) {
  r2r::Scenario sc = r2r::paper_tension_step();
  sc.duration = 10.0;
  sc.plant.noise = false;
  LineParams pp = sc.line;
  for (auto& f : pp.f) f *= 1.15;
  for (auto& e : pp.E) e *= 0.85;
  sc.plant.params = pp;
  const LineModel model(sc.line);
  r2r::LmpcController plain(model, sc.dt);
  const double off_plain = final_offset(r2r::run_closed_loop(sc, plain));
  r2r::EstimatingController est(std::make_unique<r2r::LmpcController>(model, sc.dt), model, sc.dt,
                                sc.reference().at(0.0));
  EXPECT_EQ(est.name(), "lmpc+kf");
  const r2r::Trajectory tr = r2r::run_closed_loop(sc, est);
  const double off_kf = final_offset(tr);
  EXPECT_GT(off_plain, 0.2);
  EXPECT_LT(off_kf, 0.1 * off_plain) << off_plain << " -> " << off_kf;
  for (int k = 0; k < tr.steps(); ++k)
    for (int i = 0; i < tr.n; ++i) ASSERT_TRUE(std::isfinite(tr.u(k, i)));
}

TEST(Estimator, SettingsValidation) {
  r2r::EstimatorSettings s;
  s.disturbance_sigma = 0.0;
  try {
    s.validate(3);
    FAIL();
  } catch (const r2r::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("estimator.disturbance_sigma"), std::string::npos);
  }
  r2r::EstimatorSettings t;
  t.tension_sigma = {1.0, 2.0};
  EXPECT_THROW(t.validate(3), r2r::ConfigError);
}

}  // namespace
