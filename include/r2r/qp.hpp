#pragma once
// A small dense quadratic-programming solver for the condensed linear-MPC problems of the
// baselines (docs/baselines.md):
//
//   minimise    1/2 z' H z + g' z
//   subject to  lb <= z <= ub,   lA <= A z <= uA          (H symmetric positive definite)
//
// Method: the dual active-set method of Goldfarb and Idnani (1983, Math. Programming 27:1-33),
// with the factorisation J = L^-T Q and the triangular R of the active normals updated by Givens
// rotations. It starts from the unconstrained minimiser and adds violated constraints one at a
// time, keeping the iterate dual feasible, so it ends at the exact optimum of the strictly convex
// QP (or proves infeasibility) in finitely many steps. Box constraints are handled without forming
// their unit normals. The factorisation of H is cached (set_hessian) so that an MPC loop with a
// fixed Hessian pays O(n^2) per added constraint only. Hot start: the previous solution's active
// set (or one given by set_warm_start) is installed directly, its exact minimiser and multipliers
// computed, constraints with negative multipliers released, and the dual method continues from
// that dual-feasible pair; when the active set has not changed no iteration is needed. The final
// point is recomputed from the final active set ("polish") so that no error accumulates along
// the path.
//
// Layout follows OSQP: settings, info (status + iterations + timings) and solution are separate;
// the solve outcome (QpStatus) is kept apart from API errors (wrong dimensions: ConfigError).
// Bounds may be +-infinity; lb == ub (within 0) makes an equality constraint.
#include <Eigen/Dense>
#include <span>
#include <vector>

namespace r2r::qp {

enum class QpStatus {
  kSolved = 0,      ///< optimum found within feasibility_tol
  kInfeasible,      ///< the constraints admit no point (proved by the dual method)
  kMaxIterations,   ///< iteration limit hit; x is the last (dual-feasible, primal-infeasible) iterate
  kNonConvex,       ///< H is not (numerically) positive definite: nothing solved
  kInvalidInput,    ///< non-finite data or lb > ub / lA > uA: nothing solved
  kTimeLimit,       ///< wall-time cap (time_limit_s > 0) hit; x is the last iterate
  kNumericalError,  ///< a factorisation broke down (sparse solver); x is the last iterate
  kUnsolved,        ///< no solve yet
};
const char* to_string(QpStatus s);

struct QpSettings {
  /// Iteration limit; one iteration = one step of the dual method (add, drop or dual-only step).
  int max_iter = 1000;
  /// A constraint counts as violated when its slack is below -feasibility_tol * (1 + |bound|)
  /// (rows: slack divided by the row's norm).
  double feasibility_tol = 1e-9;
  /// Relative test for linear dependence of a new constraint on the active ones:
  /// ||J2' n|| <= dependency_tol * ||J' n||.
  double dependency_tol = 1e-10;
  /// Hot start from the previous solution's active set (see solve()).
  bool warm_start = true;
  /// Wall-time cap [s] checked once per iteration; 0 = off (the default: a time cap makes the
  /// result depend on the machine's speed). On the cap: kTimeLimit with the last iterate.
  double time_limit_s = 0.0;
  /// Throws ConfigError naming the field on a bad value.
  void validate() const;
};

struct QpInfo {
  QpStatus status = QpStatus::kUnsolved;
  int iterations = 0;          ///< steps of the dual method
  int active_constraints = 0;  ///< size of the final active set
  int degenerate_steps = 0;    ///< pure dual steps (new constraint dependent on the active ones)
  int hot_start_installed = 0; ///< constraints of the warm-start set installed before iterating
  int hot_start_dropped = 0;   ///< of those, released again for a negative multiplier
  double objective = 0.0;      ///< 1/2 z'Hz + g'z at the returned z
  double primal_residual = 0.0;  ///< max constraint violation at the returned z
  double dual_residual = 0.0;    ///< ||H z + g + y_bounds + A' y_rows||_inf (KKT stationarity)
  double setup_time_s = 0.0;     ///< last set_hessian()
  double solve_time_s = 0.0;     ///< last solve()
};

/// Plain problem data for the convenience overload and for tests.
struct QpProblem {
  Eigen::MatrixXd H;
  Eigen::VectorXd g, lb, ub;
  Eigen::MatrixXd A;  ///< m x n (m may be 0)
  Eigen::VectorXd lA, uA;
};

class DenseQpSolver {
 public:
  /// n variables, m general constraint rows. Allocates everything; throws ConfigError on n < 1,
  /// m < 0 or bad settings.
  DenseQpSolver(int n, int m, QpSettings settings = {});

