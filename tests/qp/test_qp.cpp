// Dense Goldfarb-Idnani QP solver: hand-derived cases, random convex QPs and the R2R condensed
// QPs against Ipopt (an interior-point code: an independent oracle), infeasible, degenerate and
// invalid problems.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "qp/ipopt_qp.hpp"
#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/qp.hpp"
#include "r2r/simulation.hpp"

#include "qp/splitmix_rng.hpp"
#include "util/infinity.hpp"

namespace {

using r2r::qp::DenseQpSolver;
using r2r::qp::QpProblem;
using r2r::qp::QpStatus;
using r2r::util::kInf;

using r2r_test::Rng;  // splitmix64: the same problems on every platform

QpProblem empty_problem(int n, int m) {
  QpProblem p;
  p.H = Eigen::MatrixXd::Identity(n, n);
  p.g = Eigen::VectorXd::Zero(n);
  p.lb = Eigen::VectorXd::Constant(n, -kInf);
  p.ub = Eigen::VectorXd::Constant(n, kInf);
  p.A = Eigen::MatrixXd::Zero(m, n);
  p.lA = Eigen::VectorXd::Constant(m, -kInf);
  p.uA = Eigen::VectorXd::Constant(m, kInf);
  return p;
}

// A random strictly convex QP whose unconstrained minimiser lies well outside the box, with
// general rows around a feasible centre (so it is feasible) of which some are one-sided.
QpProblem random_qp(Rng& rng, int n, int m) {
  QpProblem p = empty_problem(n, m);
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = rng.normal();
  p.H = M * M.transpose() / n + 0.1 * Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i < n; ++i) p.g(i) = 3.0 * rng.normal();
  for (int i = 0; i < n; ++i) {
    const double r = rng.uniform();
    p.lb(i) = r < 0.15 ? -kInf : -1.0 - rng.uniform();
    p.ub(i) = r > 0.85 ? kInf : 1.0 + rng.uniform();
  }
  Eigen::VectorXd zc(n);
  for (int i = 0; i < n; ++i) zc(i) = 0.5 * (2.0 * rng.uniform() - 1.0);
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) p.A(j, i) = rng.normal();
    const double c = p.A.row(j).dot(zc);
    const double r = rng.uniform();
    p.lA(j) = r < 0.3 ? -kInf : c - 0.2 - rng.uniform();
    p.uA(j) = r > 0.7 ? kInf : c + 0.2 + rng.uniform();
  }
  return p;
}

// KKT stationarity, sign of multipliers and complementarity of a returned solution.
void expect_kkt(const QpProblem& p, const DenseQpSolver& s, double tol) {
  const Eigen::VectorXd& x = s.x();
  const Eigen::VectorXd res = p.H * x + p.g + s.y_bounds() + p.A.transpose() * s.y_rows();
  EXPECT_LE(res.lpNorm<Eigen::Infinity>(), tol * (1.0 + p.g.lpNorm<Eigen::Infinity>()));
  for (int i = 0; i < x.size(); ++i) {
    const double y = s.y_bounds()(i);
    EXPECT_GE(x(i), p.lb(i) - 1e-9 * (1 + std::abs(p.lb(i))));
    EXPECT_LE(x(i), p.ub(i) + 1e-9 * (1 + std::abs(p.ub(i))));
    if (y > 0) { EXPECT_NEAR(x(i), p.ub(i), 1e-8 * (1 + std::abs(p.ub(i)))); }
    if (y < 0) { EXPECT_NEAR(x(i), p.lb(i), 1e-8 * (1 + std::abs(p.lb(i)))); }
  }
  const Eigen::VectorXd ax = p.A * x;
  for (int j = 0; j < ax.size(); ++j) {
    const double y = s.y_rows()(j), sc = 1 + p.A.row(j).norm();
    EXPECT_GE(ax(j), p.lA(j) - 1e-8 * sc);
    EXPECT_LE(ax(j), p.uA(j) + 1e-8 * sc);
    if (y > 0) { EXPECT_NEAR(ax(j), p.uA(j), 1e-8 * sc * (1 + std::abs(p.uA(j)))); }
    if (y < 0) { EXPECT_NEAR(ax(j), p.lA(j), 1e-8 * sc * (1 + std::abs(p.lA(j)))); }
  }
}

