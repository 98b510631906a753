// Dense Goldfarb-Idnani dual active-set QP solver (see include/r2r/qp.hpp).
//
// Notation (Goldfarb & Idnani 1983): constraints are written n_c' z >= b_c with slack
// s_c = n_c' z - b_c. With H = L L' and J = L^-T Q, the first q columns of J span the
// "active" part: J' N = [R; 0] for the active normals N (R upper triangular q x q). For a new
// constraint p with d = J' n_p:  primal step direction z = J2 d2 (J2 = columns q.. of J),
// dual direction r = R^-1 d1. The step t = min(t1 = min_{r_j > 0} u_j / r_j, t2 = -s_p / d2'd2).
#include "r2r/qp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "r2r/error.hpp"
#include "util/clock.hpp"
#include "util/infinity.hpp"

namespace r2r::qp {

namespace {
using util::kInf;
using util::Clock;
using util::seconds_since;
}  // namespace

const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved: return "solved";
    case QpStatus::kInfeasible: return "infeasible";
    case QpStatus::kMaxIterations: return "max_iter";
    case QpStatus::kNonConvex: return "non_convex";
    case QpStatus::kInvalidInput: return "invalid_input";
    case QpStatus::kTimeLimit: return "time_limit";
    case QpStatus::kNumericalError: return "numerical_error";
    case QpStatus::kUnsolved: return "unsolved";
  }
  return "unknown";
}

void QpSettings::validate() const {
  check::at_least("qp.max_iter", static_cast<long>(max_iter), 1L);
  check::positive("qp.feasibility_tol", feasibility_tol);
  check::positive("qp.dependency_tol", dependency_tol);
  check::non_negative("qp.time_limit_s", time_limit_s);
  if (dependency_tol >= 1.0) check::fail("qp.dependency_tol", dependency_tol, "must be < 1");
}

DenseQpSolver::DenseQpSolver(int n, int m, QpSettings settings) : n_(n), m_(m), settings_(settings) {
  check::at_least("qp.n", static_cast<long>(n), 1L);
  check::at_least("qp.m", static_cast<long>(m), 0L);
  settings_.validate();
  H_.setZero(n, n);
  J0_.setZero(n, n);
  J_.setZero(n, n);
  R_.setZero(n, n);
  At_.setZero(n, m);
  row_norm_.setOnes(m);
  x_.setZero(n);
  d_.setZero(n);
  z_.setZero(n);
  r_.setZero(n);
  u_.setZero(n + 1);
  ax_.setZero(m);
  az_.setZero(m);
  tmp_.setZero(n);
  y_bounds_.setZero(n);
  y_rows_.setZero(m);
  g_.setZero(n);
  lb_.setZero(n);
  ub_.setZero(n);
  la_.setZero(m);
  ua_.setZero(m);
  active_.assign(static_cast<size_t>(n) + 1, -1);
  state_.assign(static_cast<size_t>(n + m), 0);
  is_eq_.assign(static_cast<size_t>(n + m), 0);
  prev_active_.reserve(static_cast<size_t>(n));
}

void DenseQpSolver::reset_warm_start() { prev_active_.clear(); }

void DenseQpSolver::set_warm_start(std::span<const int> codes) {
  prev_active_.clear();
  for (int c : codes) {
    if (c < 0 || c >= 2 * (n_ + m_) || static_cast<int>(prev_active_.size()) >= n_) continue;
    prev_active_.push_back(c);
  }
}

QpStatus DenseQpSolver::set_hessian(const Eigen::Ref<const Eigen::MatrixXd>& H) {
  const auto t0 = Clock::now();
  if (H.rows() != n_ || H.cols() != n_)
    check::fail("qp.H rows", static_cast<double>(H.rows()), "must be n x n, n = " + std::to_string(n_));
  reset_warm_start();
  if (!H.allFinite()) {
    hessian_status_ = QpStatus::kInvalidInput;
  } else {
    H_ = H;
    H_.triangularView<Eigen::StrictlyUpper>() = H.transpose();  // symmetrise from the lower triangle
    // Cholesky H = L L' in place (J0_ as work), then J0 = L^-T (upper triangular).
    J0_ = H_;
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(J0_);
    bool ok = llt.info() == Eigen::Success;
    if (ok) {
      // Reject numerically singular H as well: condition estimate from the diagonal of L.
      const auto diag = J0_.diagonal();
      const double dmax = diag.maxCoeff(), dmin = diag.minCoeff();
      ok = dmin > 0.0 && dmin > 1e-7 * dmax;
    }
    if (!ok) {
      hessian_status_ = QpStatus::kNonConvex;
    } else {
      // J0 = L^-T: solve L' J0 = I.
      J_.setIdentity();
      J0_.triangularView<Eigen::Lower>().transpose().solveInPlace(J_);
      J0_ = J_;
      J0_.triangularView<Eigen::StrictlyLower>().setZero();
      hessian_status_ = QpStatus::kSolved;
    }
  }
  info_.setup_time_s = seconds_since(t0);
  return hessian_status_;
}

