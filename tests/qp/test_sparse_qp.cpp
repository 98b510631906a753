// Sparse interior-point QP solver (r2r::qp::SparseQpSolver) against the dense active-set solver and
// Ipopt on random banded QPs with bounds and L1 pairs; caps, warm starts and invalid input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "qp/ipopt_qp.hpp"
#include "r2r/error.hpp"
#include "r2r/qp.hpp"
#include "r2r/sparse_qp.hpp"

#include "qp/sparse_test_problem.hpp"
#include "qp/splitmix_rng.hpp"
#include "util/infinity.hpp"

namespace {

using r2r::qp::QpProblem;
using r2r::qp::QpStatus;
using r2r::qp::SparseQpSolver;
using r2r::util::kInf;

using r2r_test::Rng;

// A random feasible banded problem: n variables of which the last np are L1 bounds paired with the
// first np; m equality rows with entries within `band` columns of a moving centre (on the
// non-slack variables), consistent with a point z0 inside the bounds.
using Random = r2r_test::SparseTestProblem;

Random random_problem(Rng& rng, int nv, int np, int m, int band) {
  Random r;
  r.n = nv + np;
  r.h.resize(r.n);
  r.g.resize(r.n);
  r.lb.setConstant(r.n, -kInf);
  r.ub.setConstant(r.n, kInf);
  for (int j = 0; j < r.n; ++j) {
    r.h(j) = j < nv ? 0.1 + rng.uniform() : 1e-3;
    r.g(j) = j < nv ? 3.0 * rng.normal() : 1.0 + 2.0 * rng.uniform();
  }
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(r.n);
  for (int j = 0; j < nv; ++j) {
    if (rng.uniform() < 0.6) {
      r.lb(j) = -0.5 - rng.uniform();
      r.ub(j) = 0.5 + rng.uniform();
    }
    z0(j) = 0.3 * rng.normal();
    z0(j) = std::clamp(z0(j), r.lb(j) + 1e-3, r.ub(j) - 1e-3);
  }
  r.c.resize(np);
  for (int p = 0; p < np; ++p) {
    r.pairs.push_back({p, nv + p});
    r.c(p) = rng.normal();
  }
  std::vector<Eigen::Triplet<double>> tr;
  for (int i = 0; i < m; ++i) {
    const int centre = static_cast<int>(static_cast<double>(i) * nv / m);
    for (int j = std::max(0, centre - band); j <= std::min(nv - 1, centre + band); ++j)
      if (j == centre || rng.uniform() < 0.5) tr.emplace_back(i, j, j == centre ? 2.0 + rng.uniform() : rng.normal());
  }
  r.aeq.resize(m, r.n);
  r.aeq.setFromTriplets(tr.begin(), tr.end());
  r.beq = r.aeq * z0;
  return r;
}

TEST(SparseQp, MatchesDenseActiveSetOnRandomBandedQps) {
  Rng rng{42};
  for (int rep = 0; rep < 30; ++rep) {
    const int nv = 10 + static_cast<int>(rng.uniform() * 50);
    const int np = rep % 3 == 0 ? 0 : static_cast<int>(rng.uniform() * nv);
    const int m = static_cast<int>(rng.uniform() * 0.6 * nv);
    const Random r = random_problem(rng, nv, np, m, 3);
    SparseQpSolver s(r.n, r.pairs);
    s.set_equalities(r.aeq);
    const auto& info = s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
    ASSERT_EQ(info.status, QpStatus::kSolved) << "rep " << rep << " it " << info.iterations;
    r2r::qp::DenseQpSolver d(r.n, m + 2 * np);
    const auto& di = d.solve(r2r_test::dense_form(r));
    ASSERT_EQ(di.status, QpStatus::kSolved) << rep;
    EXPECT_LT((s.x() - d.x()).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + d.x().cwiseAbs().maxCoeff())) << "rep " << rep;
    EXPECT_NEAR(info.objective, di.objective, 1e-7 * (1.0 + std::abs(di.objective))) << rep;
    EXPECT_LT(info.primal_residual, 1e-7);
    EXPECT_LE(info.bandwidth, 2 * 3 * m / std::max(1, nv) + 2 * 3 + 2) << "band found from the pattern";
  }
}