TEST(Qp, HandDerivedSingleRow) {
  // min 1/2 (z1^2 + z2^2) - z1 - z2  s.t.  z1 + z2 <= 1.
  // Unconstrained minimiser (1, 1) violates the row; by symmetry z = (t, t) with 2t = 1, so
  // z = (0.5, 0.5); stationarity 0.5 - 1 + y = 0 gives y = 0.5 (upper side active: y > 0);
  // objective 1/2 (0.25 + 0.25) - 1 = -0.75.
  QpProblem p = empty_problem(2, 1);
  p.g << -1.0, -1.0;
  p.A << 1.0, 1.0;
  p.uA << 1.0;
  DenseQpSolver s(2, 1);
  const auto& info = s.solve(p);
  ASSERT_EQ(info.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x()(0), 0.5, 1e-14);
  EXPECT_NEAR(s.x()(1), 0.5, 1e-14);
  EXPECT_NEAR(s.y_rows()(0), 0.5, 1e-14);
  EXPECT_NEAR(info.objective, -0.75, 1e-14);
  EXPECT_EQ(info.active_constraints, 1);
  EXPECT_EQ(info.iterations, 1);
}

// H = diag(2, 4), g = (-4, 4): unconstrained z = (2, -1). Box z1 <= 1, z2 >= 0. Separable, so
// z = (1, 0); y1 = -(2*1 - 4) = 2 (upper active, > 0), y2 = -(4*0 + 4) = -4 (lower active, < 0).
QpProblem box_example() {
  QpProblem p = empty_problem(2, 0);
  p.H = Eigen::Vector2d(2.0, 4.0).asDiagonal();
  p.g << -4.0, 4.0;
  p.ub(0) = 1.0;
  p.lb(1) = 0.0;
  return p;
}

TEST(Qp, HandDerivedBoxOnly) {
  const QpProblem p = box_example();
  DenseQpSolver s(2, 0);
  const auto& info = s.solve(p);
  ASSERT_EQ(info.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x()(0), 1.0, 1e-14);
  EXPECT_NEAR(s.x()(1), 0.0, 1e-14);
  EXPECT_NEAR(s.y_bounds()(0), 2.0, 1e-13);
  EXPECT_NEAR(s.y_bounds()(1), -4.0, 1e-13);
  EXPECT_EQ(info.active_constraints, 2);
  // objective 1/2 (2*1) + (-4*1) = -3
  EXPECT_NEAR(info.objective, -3.0, 1e-13);
}

TEST(Qp, EqualityConstraints) {
  // min 1/2 ||z||^2 s.t. z1 + z2 = 2 (lA = uA) and z3 = 0.5 (lb = ub): z = (1, 1, 0.5);
  // stationarity for z1: 1 + y = 0, y = -1; for z3: 0.5 + y3 = 0, y3 = -0.5.
  QpProblem p = empty_problem(3, 1);
  p.A << 1.0, 1.0, 0.0;
  p.lA << 2.0;
  p.uA << 2.0;
  p.lb(2) = p.ub(2) = 0.5;
  DenseQpSolver s(3, 1);
  const auto& info = s.solve(p);
  ASSERT_EQ(info.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x()(0), 1.0, 1e-14);
  EXPECT_NEAR(s.x()(1), 1.0, 1e-14);
  EXPECT_NEAR(s.x()(2), 0.5, 1e-14);
  EXPECT_NEAR(std::abs(s.y_rows()(0)), 1.0, 1e-13);
  EXPECT_NEAR(std::abs(s.y_bounds()(2)), 0.5, 1e-13);
  expect_kkt(p, s, 1e-12);
}

