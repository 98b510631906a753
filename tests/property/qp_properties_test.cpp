// Properties of the QP solvers (include/r2r/qp.hpp dense, include/r2r/sparse_qp.hpp sparse) on
// random feasible strictly convex problems: the returned point is feasible and, with multipliers
// recomputed here from the problem data, satisfies KKT (stationarity, dual sign, complementarity);
// a hot start gives the cold solution; the two solvers agree on the problems both accept.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <vector>

#include "property/property_util.hpp"
#include "qp/sparse_test_problem.hpp"
#include "r2r/qp.hpp"
#include "r2r/sparse_qp.hpp"
#include "util/infinity.hpp"

namespace {

using namespace r2r::prop;  // the generators of property_util.hpp (coin, int_in, uniform, ...)
using r2r::qp::QpProblem;
using r2r::qp::QpStatus;
using r2r::util::kInf;

/// Bounds around a value: [z - a, z + b] with a, b >= 0, each side possibly absent, or an equality.
void bounds_around(double z, double& lo, double& hi) {
  const int kind = int_in(0, 5);
  if (kind == 0) {
    lo = hi = z;  // equality
    return;
  }
  lo = kind == 1 ? -kInf : z - uniform(0.0, 2.0);
  hi = kind == 2 ? kInf : z + uniform(0.0, 2.0);
}

/// A random feasible problem: H = M M' + mu I, constraints consistent with a random point z0.
QpProblem random_dense(int n, int m) {
  QpProblem p;
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = uniform(-1.0, 1.0);
  p.H = M * M.transpose() + uniform(0.05, 1.0) * Eigen::MatrixXd::Identity(n, n);
  p.g.resize(n);
  p.lb.resize(n);
  p.ub.resize(n);
  Eigen::VectorXd z0(n);
  for (int i = 0; i < n; ++i) {
    p.g[i] = uniform(-10.0, 10.0);
    z0[i] = uniform(-3.0, 3.0);
    bounds_around(z0[i], p.lb[i], p.ub[i]);
  }
  p.A.resize(m, n);
  p.lA.resize(m);
  p.uA.resize(m);
  for (int r = 0; r < m; ++r) {
    for (int j = 0; j < n; ++j) p.A(r, j) = coin() ? uniform(-2.0, 2.0) : 0.0;
    p.A(r, int_in(0, n - 1)) = uniform(0.5, 2.0);  // no zero row
    bounds_around(p.A.row(r).dot(z0), p.lA[r], p.uA[r]);
  }
  return p;
}

/// Scale of a multiplier / residual test: 1 + the size of the data.
double kkt_scale(const QpProblem& p, const Eigen::VectorXd& x) {
  return 1.0 + p.g.cwiseAbs().maxCoeff() + (p.H * x).cwiseAbs().maxCoeff();
}

/// KKT of lb <= x <= ub, lA <= A x <= uA at (x, y_bounds, y_rows) in the solver's sign convention
/// (y > 0: the upper side active, y < 0: the lower), every residual computed here from the data.
void assert_kkt(const QpProblem& p, const Eigen::VectorXd& x, const Eigen::VectorXd& yb, const Eigen::VectorXd& yr) {
  const int n = static_cast<int>(x.size()), m = static_cast<int>(p.A.rows());
  const double ftol = 1e-7;
  const double s = kkt_scale(p, x);
  for (int i = 0; i < n; ++i) {
    RC_ASSERT(std::isfinite(x[i]));
    RC_ASSERT(x[i] >= p.lb[i] - ftol * (1.0 + std::abs(p.lb[i])));
    RC_ASSERT(x[i] <= p.ub[i] + ftol * (1.0 + std::abs(p.ub[i])));
    // Dual sign and complementarity: a multiplier only on an active side, with that side's sign.
    if (yb[i] > 1e-9 * s) RC_ASSERT(std::abs(x[i] - p.ub[i]) <= ftol * (1.0 + std::abs(p.ub[i])));
    if (yb[i] < -1e-9 * s) RC_ASSERT(std::abs(x[i] - p.lb[i]) <= ftol * (1.0 + std::abs(p.lb[i])));
  }
  const Eigen::VectorXd ax = p.A * x;
  for (int r = 0; r < m; ++r) {
    const double rn = 1.0 + p.A.row(r).cwiseAbs().sum() * (1.0 + x.cwiseAbs().maxCoeff());
    RC_ASSERT(ax[r] >= p.lA[r] - ftol * rn);
    RC_ASSERT(ax[r] <= p.uA[r] + ftol * rn);
    if (yr[r] > 1e-9 * s) RC_ASSERT(std::abs(ax[r] - p.uA[r]) <= ftol * rn);
    if (yr[r] < -1e-9 * s) RC_ASSERT(std::abs(ax[r] - p.lA[r]) <= ftol * rn);
  }
  // Stationarity: H x + g + y_b + A' y_r = 0.
  const Eigen::VectorXd st = p.H * x + p.g + yb + p.A.transpose() * yr;
  const double ysize = 1.0 + yb.cwiseAbs().maxCoeff() + (m > 0 ? yr.cwiseAbs().maxCoeff() : 0.0);
  RC_ASSERT(st.cwiseAbs().maxCoeff() <= 1e-8 * (s + ysize));
}

double objective(const QpProblem& p, const Eigen::VectorXd& x) { return 0.5 * x.dot(p.H * x) + p.g.dot(x); }

R2R_PROPERTY(PropertyQp, DenseSolutionIsFeasibleAndSatisfiesKkt, 400, ()) {
  const int n = int_in(1, 8), m = int_in(0, 4);
  const QpProblem p = random_dense(n, m);
  r2r::qp::DenseQpSolver s(n, m);
  const auto& info = s.solve(p);
  RC_ASSERT(info.status == QpStatus::kSolved);
  assert_kkt(p, s.x(), s.y_bounds(), s.y_rows());
  RC_ASSERT(std::abs(info.objective - objective(p, s.x())) <= 1e-9 * (1.0 + std::abs(info.objective)));
  // A feasible point nearby (the solution moved along a random direction, projected on the box)
  // that keeps the rows is never better (convexity makes KKT sufficient; this checks it directly).
  if (m == 0) {
    Eigen::VectorXd y = s.x();
    for (int i = 0; i < n; ++i) y[i] = std::clamp(y[i] + uniform(-0.1, 0.1), p.lb[i], p.ub[i]);
    RC_ASSERT(objective(p, y) >= objective(p, s.x()) - 1e-9 * (1.0 + std::abs(objective(p, s.x()))));
  }
}

// Hot start: a second solve after a change of g starts from the first one's active set; it must
// end where a cold solver ends.
R2R_PROPERTY(PropertyQp, DenseHotStartEndsAtTheColdSolution, 300, ()) {
  const int n = int_in(1, 8), m = int_in(0, 4);
  QpProblem p = random_dense(n, m);
  r2r::qp::DenseQpSolver warm(n, m);
  RC_ASSERT(warm.solve(p).status == QpStatus::kSolved);
  for (int i = 0; i < n; ++i) p.g[i] += uniform(-3.0, 3.0);
  RC_ASSERT(warm.solve(p.g, p.lb, p.ub, p.lA, p.uA).status == QpStatus::kSolved);
  r2r::qp::QpSettings cs;
  cs.warm_start = false;
  r2r::qp::DenseQpSolver cold(n, m, cs);
  RC_ASSERT(cold.solve(p).status == QpStatus::kSolved);
  assert_kkt(p, warm.x(), warm.y_bounds(), warm.y_rows());
  const double scale = 1.0 + cold.x().cwiseAbs().maxCoeff();
  RC_ASSERT((warm.x() - cold.x()).cwiseAbs().maxCoeff() <= 1e-7 * scale);
}

// ---- sparse solver ----

using SparseProblem = r2r_test::SparseTestProblem;

/// n_val value variables, n_pairs of them paired with an extra bound variable each (z_k >= |z_j - c|),
/// m equality rows on the value variables (2-3 nonzeros each), all consistent with a point z0.
SparseProblem random_sparse(int n_val, int n_pairs, int m) {
  SparseProblem p;
  p.n = n_val + n_pairs;
  p.h.resize(p.n);
  p.g.resize(p.n);
  p.lb.resize(p.n);
  p.ub.resize(p.n);
  Eigen::VectorXd z0(p.n);
  for (int j = 0; j < n_val; ++j) {
    p.h[j] = uniform(0.1, 10.0);
    p.g[j] = uniform(-10.0, 10.0);
    z0[j] = uniform(-3.0, 3.0);
    const int kind = int_in(0, 3);
    p.lb[j] = kind == 0 ? -kInf : z0[j] - uniform(0.01, 2.0);
    p.ub[j] = kind == 1 ? kInf : z0[j] + uniform(0.01, 2.0);
  }
  p.c.resize(n_pairs);
  for (int q = 0; q < n_pairs; ++q) {
    const int j = q, k = n_val + q;
    p.pairs.push_back({j, k});
    p.c[q] = uniform(-3.0, 3.0);
    p.h[k] = uniform(1e-3, 1.0);
    p.g[k] = uniform(0.1, 5.0);  // the bound variable is pushed down onto |z_j - c|
    z0[k] = std::abs(z0[j] - p.c[q]) + uniform(0.01, 1.0);
    p.lb[k] = coin() ? -kInf : 0.0;
    p.ub[k] = coin() ? kInf : z0[k] + uniform(0.01, 5.0);
  }
  std::vector<Eigen::Triplet<double>> t;
  p.beq.resize(m);
  for (int r = 0; r < m; ++r) {
    const int j0 = std::min(r, n_val - 1);
    double b = 0.0;
    for (int j = std::max(0, j0 - 1); j <= std::min(n_val - 1, j0 + 1); ++j) {
      const double a = j == j0 ? uniform(0.5, 2.0) : uniform(-1.0, 1.0);
      t.emplace_back(r, j, a);
      b += a * z0[j];
    }
    p.beq[r] = b;
  }
  p.aeq.resize(m, p.n);
  p.aeq.setFromTriplets(t.begin(), t.end());
  return p;
}

r2r::qp::SparseQpSettings sparse_settings() {
  r2r::qp::SparseQpSettings st;
  st.max_iter = 200;
  return st;
}

// KKT without pairs, the bound multipliers recovered here: r = h z + g - Aeq' y must be >= 0 where
// z sits on its lower bound, <= 0 on its upper bound and 0 in between.
R2R_PROPERTY(PropertyQp, SparseSolutionIsFeasibleAndSatisfiesKkt, 300, ()) {
  const int n = int_in(1, 10), m = int_in(0, n - 1);
  const SparseProblem p = random_sparse(n, 0, m);
  r2r::qp::SparseQpSolver s(n, {}, sparse_settings());
  s.set_equalities(p.aeq);
  const auto& info = s.solve(p.h, p.g, p.beq, p.lb, p.ub, p.c);
  RC_ASSERT(info.status == QpStatus::kSolved);
  const Eigen::VectorXd& z = s.x();
  const double ftol = 1e-6;
  const Eigen::VectorXd eq = p.aeq * z - p.beq;
  for (int r = 0; r < m; ++r) RC_ASSERT(std::abs(eq[r]) <= ftol * (1.0 + std::abs(p.beq[r])));
  const Eigen::VectorXd r = p.h.cwiseProduct(z) + p.g - p.aeq.transpose() * s.y_eq();
  // An interior point ends with complementarity products lambda t of the order of its gap, not 0:
  // the test is on the products, r_j (z_j - lb_j) for r_j > 0 and -r_j (ub_j - z_j) for r_j < 0
  // (so a multiplier of the wrong sign, or on an absent bound, gives an infinite product); residuals
  // below rs are round-off.
  const double rs = 1e-8 * (1.0 + p.g.cwiseAbs().maxCoeff() + p.h.cwiseProduct(z).cwiseAbs().maxCoeff());
  const double tol_c = 1e-7 * (1.0 + p.g.cwiseAbs().maxCoeff()) * (1.0 + z.cwiseAbs().maxCoeff());
  RC_LOG() << std::setprecision(17) << "z " << z.transpose() << "\nr " << r.transpose() << "\n";
  for (int j = 0; j < n; ++j) {
    RC_ASSERT(std::isfinite(z[j]));
    RC_ASSERT(z[j] >= p.lb[j] - ftol * (1.0 + std::abs(p.lb[j])));
    RC_ASSERT(z[j] <= p.ub[j] + ftol * (1.0 + std::abs(p.ub[j])));
    if (r[j] > rs) RC_ASSERT(r[j] * std::max(0.0, z[j] - p.lb[j]) <= tol_c);
    if (r[j] < -rs) RC_ASSERT(-r[j] * std::max(0.0, p.ub[j] - z[j]) <= tol_c);
  }
}

// Both solvers on the problems both accept (separable H, equalities, bounds, L1 pairs written as
// two rows for the dense one): the same minimiser and objective.
R2R_PROPERTY(PropertyQp, DenseAndSparseSolversAgree, 300, ()) {
  const int nv = int_in(1, 8), np = int_in(0, nv), m = int_in(0, nv - 1);
  const SparseProblem sp = random_sparse(nv, np, m);
  r2r::qp::SparseQpSolver s(sp.n, sp.pairs, sparse_settings());
  s.set_equalities(sp.aeq);
  RC_ASSERT(s.solve(sp.h, sp.g, sp.beq, sp.lb, sp.ub, sp.c).status == QpStatus::kSolved);
  const QpProblem dp = r2r_test::dense_form(sp);
  r2r::qp::DenseQpSolver d(sp.n, static_cast<int>(dp.A.rows()));
  RC_ASSERT(d.solve(dp).status == QpStatus::kSolved);
  assert_kkt(dp, d.x(), d.y_bounds(), d.y_rows());
  const double scale = 1.0 + d.x().cwiseAbs().maxCoeff();
  RC_ASSERT((s.x() - d.x()).cwiseAbs().maxCoeff() <= 1e-5 * scale);
  const double fd = objective(dp, d.x()), fs = objective(dp, s.x());
  RC_ASSERT(std::abs(fd - fs) <= 1e-6 * (1.0 + std::abs(fd)));
  // The pairs hold at the sparse solution: z_k >= |z_j - c|.
  for (int q = 0; q < np; ++q) {
    const auto& pr = sp.pairs[static_cast<std::size_t>(q)];
    RC_ASSERT(s.x()[pr.bound] >= std::abs(s.x()[pr.value] - sp.c[q]) - 1e-6 * scale);
  }
}

}  // namespace
