#pragma once
// The LMPC's horizon QP in sparse (non-condensed) form, ordered line-major, solved by
// qp::SparseQpSolver (docs/baselines.md, "Sparse path"). Internal to r2r_core.
//
// Variables, span by span (i = 0..N-1), time inner (k = 1..H):
//   [T_i,k, v_i,k, du_i,k-1 (, s_i,k for lmpc-l1)]        (deviations from the linearisation point)
// Equality rows in groups g = 0..N of [v_{g-1},k, T_g,k], k = 1..H interleaved:
//   x_k - A x_{k-1} - B du_{k-1} = w_{k-1}   (x_0 = the measured deviation, moved to the right)
// The line couples only neighbouring spans (T_i: T_{i-1}, v_{i-1}, T_i, v_i; v_i: T_i, T_{i+1}, v_i,
// u_i), so the normal matrix of the rows has half-bandwidth 2H + 2 whatever N.
#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "r2r/sparse_qp.hpp"

namespace r2r::detail {

class SparseLmpcQp {
 public:
  /// q: 2N state weights (the cost is sum_k w_k (x_k - xr_k)'Q(x_k - xr_k) + 1/2 du'R du
  /// [+ q_l1 sum_k w_k sum_i |T_i,k - Tr_i,k|]), w_k = 1 except w_H = terminal_weight.
  SparseLmpcQp(int n, int horizon, bool l1, const Eigen::VectorXd& q, const Eigen::VectorXd& r, double terminal_weight,
               double q_l1, double eps_slack, const qp::SparseQpSettings& settings);

  /// New linearisation: A (2N x 2N), B (2N x N). Throws std::logic_error if A or B couple more
  /// than neighbouring spans (the structure this path relies on).
  void linearize(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);

  // Per-step data, filled by the caller before solve().
  Eigen::VectorXd dx0;   ///< 2N: measured deviation x_0 - x_e
  Eigen::MatrixXd w;     ///< 2N x H: affine term w_k, k = 0..H-1
  Eigen::MatrixXd xr;    ///< 2N x H: target deviation at k = 1..H (column k-1)
  Eigen::MatrixXd lb, ub;  ///< N x H: bounds of du_k, k = 0..H-1

  /// Builds g, beq, bounds and centres and solves (warm-started from the shifted previous solution).
  const qp::SparseQpInfo& solve();
  /// du_0..du_{H-1} of the last solve's iterate, stacked k-major (N H).
  void plan_du(Eigen::Ref<Eigen::VectorXd> out) const;
  /// Constant part of the plan cost: sum_k w_k xr_k' Q xr_k.
  double cost_constant() const { return cost_const_; }
  void reset() { solver_.reset_warm_start(); }
  const qp::SparseQpSolver& solver() const { return solver_; }

 private:
  int var(int i, int k, int f) const { return i * h_ * c_ + (k - 1) * c_ + f; }  // k = 1..H
  int n_, h_, c_, nv_, m_;
  bool l1_;
  Eigen::VectorXd q_, r_;
  double wh_, q_l1_, eps_;
  double cost_const_ = 0.0;
  qp::SparseRowMatrix aeq_;
  Eigen::VectorXd hdiag_, g_, beq_, zlb_, zub_, centre_;
  Eigen::MatrixXd a_;  // copy of A for beq's A x_0 term
  Eigen::VectorXd ax0_;
  std::vector<int> row_t_, row_v_;  // equality row of T_i,k / v_i,k (index i H + k - 1)
  qp::SparseQpSolver solver_;
};

}  // namespace r2r::detail