#ifdef R2R_HAVE_IPOPT
TEST(Qp, RandomConvexQpsAgreeWithIpopt) {
  Rng rng{20240601};
  int total_active = 0, total_row_active = 0, problems = 0;
  for (int n : {3, 10, 30, 54})
    for (int m : {0, 5, 20}) {
      for (int rep = 0; rep < 2; ++rep) {
        const QpProblem p = random_qp(rng, n, m);
        DenseQpSolver s(n, m);
        const auto& info = s.solve(p);
        ASSERT_EQ(info.status, QpStatus::kSolved) << "n=" << n << " m=" << m << " rep=" << rep;
        const auto ref = r2r::test::solve_with_ipopt(p);
        ASSERT_TRUE(ref.solved) << "Ipopt status " << ref.status;
        const double scale = 1.0 + ref.x.lpNorm<Eigen::Infinity>();
        EXPECT_LE((s.x() - ref.x).lpNorm<Eigen::Infinity>(), 1e-6 * scale) << "n=" << n << " m=" << m;
        // Ipopt's objective is an upper bound up to its tolerance: ours is the exact optimum.
        EXPECT_NEAR(info.objective, ref.objective, 1e-7 * (1.0 + std::abs(ref.objective)));
        EXPECT_LE(info.objective, ref.objective + 1e-9 * (1.0 + std::abs(ref.objective)));
        expect_kkt(p, s, 1e-9);
        total_active += info.active_constraints;
        total_row_active += static_cast<int>((s.y_rows().array() != 0.0).count());
        ++problems;
      }
    }
  // The set must exercise active bounds and active general rows, not just unconstrained solves.
  EXPECT_GE(total_active, 3 * problems);
  EXPECT_GE(total_row_active, problems / 2);
}

TEST(Qp, InfeasibleProblemsAreReportedAndIpoptAgrees) {
  // 0 <= z <= 1 but z1 + z2 >= 3: no point satisfies both (max of z1 + z2 in the box is 2).
  QpProblem p = empty_problem(2, 1);
  p.lb.setZero();
  p.ub.setOnes();
  p.A << 1.0, 1.0;
  p.lA << 3.0;
  DenseQpSolver s(2, 1);
  EXPECT_EQ(s.solve(p).status, QpStatus::kInfeasible);
  EXPECT_TRUE(r2r::test::solve_with_ipopt(p).infeasible);
  EXPECT_GT(s.info().primal_residual, 0.1);  // the returned iterate is reported as infeasible

  // Two contradictory rows, no bounds: z1 + z2 >= 2 and z1 + z2 <= 1.
  QpProblem q = empty_problem(2, 2);
  q.A << 1.0, 1.0, 1.0, 1.0;
  q.lA << 2.0, -kInf;
  q.uA << kInf, 1.0;
  DenseQpSolver s2(2, 2);
  EXPECT_EQ(s2.solve(q).status, QpStatus::kInfeasible);
  EXPECT_TRUE(r2r::test::solve_with_ipopt(q).infeasible);
}

TEST(Qp, DegenerateActiveSetsAgreeWithIpopt) {
  // min (z1-2)^2 + (z2-2)^2 = 1/2 z'(2I)z - 4 z1 - 4 z2 + 8 with z1 <= 1 (twice), z2 <= 1 and
  // z1 + z2 <= 2: four constraints active at the vertex (1, 1) in 2-D (LICQ fails).
  // Objective (constant dropped): 1/2 * 2 * 2 - 8 = -6.
  QpProblem p = empty_problem(2, 4);
  p.H = 2.0 * Eigen::Matrix2d::Identity();
  p.g << -4.0, -4.0;
  p.A << 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  p.uA << 1.0, 1.0, 1.0, 2.0;
  DenseQpSolver s(2, 4);
  const auto& info = s.solve(p);
  ASSERT_EQ(info.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x()(0), 1.0, 1e-12);
  EXPECT_NEAR(s.x()(1), 1.0, 1e-12);
  EXPECT_NEAR(info.objective, -6.0, 1e-12);
  expect_kkt(p, s, 1e-12);
  const auto ref = r2r::test::solve_with_ipopt(p);
  ASSERT_TRUE(ref.solved);
  EXPECT_LE((s.x() - ref.x).lpNorm<Eigen::Infinity>(), 1e-6);

  // The same vertex as bounds plus a duplicate of a bound as a row: z <= 1 and z1 <= 1 again.
  QpProblem b = empty_problem(2, 1);
  b.H = p.H;
  b.g = p.g;
  b.ub.setOnes();
  b.A << 1.0, 0.0;
  b.uA << 1.0;
  DenseQpSolver s3(2, 1);
  ASSERT_EQ(s3.solve(b).status, QpStatus::kSolved);
  EXPECT_NEAR(s3.x()(0), 1.0, 1e-12);
  EXPECT_NEAR(s3.x()(1), 1.0, 1e-12);
  expect_kkt(b, s3, 1e-12);
}

