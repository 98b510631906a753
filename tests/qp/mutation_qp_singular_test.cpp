// The dense QP's documented rule for numerically singular Hessians (docs/baselines.md, "non_convex
// (H not positive definite, including numerically singular: min diag L < 1e-7 max diag L)",
// scripts/mutants.txt qp_singular_hessian_accepted): Hessians just on either side of the rule,
// with their Cholesky diagonals derived by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "r2r/qp.hpp"

namespace {

using r2r::qp::DenseQpSolver;
using r2r::qp::QpStatus;

QpStatus hessian_status(const Eigen::Matrix2d& h) {
  DenseQpSolver s(2, 0, {});
  return s.set_hessian(h);
}

TEST(MutationQp, NumericallySingularHessianIsNonConvexByTheDocumentedRule) {
  // diag(1, d): L = diag(1, sqrt d). sqrt(1e-15) = 3.2e-8 < 1e-7: singular; sqrt(1e-12) = 1e-6: fine.
  EXPECT_EQ(hessian_status(Eigen::Vector2d(1.0, 1e-15).asDiagonal()), QpStatus::kNonConvex);
  EXPECT_EQ(hessian_status(Eigen::Vector2d(1.0, 1e-12).asDiagonal()), QpStatus::kSolved);
  // [[1, 1], [1, 1 + d]]: L = [[1, 0], [1, sqrt d]] (positive definite for every d > 0).
  Eigen::Matrix2d h;
  h << 1.0, 1.0, 1.0, 1.0 + 4e-16;  // sqrt(4.4e-16) ~ 2e-8 after rounding 1 + d
  EXPECT_EQ(hessian_status(h), QpStatus::kNonConvex);
  h(1, 1) = 1.0 + 1e-10;  // sqrt(1e-10) = 1e-5
  EXPECT_EQ(hessian_status(h), QpStatus::kSolved);
  // A rejected Hessian solves nothing: the solve reports it instead of returning a point.
  DenseQpSolver s(2, 0, {});
  const Eigen::Matrix2d singular = Eigen::Vector2d(1.0, 1e-15).asDiagonal();
  ASSERT_EQ(s.set_hessian(singular), QpStatus::kNonConvex);
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd g = Eigen::Vector2d(1.0, 1.0), lb = Eigen::VectorXd::Constant(2, -inf),
                        ub = Eigen::VectorXd::Constant(2, inf), none(0);
  EXPECT_EQ(s.solve(g, lb, ub, none, none).status, QpStatus::kNonConvex);
}

}  // namespace
