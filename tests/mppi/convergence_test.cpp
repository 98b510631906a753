// MPPI converges to the optimum of a problem solved independently: a one-roller line near its
// equilibrium with a quadratic cost, whose finite-horizon optimum is computed from the
// linearisation (condensed least squares, equivalent to the Riccati recursion).
//
// Why the two should agree: with nu = 1 and a zero nominal deviation, eq. (13) reduces to
// q~ = q(x); the sampling density of du is N(0, D^2/dt), i.e. proportional to
// exp(-(1/lambda) 1/2 R dt du^2) because lambda dt / D^2 = R dt (eq. 8). So the weighted mean of
// eq. (11) is the mean of the density exp(-J(u)/lambda), J(u) = sum_i [q(x_i) + 1/2 R (u_i-u_eq)^2] dt
// + phi. For linear dynamics J is quadratic and that mean is argmin J: the LQ optimum. The
// line is bilinear (T v / L), so near equilibrium the residual bias is second order.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "mppi_test_util.hpp"
#include "r2r/cost.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
namespace {

struct Problem {
  LineModel model{LineParams::paper(1)};
  double dt = 0.01;
  int h = 6;
  ReferencePoint ref;
  Eigen::VectorXd x0, q;
  Problem() {
    Eigen::VectorXd t(1);
    t << 10.0;
    ref = test::eq_point(model, t, 0.01);
    x0 = Eigen::VectorXd(2);
    x0 << ref.T[0] + 2.0, ref.v[0] - 2e-4;
    q = Eigen::VectorXd(2);
    q << 300.0, 2e6;
  }
  double r() const {
    const LineParams& p = model.params();
    const double g = p.R[0] / p.J[0];
    return (g / p.b[0]) * (g / p.b[0]);  // eq. (8), lambda = 1
  }
  // The LQ optimum of the linearisation about the equilibrium: controls du_1..du_{H-1}
  // (deviations from u_eq) minimising sum_{i=2}^{H} dx_i' Q dx_i dt + 1/2 R dt sum du_i^2
  // (x_1 is fixed; phi = the stage cost at x_H).
  Eigen::VectorXd lq_optimum() const {
    Eigen::MatrixXd A, B;
    model.jacobians(ref.x(), ref.v0, dt, A, B);
    const int m = h - 1;
    // dx_{i+1} = A^i dx_1 + sum_{j<=i} A^{i-j} B du_j  (i = 1..m)
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(2 * m, m);
    Eigen::VectorXd f = Eigen::VectorXd::Zero(2 * m);
    Eigen::VectorXd dx = x0 - ref.x();
    Eigen::MatrixXd Ap = Eigen::MatrixXd::Identity(2, 2);
    for (int i = 0; i < m; ++i) {
      Ap = A * Ap;
      f.segment(2 * i, 2) = Ap * dx;
      for (int j = 0; j <= i; ++j) {
        Eigen::MatrixXd Aij = Eigen::MatrixXd::Identity(2, 2);
        for (int p = 0; p < i - j; ++p) Aij = A * Aij;
        G.block(2 * i, j, 2, 1) = Aij * B;
      }
    }
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(2 * m, 2 * m);
    for (int i = 0; i < m; ++i) W.block(2 * i, 2 * i, 2, 2) = q.asDiagonal() * dt;
    // J = (f + G u)' W (f + G u) + 1/2 R dt u'u  ->  (2 G'WG + R dt I) u = -2 G'W f
    const Eigen::MatrixXd H = 2.0 * G.transpose() * W * G + r() * dt * Eigen::MatrixXd::Identity(m, m);
    return H.ldlt().solve(-2.0 * G.transpose() * W * f);
  }
};

double mean_error(const Problem& p, int K, const Eigen::VectorXd& opt, int seeds) {
  double err = 0.0;
  for (int seed = 1; seed <= seeds; ++seed) {
    MppiSettings s;
    s.samples = K;
    s.horizon = p.h - 1;  // p.h = Algorithm 1's H
    s.seed = static_cast<std::uint64_t>(seed);
    MppiController c(p.model, p.dt, s, CostSpec::quadratic(p.q));
    const auto refs = test::constant_reference(p.ref, p.h);
    ControlInput in;
    in.x = &p.x0;
    in.reference = refs;
    c.step(in);
    const Eigen::MatrixXd& u = c.last_diagnostics().controls;
    double e2 = 0.0;
    for (int i = 0; i < p.h - 1; ++i) e2 += std::pow(u(i, 0) - p.ref.u_eq[0] - opt[i], 2);
    err += std::sqrt(e2 / (p.h - 1));
  }
  return err / seeds;
}

TEST(MppiConvergence, ApproachesTheLqOptimumAsKGrows) {
  const Problem p;
  const Eigen::VectorXd opt = p.lq_optimum();
  // The optimum is a real correction (several N m), so the test can tell it from zero.
  ASSERT_GT(opt.cwiseAbs().maxCoeff(), 1.0) << opt.transpose();
  const double e_small = mean_error(p, 128, opt, 6);
  const double e_mid = mean_error(p, 2048, opt, 6);
  const double e_big = mean_error(p, 32768, opt, 6);
  // Monte-Carlo error ~ 1/sqrt(K): 16x more samples -> ~4x smaller error.
  std::printf("opt max %.3f  errors K=128 %.4f  K=2048 %.4f  K=32768 %.4f\n", opt.cwiseAbs().maxCoeff(), e_small, e_mid, e_big);
  EXPECT_LT(e_mid, 0.5 * e_small) << e_small << " " << e_mid;
  EXPECT_LT(e_big, 0.5 * e_mid) << e_mid << " " << e_big;
  EXPECT_LT(e_big, 0.03 * opt.cwiseAbs().maxCoeff()) << "opt " << opt.transpose();
}

}  // namespace
}  // namespace r2r