// The R2R condensed QPs of both LMPC variants (paper line, N = 6, H = 9), taken from a state far
// from the reference so that torque bounds (and for lmpc-l1 the slack rows) are active.
TEST(Qp, R2rCondensedQpsAgreeWithIpopt) {
  const r2r::Scenario sc = r2r::paper_tension_step();
  const r2r::LineModel model(sc.line);
  const r2r::Reference ref = sc.reference();
  for (auto variant : {r2r::LmpcVariant::kQuadratic, r2r::LmpcVariant::kL1}) {
    r2r::LmpcSettings st;
    st.variant = variant;
    st.u_min = {-20.0};
    st.u_max = {20.0};
    r2r::LmpcController c(model, sc.dt, st);
    std::vector<r2r::ReferencePoint> pts;
    for (int k = 0; k < c.horizon(); ++k) pts.push_back(ref.at(0.6 + k * sc.dt));  // after the step
    Eigen::VectorXd x = sc.initial_state();  // still at the old set-points: web 3 is 24 N low
    x(0) += 3.0;
    x(7) += 0.002;
    r2r::ControlInput in{0.6, &x, pts};
    const auto& out = c.step(in);
    ASSERT_EQ(out.status, r2r::ControlStatus::kOk);
    const QpProblem& p = c.last_qp();
    const auto& info = c.solver().info();
    EXPECT_GT(info.active_constraints, 0);
    const auto oracle = r2r::test::solve_with_ipopt(p);
    ASSERT_TRUE(oracle.solved) << c.name() << ": Ipopt status " << oracle.status;
    const double scale = 1.0 + oracle.x.lpNorm<Eigen::Infinity>();
    EXPECT_LE((c.solver().x() - oracle.x).lpNorm<Eigen::Infinity>(), 1e-5 * scale) << c.name();
    EXPECT_NEAR(info.objective, oracle.objective, 1e-7 * (1.0 + std::abs(oracle.objective))) << c.name();
    expect_kkt(p, c.solver(), 1e-8);
    if (variant == r2r::LmpcVariant::kL1) {
      // The slacks equal |e| at the optimum: one row of each pair active at least.
      const int nu = model.n() * st.horizon;
      const int active_rows = static_cast<int>((c.solver().y_rows().array() != 0.0).count());
      EXPECT_GE(active_rows, nu);
    }
  }
}
#endif  // R2R_HAVE_IPOPT

TEST(Qp, NonConvexAndInvalidInputAreReported) {
  QpProblem p = empty_problem(2, 0);
  DenseQpSolver s(2, 0);
  p.H = Eigen::Vector2d(1.0, -1.0).asDiagonal();  // indefinite
  EXPECT_EQ(s.solve(p).status, QpStatus::kNonConvex);
  p.H = Eigen::Vector2d(1.0, 0.0).asDiagonal();  // singular (convex, not strictly)
  EXPECT_EQ(s.solve(p).status, QpStatus::kNonConvex);
  p.H = Eigen::Matrix2d::Identity();
  p.H(1, 0) = std::nan("");
  EXPECT_EQ(s.solve(p).status, QpStatus::kInvalidInput);
  p.H = Eigen::Matrix2d::Identity();
  ASSERT_EQ(s.solve(p).status, QpStatus::kSolved);
  p.g(0) = std::nan("");
  EXPECT_EQ(s.solve(p).status, QpStatus::kInvalidInput);
  p.g.setZero();
  p.lb(0) = 1.0;
  p.ub(0) = 0.0;  // lb > ub
  EXPECT_EQ(s.solve(p).status, QpStatus::kInvalidInput);
  p.lb(0) = std::nan("");
  EXPECT_EQ(s.solve(p).status, QpStatus::kInvalidInput);
  // API errors (wrong sizes) throw instead of returning a status.
  Eigen::VectorXd g3 = Eigen::VectorXd::Zero(3), two = Eigen::VectorXd::Zero(2), none(0);
  EXPECT_THROW(s.solve(g3, two, two, none, none), r2r::ConfigError);
  EXPECT_THROW(DenseQpSolver(0, 0), r2r::ConfigError);
  r2r::qp::QpSettings bad;
  bad.max_iter = 0;
  EXPECT_THROW(DenseQpSolver(2, 0, bad), r2r::ConfigError);
}

