#pragma once
// A structure-exploiting QP solver for the LMPC's sparse (non-condensed) horizon problem
// (docs/baselines.md, "Sparse path"):
//
//   minimise    1/2 sum_j h_j z_j^2 + g' z                      (h_j > 0: separable Hessian)
//   subject to  Aeq z = beq                                        (sparse equalities)
//               lb <= z <= ub                                      (bounds, may be +-inf)
//               -z_k <= z_j - c_p <= z_k   for pairs p = (j, k)    ("L1 pairs": z_k >= |z_j - c_p|)
//
// Method: Mehrotra's predictor-corrector primal-dual interior-point method. With a separable
// Hessian, bounds and L1 pairs only, the Newton matrix W = H + G' D G is block diagonal (1x1, or
// 2x2 for a pair), so the Newton step reduces to the equality multipliers:
//   (Aeq W^-1 Aeq') dy = rhs,
// an SPD system whose band the caller controls through the row order of Aeq. For the line's
// dynamics ordered line-major (span outer, time inner) its half-bandwidth is 2H + 2 rows, whatever N,
// so each iteration costs O(N H^3) (a banded Cholesky, written here: Eigen has none) instead of the
// O((N H)^3) of a dense factorisation. The band is found from Aeq's pattern (set_equalities).
//
// Bounded work: at most max_iter iterations (deterministic), plus an optional wall-time cap
// (time_limit_s > 0; off by default because it makes the result depend on the machine's speed).
// On either cap the last iterate is returned with status kMaxIterations / kTimeLimit; its bounds
// hold strictly (interior point) but the equalities only approximately.
//
// Warm starts, two kinds:
//  * primal (set_warm_start(z), or the previous solution): z is the initial primal point; slacks
//    and multipliers come from Mehrotra's initial-point heuristic (a few iterations saved at most);
//  * primal-dual (set_shift + warm_start_from_shift(), the MPC case): the previous solution's z, y
//    and inequality multipliers, moved through index maps (the receding horizon's one-step shift),
//    are the initial point; the slacks are recomputed from z (t = G z + d) and every slack and
//    multiplier is pushed back into the interior (t >= warm_push (1 + max |t|), l likewise), so the
//    path starts near the new optimum without starting on the boundary (BM_LmpcPath, N = 100,
//    lmpc-l1: 12.6 iterations per step instead of 21 cold). If a primal-dual warm start
//    does not converge (iteration cap, numerical trouble), the solve is repeated from the cold
//    start (the defined fallback; both counted in iterations, info.warm_fallback set).
#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <chrono>
#include <vector>

#include "r2r/qp.hpp"

namespace r2r::qp {

struct SparseQpSettings {
  int max_iter = 40;           ///< deterministic iteration cap (>= 1)
  double tol = 1e-9;           ///< relative tolerance on the residuals and on the duality gap
  double time_limit_s = 0.0;   ///< wall-time cap [s]; 0 = off (deterministic)
  bool warm_start = true;      ///< start from the previous solution
  double warm_push = 1e-2;     ///< primal-dual warm start: relative interior floor of slacks and multipliers (> 0)
  /// Throws ConfigError naming the field (sparse_qp.<name>) on a bad value.
  void validate() const;
};

struct SparseQpInfo {
  QpStatus status = QpStatus::kUnsolved;
  int iterations = 0;
  int bandwidth = 0;             ///< half-bandwidth of Aeq W^-1 Aeq'
  double objective = 0.0;
  double primal_residual = 0.0;  ///< max(|Aeq z - beq|, bound / pair violation)
  double dual_residual = 0.0;    ///< ||H z + g - Aeq' y - G' lambda||_inf
  double gap = 0.0;              ///< mean complementarity
  double solve_time_s = 0.0;
  bool warm_started = false;     ///< started from a primal-dual (shifted) warm start
  bool warm_fallback = false;    ///< that start failed and the solve was repeated cold
};

using SparseRowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

class SparseQpSolver {
 public:
  struct Pair {
    int value = 0;  ///< j
    int bound = 0;  ///< k (z_k >= |z_j - c|); each variable in at most one pair
  };
  /// n variables, the L1 pairs (structure; their centres c come with each solve). Throws
  /// ConfigError on bad sizes, indices out of range or a variable in two pairs.
  SparseQpSolver(int n, std::vector<Pair> pairs, SparseQpSettings settings = {});

  int n() const { return n_; }
  const SparseQpSettings& settings() const { return settings_; }