void DenseQpSolver::set_constraint_matrix(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  if (A.rows() != m_ || A.cols() != n_)
    check::fail("qp.A rows", static_cast<double>(A.rows()),
                "must be m x n = " + std::to_string(m_) + " x " + std::to_string(n_));
  reset_warm_start();
  At_ = A.transpose();
  for (int j = 0; j < m_; ++j) {
    const double nrm = At_.col(j).norm();
    row_norm_(j) = nrm > 0.0 ? nrm : 1.0;
  }
}

double DenseQpSolver::slack(int code) const {
  const int idx = code >> 1;
  const bool upper = code & 1;
  if (idx < n_) return upper ? ub_(idx) - x_(idx) : x_(idx) - lb_(idx);
  const int j = idx - n_;
  return upper ? ua_(j) - ax_(j) : ax_(j) - la_(j);
}

double DenseQpSolver::scaled_tol(int code) const {
  const int idx = code >> 1;
  const bool upper = code & 1;
  if (idx < n_) return settings_.feasibility_tol * (1.0 + std::abs(upper ? ub_(idx) : lb_(idx)));
  const int j = idx - n_;
  return settings_.feasibility_tol * (row_norm_(j) + std::abs(upper ? ua_(j) : la_(j)));
}

// d = J' n_code.
void DenseQpSolver::compute_d(int code) {
  const int idx = code >> 1;
  const double sign = (code & 1) ? -1.0 : 1.0;
  if (idx < n_) {
    d_ = sign * J_.row(idx).transpose();
  } else {
    d_.noalias() = J_.transpose() * At_.col(idx - n_);
    if (sign < 0) d_ = -d_;
  }
}