TEST(Qp, IterationLimitIsReported) {
  // The box example needs two additions; one iteration is not enough.
  const QpProblem p = box_example();
  r2r::qp::QpSettings st;
  st.max_iter = 1;
  DenseQpSolver s(2, 0, st);
  EXPECT_EQ(s.solve(p).status, QpStatus::kMaxIterations);
  EXPECT_EQ(s.info().iterations, 2);  // the limit is detected on the second step
}

TEST(Qp, WarmStartGivesTheSameSolutionAsColdStart) {
  Rng rng{77};
  const int n = 30, m = 10;
  QpProblem p = random_qp(rng, n, m);
  r2r::qp::QpSettings cold_settings;
  cold_settings.warm_start = false;
  DenseQpSolver warm(n, m), cold(n, m, cold_settings);
  ASSERT_EQ(warm.set_hessian(p.H), QpStatus::kSolved);
  ASSERT_EQ(cold.set_hessian(p.H), QpStatus::kSolved);
  warm.set_constraint_matrix(p.A);
  cold.set_constraint_matrix(p.A);
  int warm_it = 0, cold_it = 0;
  for (int k = 0; k < 20; ++k) {
    for (int i = 0; i < n; ++i) p.g(i) += 0.3 * rng.normal();  // a slowly moving problem, like MPC
    ASSERT_EQ(warm.solve(p.g, p.lb, p.ub, p.lA, p.uA).status, QpStatus::kSolved);
    ASSERT_EQ(cold.solve(p.g, p.lb, p.ub, p.lA, p.uA).status, QpStatus::kSolved);
    EXPECT_LE((warm.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-9);
    warm_it += warm.info().iterations;
    cold_it += cold.info().iterations;
  }
  EXPECT_LE(warm_it, cold_it);
}

TEST(Qp, HotStartFromExactAndWrongActiveSets) {
  Rng rng{4242};
  const int n = 20, m = 8;
  const QpProblem p = random_qp(rng, n, m);
  r2r::qp::QpSettings cold_settings;
  cold_settings.warm_start = false;
  DenseQpSolver cold(n, m, cold_settings), hot(n, m);
  ASSERT_EQ(cold.solve(p).status, QpStatus::kSolved);
  ASSERT_GE(cold.info().active_constraints, 2);
  ASSERT_EQ(hot.solve(p).status, QpStatus::kSolved);
  // The exact active set as the hint: nothing left to iterate.
  hot.set_warm_start(cold.active_set());
  ASSERT_EQ(hot.solve(p.g, p.lb, p.ub, p.lA, p.uA).status, QpStatus::kSolved);
  EXPECT_EQ(hot.info().iterations, 0);
  EXPECT_EQ(hot.info().hot_start_installed, cold.info().active_constraints);
  EXPECT_LE((hot.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-10);
  // A wrong hint (every finite lower bound, plus out-of-range codes that must be ignored): the
  // negative multipliers are released and the optimum is the same.
  std::vector<int> wrong = {-3, 1 << 30};
  for (int i = 0; i < n; ++i)
    if (std::isfinite(p.lb(i))) wrong.push_back(2 * i);
  hot.set_warm_start(wrong);
  ASSERT_EQ(hot.solve(p.g, p.lb, p.ub, p.lA, p.uA).status, QpStatus::kSolved);
  EXPECT_GT(hot.info().hot_start_dropped, 0);
  EXPECT_LE((hot.x() - cold.x()).lpNorm<Eigen::Infinity>(), 1e-9);
  expect_kkt(p, hot, 1e-9);
}

}  // namespace