  int n() const { return n_; }
  int m() const { return m_; }
  const QpSettings& settings() const { return settings_; }

  /// Copies and factorises H (n x n, symmetric; the lower triangle is used). Returns kSolved on
  /// success, kNonConvex if H is not positive definite, kInvalidInput if it holds NaN/inf. A
  /// later solve() without a successful set_hessian() returns the same status. Clears the warm start.
  QpStatus set_hessian(const Eigen::Ref<const Eigen::MatrixXd>& H);
  /// Copies the constraint matrix A (m x n). Clears the warm start.
  void set_constraint_matrix(const Eigen::Ref<const Eigen::MatrixXd>& A);

  /// Solves with the cached H and A. Allocates nothing and never throws on data; throws
  /// ConfigError on wrong vector sizes (an API error). With m == 0, lA and uA may be empty.
  const QpInfo& solve(const Eigen::Ref<const Eigen::VectorXd>& g,
                      const Eigen::Ref<const Eigen::VectorXd>& lb,
                      const Eigen::Ref<const Eigen::VectorXd>& ub,
                      const Eigen::Ref<const Eigen::VectorXd>& lA,
                      const Eigen::Ref<const Eigen::VectorXd>& uA);
  /// set_hessian + set_constraint_matrix + solve (allocation-free only if sizes match).
  const QpInfo& solve(const QpProblem& p);

  const QpInfo& info() const { return info_; }
  const Eigen::VectorXd& x() const { return x_; }
  /// Multipliers in OSQP's sign convention: > 0 when the upper bound is active, < 0 when the lower
  /// is, 0 when inactive; KKT: H x + g + y_bounds + A' y_rows = 0.
  const Eigen::VectorXd& y_bounds() const { return y_bounds_; }
  const Eigen::VectorXd& y_rows() const { return y_rows_; }
  /// Forgets the previous active set.
  void reset_warm_start();
  /// Active set of the last solve (empty unless it was solved), as codes 2*idx + side: idx < n is
  /// the bound of variable idx, idx >= n the row idx - n; side 0 = lower, 1 = upper.
  const std::vector<int>& active_set() const { return prev_active_; }
  /// Replaces the warm-start hint (codes as in active_set(); invalid codes are ignored; at most n
  /// are kept). Allocation-free.
  void set_warm_start(std::span<const int> codes);

 private:
  // Constraint codes: 2*idx + side, idx < n a bound, idx >= n a row (idx - n); side 0 lower, 1 upper.
  double slack(int code) const;
  double scaled_tol(int code) const;
  void compute_d(int code);
  void add_active(int code);
  void drop_active(int pos);
  void polish();
  void hot_start();
  void finish(QpStatus status);

  int n_ = 0, m_ = 0;
  QpSettings settings_;
  QpInfo info_;
  QpStatus hessian_status_ = QpStatus::kUnsolved;

  Eigen::MatrixXd H_, J0_, J_, R_, At_;  // At_ = A' (n x m): columns are the rows of A
  Eigen::VectorXd row_norm_;
  Eigen::VectorXd x_, d_, z_, r_, u_, ax_, az_, tmp_, y_bounds_, y_rows_;
  Eigen::VectorXd g_, lb_, ub_, la_, ua_;  // copies of the current data
  std::vector<int> active_;    // codes of the active constraints, by position in R
  std::vector<int> state_;     // per idx: 0 inactive, 1 lower active, 2 upper active
  std::vector<char> is_eq_;    // per idx: equality constraint
  std::vector<int> prev_active_;
  int q_ = 0;                  // active-set size
};

}  // namespace r2r::qp