  /// Copies the equality matrix (m x n) and finds the band of its normal matrix. Allocates only
  /// when the band or m grows. Clears nothing else.
  void set_equalities(const SparseRowMatrix& Aeq);
  /// Solves with the cached Aeq. h (n, > 0), g (n), beq (m), lb/ub (n), centres (pairs).
  /// Never throws on data (non-finite data or h <= 0 give kInvalidInput); throws ConfigError on
  /// wrong sizes (an API error).
  const SparseQpInfo& solve(const Eigen::Ref<const Eigen::VectorXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                            const Eigen::Ref<const Eigen::VectorXd>& beq, const Eigen::Ref<const Eigen::VectorXd>& lb,
                            const Eigen::Ref<const Eigen::VectorXd>& ub,
                            const Eigen::Ref<const Eigen::VectorXd>& centres);

  const SparseQpInfo& info() const { return info_; }
  const Eigen::VectorXd& x() const { return z_; }
  const Eigen::VectorXd& y_eq() const { return y_; }
  /// Next solve starts from z (size n) instead of the previous solution.
  void set_warm_start(const Eigen::Ref<const Eigen::VectorXd>& z);
  void reset_warm_start() { have_start_ = false; have_dual_start_ = false; have_solution_ = false; }
  /// Index maps of the primal-dual warm start: variable j starts from the last solution's variable
  /// var_src[j], equality row r from row eq_src[r], pair p's multipliers from pair pair_src[p]
  /// (-1: no source, cold value). Sizes n, m, pairs; throws ConfigError otherwise.
  void set_shift(std::vector<int> var_src, std::vector<int> eq_src, std::vector<int> pair_src);
  /// The next solve starts from the last solved solution moved through set_shift's maps (no-op
  /// without a solved solution or maps; then the primal warm start applies).
  void warm_start_from_shift();

 private:
  using Vec = Eigen::Ref<const Eigen::VectorXd>;
  void build_inequalities(const Vec& lb, const Vec& ub, const Vec& c);
  void residuals(const Vec& h, const Vec& g, const Vec& beq);
  bool factor(const Vec& h);
  void newton(const Vec& h, const Eigen::VectorXd& xi, Eigen::VectorXd& dz, Eigen::VectorXd& dy, Eigen::VectorXd& dt,
              Eigen::VectorXd& dl);
  void apply_winv(const Eigen::VectorXd& r, Eigen::VectorXd& out) const;
  double step_to_boundary(const Eigen::VectorXd& v, const Eigen::VectorXd& dv) const;
  bool cold_start(const Vec& h, const Vec& g, const Vec& beq, const Vec& lb, const Vec& ub);
  void warm_point();
  QpStatus iterate(const Vec& h, const Vec& g, const Vec& beq, int max_iter, std::chrono::steady_clock::time_point t0,
                   int& it);
  void keep_solution();

  int n_, m_ = 0, bw_ = 0, mi_ = 0;  // variables, equalities, half-bandwidth, inequality rows
  SparseQpSettings settings_;
  SparseQpInfo info_;
  std::vector<Pair> pairs_;
  std::vector<int> partner_;        // per variable: index of the pair partner or -1
  std::vector<int> pair_row_;       // per pair: its first inequality row (the second follows)
  SparseRowMatrix aeq_;
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> aeq_cols_;
  // Inequality rows: a1 z_i1 + a2 z_i2 + d >= 0 (i2 = -1 for a bound).
  std::vector<int> i1_, i2_;
  std::vector<double> a1_, a2_;
  Eigen::VectorXd d_;
  // Iterate and work vectors.
  Eigen::VectorXd z_, y_, t_, l_, rd_, rp_, ri_, wd_, atdy_, boxc_, inv_d_, inv_o_;
  Eigen::VectorXd dz_, dy_, dt_, dl_, dza_, dya_, dta_, dla_, xi_, r1_, tmp_n_, tmp_m_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> band_;  // m x (bw+1): (i, t) = L(i, i-bw+t)
  Eigen::VectorXd z_start_, col_, inv_l_;  // inv_l_: 1 / L(i, i) of the band factor
  std::vector<int> asm_pos_, asm_var_;  // assembly plan of the normal matrix (set_equalities)
  std::vector<double> asm_coef_;
  bool have_start_ = false;
  // Primal-dual warm start: per variable its lower / upper bound row (-1: none) in this solve;
  // the last solution's z, y and multipliers per variable bound / pair row; the shift maps.
  std::vector<int> lo_row_, hi_row_;
  Eigen::VectorXd sol_z_, sol_y_, sol_llo_, sol_lhi_, sol_lpair_;
  Eigen::VectorXd st_y_, st_llo_, st_lhi_, st_lpair_;
  std::vector<int> var_src_, eq_src_, pair_src_;
  bool have_solution_ = false, have_dual_start_ = false;
};

}  // namespace r2r::qp