// Adds the constraint whose d = J' n is in d_ (Goldfarb-Idnani "add"): Givens rotations zero
// d(q+1..n-1) and are applied to the columns of J; R gains the column d(0..q).
void DenseQpSolver::add_active(int code) {
  for (int j = n_ - 1; j >= q_ + 1; --j) {
    const double a = d_(j - 1), b = d_(j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    d_(j - 1) = h;
    d_(j) = 0.0;
    double* cj1 = J_.col(j - 1).data();
    double* cj = J_.col(j).data();
    for (int k = 0; k < n_; ++k) {
      const double t1 = cj1[k], t2 = cj[k];
      cj1[k] = c * t1 + s * t2;
      cj[k] = -s * t1 + c * t2;
    }
  }
  R_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
  active_[static_cast<size_t>(q_)] = code;
  state_[static_cast<size_t>(code >> 1)] = (code & 1) ? 2 : 1;
  ++q_;
}

// Drops the active constraint at position pos; the pending multiplier u(q) moves to u(q-1).
void DenseQpSolver::drop_active(int pos) {
  state_[static_cast<size_t>(active_[static_cast<size_t>(pos)] >> 1)] = 0;
  for (int i = pos; i < q_ - 1; ++i) {
    active_[static_cast<size_t>(i)] = active_[static_cast<size_t>(i + 1)];
    u_(i) = u_(i + 1);
    R_.col(i).head(i + 2) = R_.col(i + 1).head(i + 2);
  }
  u_(q_ - 1) = u_(q_);
  u_(q_) = 0.0;
  --q_;
  // R is now upper Hessenberg in columns pos..q-1: restore it with rotations of rows j, j+1.
  for (int j = pos; j < q_; ++j) {
    const double a = R_(j, j), b = R_(j + 1, j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    R_(j, j) = h;
    R_(j + 1, j) = 0.0;
    for (int k = j + 1; k < q_; ++k) {
      const double t1 = R_(j, k), t2 = R_(j + 1, k);
      R_(j, k) = c * t1 + s * t2;
      R_(j + 1, k) = -s * t1 + c * t2;
    }
    double* cj = J_.col(j).data();
    double* cj1 = J_.col(j + 1).data();
    for (int k = 0; k < n_; ++k) {
      const double t1 = cj[k], t2 = cj1[k];
      cj[k] = c * t1 + s * t2;
      cj1[k] = -s * t1 + c * t2;
    }
  }
}

// Recomputes x and u from the final active set directly (no accumulated path error): with x = J y,
// J'HJ = I and J'N = [R; 0], the KKT system H x - N u = -g, N'x = b gives
//   x = J1 R^-T b - J2 J2' g,   u = R^-1 (R^-T b + J1' g).
// This matters when the unconstrained start is far from the optimum (e.g. the L1 slacks of
// lmpc-l1 start at -q_L1 / eps): the iterates then carry an absolute error of eps_mach * |x_0|.
void DenseQpSolver::polish() {
  const int q = q_, nfree = n_ - q_;
  // b for the active constraints written n'z >= b.
  for (int i = 0; i < q; ++i) {
    const int code = active_[static_cast<size_t>(i)];
    const int idx = code >> 1;
    const bool upper = code & 1;
    double b;
    if (idx < n_) b = upper ? -ub_(idx) : lb_(idx);
    else b = upper ? -ua_(idx - n_) : la_(idx - n_);
    r_(i) = b;
  }
  if (q > 0) R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().transpose().solveInPlace(r_.head(q));  // R^-T b
  d_.tail(nfree).noalias() = J_.rightCols(nfree).transpose() * g_;
  x_.noalias() = -(J_.rightCols(nfree) * d_.tail(nfree));
  if (q > 0) {
    x_.noalias() += J_.leftCols(q) * r_.head(q);
    d_.head(q).noalias() = J_.leftCols(q).transpose() * g_;
    u_.head(q) = r_.head(q) + d_.head(q);
    R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solveInPlace(u_.head(q));
  }
  if (m_ > 0) ax_.noalias() = At_.transpose() * x_;
}

// Hot start: installs the previous active set directly (Givens additions without primal steps),
// computes the exact minimiser on that active set and its multipliers (polish), and releases
// constraints with negative multipliers (most negative first) until the pair is dual feasible.
// That is a valid starting S-pair for the dual method, which then only adds what is still
// violated. Constraints that became unbounded or linearly dependent are skipped.
void DenseQpSolver::hot_start() {
  const double dep2 = settings_.dependency_tol * settings_.dependency_tol;
  for (int code : prev_active_) {
    if (q_ >= n_) break;
    const int idx = code >> 1;
    const bool upper = code & 1;
    if (state_[static_cast<size_t>(idx)] != 0) continue;
    const double bound = idx < n_ ? (upper ? ub_(idx) : lb_(idx)) : (upper ? ua_(idx - n_) : la_(idx - n_));
    if (std::isinf(bound)) continue;
    compute_d(code);
    if (d_.tail(n_ - q_).squaredNorm() <= dep2 * d_.squaredNorm()) continue;
    add_active(code);
    ++info_.hot_start_installed;
  }
  if (q_ == 0) return;
  polish();
  for (;;) {
    int worst = -1;
    double u_min = 0.0;
    for (int k = 0; k < q_; ++k) {
      if (is_eq_[static_cast<size_t>(active_[static_cast<size_t>(k)] >> 1)]) continue;
      if (u_(k) < u_min) u_min = u_(k), worst = k;
    }
    if (worst < 0) break;
    u_(q_) = 0.0;
    drop_active(worst);
    ++info_.hot_start_dropped;
    polish();
  }
}

void DenseQpSolver::finish(QpStatus status) {
  if (status == QpStatus::kSolved) polish();
  info_.status = status;
  info_.active_constraints = q_;
  y_bounds_.setZero();
  y_rows_.setZero();
  for (int i = 0; i < q_; ++i) {
    const int code = active_[static_cast<size_t>(i)];
    const int idx = code >> 1;
    const double y = (code & 1) ? u_(i) : -u_(i);
    if (idx < n_) y_bounds_(idx) = y;
    else y_rows_(idx - n_) = y;
  }
  tmp_.noalias() = H_ * x_;
  info_.objective = 0.5 * x_.dot(tmp_) + g_.dot(x_);
  tmp_ += g_ + y_bounds_;
  if (m_ > 0) tmp_.noalias() += At_ * y_rows_;
  info_.dual_residual = tmp_.lpNorm<Eigen::Infinity>();
  double viol = 0.0;
  for (int i = 0; i < n_; ++i) viol = std::max({viol, lb_(i) - x_(i), x_(i) - ub_(i)});
  for (int j = 0; j < m_; ++j) viol = std::max({viol, (la_(j) - ax_(j)) / row_norm_(j), (ax_(j) - ua_(j)) / row_norm_(j)});
  info_.primal_residual = viol;
  // Warm start for the next solve (only from a finished solve).
  prev_active_.clear();
  if (status == QpStatus::kSolved)
    for (int i = 0; i < q_; ++i) prev_active_.push_back(active_[static_cast<size_t>(i)]);
  for (int i = 0; i < q_; ++i) state_[static_cast<size_t>(active_[static_cast<size_t>(i)] >> 1)] = 0;
}

const QpInfo& DenseQpSolver::solve(const QpProblem& p) {
  const QpStatus hs = set_hessian(p.H);
  if (m_ > 0) set_constraint_matrix(p.A);
  if (hs != QpStatus::kSolved) {
    info_ = QpInfo{.status = hs, .setup_time_s = info_.setup_time_s};
    return info_;
  }
  return solve(p.g, p.lb, p.ub, p.lA, p.uA);
}

const QpInfo& DenseQpSolver::solve(const Eigen::Ref<const Eigen::VectorXd>& g,
                                   const Eigen::Ref<const Eigen::VectorXd>& lb,
                                   const Eigen::Ref<const Eigen::VectorXd>& ub,
                                   const Eigen::Ref<const Eigen::VectorXd>& lA,
                                   const Eigen::Ref<const Eigen::VectorXd>& uA) {
  const auto t0 = Clock::now();
  if (g.size() != n_) check::fail("qp.g size", static_cast<double>(g.size()), "must be n = " + std::to_string(n_));
  if (lb.size() != n_) check::fail("qp.lb size", static_cast<double>(lb.size()), "must be n = " + std::to_string(n_));
  if (ub.size() != n_) check::fail("qp.ub size", static_cast<double>(ub.size()), "must be n = " + std::to_string(n_));
  if (lA.size() != m_) check::fail("qp.lA size", static_cast<double>(lA.size()), "must be m = " + std::to_string(m_));
  if (uA.size() != m_) check::fail("qp.uA size", static_cast<double>(uA.size()), "must be m = " + std::to_string(m_));
  const double setup = info_.setup_time_s;
  info_ = QpInfo{};
  info_.setup_time_s = setup;
  q_ = 0;
  u_.setZero();

  auto fail_early = [&](QpStatus s) -> const QpInfo& {
    info_.status = s;
    info_.solve_time_s = seconds_since(t0);
    return info_;
  };
  if (hessian_status_ != QpStatus::kSolved) return fail_early(hessian_status_ == QpStatus::kUnsolved ? QpStatus::kInvalidInput : hessian_status_);
  if (!g.allFinite()) return fail_early(QpStatus::kInvalidInput);
  // Bounds: NaN, lb = +inf, ub = -inf or lb > ub are invalid input.
  for (int i = 0; i < n_; ++i)
    if (!(lb(i) <= ub(i)) || lb(i) == kInf || ub(i) == -kInf) return fail_early(QpStatus::kInvalidInput);
  for (int j = 0; j < m_; ++j)
    if (!(lA(j) <= uA(j)) || lA(j) == kInf || uA(j) == -kInf) return fail_early(QpStatus::kInvalidInput);
  g_ = g;
  lb_ = lb;
  ub_ = ub;
  la_ = lA;
  ua_ = uA;

  // Unconstrained minimiser x = -H^-1 g = -J0 J0' g (J0 upper triangular).
  tmp_.noalias() = J0_.triangularView<Eigen::Upper>().transpose() * g_;
  x_.noalias() = -(J0_.triangularView<Eigen::Upper>() * tmp_);
  if (m_ > 0) ax_.noalias() = At_.transpose() * x_;
  J_ = J0_;

  for (int idx = 0; idx < n_ + m_; ++idx) {
    const bool eq = idx < n_ ? lb_(idx) == ub_(idx) : la_(idx - n_) == ua_(idx - n_);
    is_eq_[static_cast<size_t>(idx)] = eq;
  }

  const int max_iter = settings_.max_iter;
  const double dep2 = settings_.dependency_tol * settings_.dependency_tol;
  QpStatus status = QpStatus::kSolved;

  // Picks the most violated inactive constraint (equalities first, then preferred, then any);
  // returns its code or -1.
  // Picks the most violated inactive constraint (equalities first); returns its code or -1.
  auto pick = [&]() -> int {
    int best_eq = -1, best_any = -1;
    double v_eq = 0.0, v_any = 0.0;
    auto consider = [&](int code, double s, double scale) {
      if (s >= -scaled_tol(code)) return;
      const double v = s / scale;  // normalised violation (< 0)
      if (is_eq_[static_cast<size_t>(code >> 1)]) {
        if (v < v_eq) best_eq = code, v_eq = v;
      } else if (v < v_any) {
        best_any = code, v_any = v;
      }
    };
    for (int i = 0; i < n_; ++i) {
      if (state_[static_cast<size_t>(i)] != 0) continue;
      if (lb_(i) > -kInf) consider(2 * i, x_(i) - lb_(i), 1.0);
      if (ub_(i) < kInf) consider(2 * i + 1, ub_(i) - x_(i), 1.0);
    }
    for (int j = 0; j < m_; ++j) {
      const int idx = n_ + j;
      if (state_[static_cast<size_t>(idx)] != 0) continue;
      if (la_(j) > -kInf) consider(2 * idx, ax_(j) - la_(j), row_norm_(j));
      if (ua_(j) < kInf) consider(2 * idx + 1, ua_(j) - ax_(j), row_norm_(j));
    }
    return best_eq >= 0 ? best_eq : best_any;
  };

  if (settings_.warm_start && !prev_active_.empty()) hot_start();

  bool done = false;
  while (!done) {
    const int p = pick();
    if (p < 0) break;  // all constraints satisfied: optimal
    const int code = p;  // the violated side (for an equality: the side that is violated)
    u_(q_) = 0.0;
    for (;;) {  // step 2a
      if (++info_.iterations > max_iter) {
        status = QpStatus::kMaxIterations;
        done = true;
        break;
      }
      if (settings_.time_limit_s > 0.0 && seconds_since(t0) > settings_.time_limit_s) {
        status = QpStatus::kTimeLimit;
        done = true;
        break;
      }
      compute_d(code);
      const int nfree = n_ - q_;
      const double d2sq = d_.tail(nfree).squaredNorm();
      const double dsq = d_.squaredNorm();
      const bool dependent = d2sq <= dep2 * dsq;
      if (q_ > 0) {
        r_.head(q_) = d_.head(q_);
        R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>().solveInPlace(r_.head(q_));
      }
      // Dual step length t1: largest step keeping the multipliers of active inequalities >= 0.
      double t1 = kInf;
      int l = -1;
      for (int k = 0; k < q_; ++k) {
        if (is_eq_[static_cast<size_t>(active_[static_cast<size_t>(k)] >> 1)]) continue;
        if (r_(k) > 0.0) {
          const double tk = u_(k) / r_(k);
          if (tk < t1) {
            t1 = tk;
            l = k;
          }
        }
      }
      const double sp = slack(code);
      const double t2 = dependent ? kInf : -sp / d2sq;
      const double t = std::min(t1, t2);
      if (t == kInf) {
        // p cannot be satisfied together with the active constraints: infeasible.
        status = QpStatus::kInfeasible;
        done = true;
        break;
      }
      if (t2 == kInf) {
        // Pure dual step: release active constraint l.
        ++info_.degenerate_steps;
        u_.head(q_) -= t * r_.head(q_);
        u_(q_) += t;
        drop_active(l);
        continue;
      }
      // Primal and dual step.
      z_.noalias() = J_.rightCols(nfree) * d_.tail(nfree);
      x_ += t * z_;
      if (m_ > 0) {
        az_.noalias() = At_.transpose() * z_;
        ax_ += t * az_;
      }
      u_.head(q_) -= t * r_.head(q_);
      u_(q_) += t;
      if (t2 <= t1) {
        // Full step: p becomes active (d_ still holds J' n_p for the current J).
        add_active(code);
        break;
      }
      drop_active(l);  // partial step
    }
  }
  finish(status);
  info_.solve_time_s = seconds_since(t0);
  return info_;
}

}  // namespace r2r::qp