// A stiff Hessian with a zero linear term (an MPC whose state sits near its reference, with
// Bryson-scaled weights): the dual residual's rounding floor, ~eps ||H z||, is far above
// tol (1 + ||g||), so a dual tolerance relative to g alone never converged and the solve ran into
// its iteration cap (the sparse LMPC at N = 100 after a state jump: 40 iterations, then the
// fallback). Relative to the residual's own terms it converges in the usual count, to the dense
// solver's solution.
TEST(SparseQp, StiffHessianWithZeroGradientConverges) {
  Rng rng{11};
  for (int rep = 0; rep < 5; ++rep) {
    Random r = random_problem(rng, 40, 0, 20, 3);
    r.h *= 1e8;
    r.g.setZero();
    SparseQpSolver s(r.n, r.pairs);
    s.set_equalities(r.aeq);
    const auto& info = s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
    ASSERT_EQ(info.status, QpStatus::kSolved) << "rep " << rep << " it " << info.iterations;
    EXPECT_LT(info.iterations, 30) << rep;
    r2r::qp::DenseQpSolver d(r.n, 20);
    const auto& di = d.solve(r2r_test::dense_form(r));
    ASSERT_EQ(di.status, QpStatus::kSolved) << rep;
    EXPECT_LT((s.x() - d.x()).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + d.x().cwiseAbs().maxCoeff())) << "rep " << rep;
  }
}

#ifdef R2R_HAVE_IPOPT
TEST(SparseQp, MatchesIpoptOnRandomBandedQps) {
  Rng rng{7};
  for (int rep = 0; rep < 8; ++rep) {
    const Random r = random_problem(rng, 40, 20, 20, 2);
    SparseQpSolver s(r.n, r.pairs);
    s.set_equalities(r.aeq);
    ASSERT_EQ(s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c).status, QpStatus::kSolved);
    const auto ip = r2r::test::solve_with_ipopt(r2r_test::dense_form(r));
    ASSERT_TRUE(ip.solved);
    EXPECT_LT((s.x() - ip.x).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + ip.x.cwiseAbs().maxCoeff())) << rep;
  }
}
#else
TEST(SparseQp, MatchesIpoptOnRandomBandedQps) { GTEST_SKIP() << "Ipopt not found at configure time"; }
#endif

TEST(SparseQp, IterationCapWarmStartAndTimeCap) {
  Rng rng{3};
  const Random r = random_problem(rng, 60, 30, 30, 3);
  r2r::qp::SparseQpSettings st;
  SparseQpSolver s(r.n, r.pairs, st);
  s.set_equalities(r.aeq);
  const auto cold = s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
  ASSERT_EQ(cold.status, QpStatus::kSolved);
  const Eigen::VectorXd x = s.x();
  // Warm start from the solution: converges, in no more iterations than cold.
  const auto warm = s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
  ASSERT_EQ(warm.status, QpStatus::kSolved);
  EXPECT_LE(warm.iterations, cold.iterations);
  EXPECT_LT((s.x() - x).cwiseAbs().maxCoeff(), 1e-6);
  // Deterministic cap: stops after exactly max_iter iterations, the bounds hold, same x twice.
  st.max_iter = 2;
  SparseQpSolver capped(r.n, r.pairs, st);
  capped.set_equalities(r.aeq);
  capped.reset_warm_start();
  const auto c1 = capped.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
  EXPECT_EQ(c1.status, QpStatus::kMaxIterations);
  EXPECT_EQ(c1.iterations, 2);
  const Eigen::VectorXd x1 = capped.x();
  EXPECT_TRUE(((x1.array() >= r.lb.array() - 1e-12) && (x1.array() <= r.ub.array() + 1e-12)).all());
  capped.reset_warm_start();
  capped.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
  EXPECT_EQ(capped.x(), x1);
  // A wall-time cap too small for one iteration stops with kTimeLimit.
  st.max_iter = 40;
  st.time_limit_s = 1e-9;
  SparseQpSolver timed(r.n, r.pairs, st);
  timed.set_equalities(r.aeq);
  EXPECT_EQ(timed.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c).status, QpStatus::kTimeLimit);
}

// Primal-dual warm start (identity shift) on a sequence of perturbed problems, as in MPC: every
// warm-started solve reaches the cold solve's solution, in fewer iterations in total.
TEST(SparseQp, PrimalDualWarmStartEqualsColdInFewerIterations) {
  Rng rng{11};
  Random r = random_problem(rng, 80, 40, 40, 3);
  const int m = static_cast<int>(r.aeq.rows()), np = static_cast<int>(r.pairs.size());
  std::vector<int> var_src(static_cast<std::size_t>(r.n)), eq_src(static_cast<std::size_t>(m)),
      pair_src(static_cast<std::size_t>(np));
  for (int j = 0; j < r.n; ++j) var_src[static_cast<std::size_t>(j)] = j;
  for (int i = 0; i < m; ++i) eq_src[static_cast<std::size_t>(i)] = i;
  for (int p = 0; p < np; ++p) pair_src[static_cast<std::size_t>(p)] = p;
  r2r::qp::SparseQpSettings cold_settings;
  cold_settings.warm_start = false;
  SparseQpSolver warm(r.n, r.pairs), cold(r.n, r.pairs, cold_settings);
  warm.set_equalities(r.aeq);
  cold.set_equalities(r.aeq);
  EXPECT_THROW(warm.set_shift({0}, eq_src, pair_src), r2r::ConfigError);
  warm.set_shift(var_src, eq_src, pair_src);
  int warm_iters = 0, cold_iters = 0, warm_started = 0;
  const Eigen::VectorXd beq0 = r.beq, c0 = r.c;
  for (int step = 0; step < 8; ++step) {
    // A small change of the data, as between two control steps.
    for (int i = 0; i < m; ++i) r.beq(i) = beq0(i) + 0.05 * rng.normal();
    for (int p = 0; p < np; ++p) r.c(p) = c0(p) + 0.05 * rng.normal();
    warm.warm_start_from_shift();
    const auto w = warm.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
    const auto c = cold.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c);
    ASSERT_EQ(w.status, QpStatus::kSolved) << step;
    ASSERT_EQ(c.status, QpStatus::kSolved) << step;
    EXPECT_FALSE(w.warm_fallback) << step;
    warm_started += w.warm_started;
    EXPECT_EQ(w.warm_started, step > 0) << "the first solve has no solution to shift";
    EXPECT_FALSE(c.warm_started);
    EXPECT_LT((warm.x() - cold.x()).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + cold.x().cwiseAbs().maxCoeff())) << step;
    EXPECT_NEAR(w.objective, c.objective, 1e-7 * (1.0 + std::abs(c.objective))) << step;
    if (step > 0) {
      warm_iters += w.iterations;
      cold_iters += c.iterations;
    }
  }
  EXPECT_EQ(warm_started, 7);
  EXPECT_LT(warm_iters, cold_iters) << "warm " << warm_iters << " vs cold " << cold_iters;
  // reset_warm_start forgets the solution: the next solve starts cold.
  warm.reset_warm_start();
  warm.warm_start_from_shift();
  EXPECT_FALSE(warm.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c).warm_started);
}

TEST(SparseQp, InvalidInputAndApiErrors) {
  Rng rng{5};
  const Random r = random_problem(rng, 20, 5, 8, 2);
  SparseQpSolver s(r.n, r.pairs);
  s.set_equalities(r.aeq);
  Eigen::VectorXd h = r.h;
  h(0) = 0.0;
  EXPECT_EQ(s.solve(h, r.g, r.beq, r.lb, r.ub, r.c).status, QpStatus::kInvalidInput);
  Eigen::VectorXd g = r.g;
  g(1) = std::nan("");
  EXPECT_EQ(s.solve(r.h, g, r.beq, r.lb, r.ub, r.c).status, QpStatus::kInvalidInput);
  Eigen::VectorXd lb = r.lb;
  lb(2) = 1.0;
  Eigen::VectorXd ub = r.ub;
  ub(2) = 0.0;
  EXPECT_EQ(s.solve(r.h, r.g, r.beq, lb, ub, r.c).status, QpStatus::kInvalidInput);
  EXPECT_THROW(s.solve(r.h.head(3), r.g, r.beq, r.lb, r.ub, r.c), r2r::ConfigError);
  EXPECT_THROW(SparseQpSolver(4, {{0, 1}, {1, 2}}), r2r::ConfigError);
  EXPECT_THROW(SparseQpSolver(4, {{0, 4}}), r2r::ConfigError);
  EXPECT_EQ(s.solve(r.h, r.g, r.beq, r.lb, r.ub, r.c).status, QpStatus::kSolved);
}

}  // namespace
