// Mehrotra predictor-corrector interior-point QP solver with a banded normal-equations step
// (include/r2r/sparse_qp.hpp). Notation: inequality rows G z + d >= 0 with slacks t > 0 and
// multipliers l > 0; Lagrangian 1/2 z'Hz + g'z - y'(Aeq z - beq) - l'(G z + d - t).
// Residuals rd = Hz + g - Aeq'y - G'l, rp = Aeq z - beq, ri = G z + d - t. Newton step for the
// complementarity target xi (l o dt + t o dl = xi):
//   W = H + G' diag(l/t) G,   r1 = -rd + G'((xi - l o ri)/t)
//   (Aeq W^-1 Aeq') dy = -rp - Aeq W^-1 r1,   dz = W^-1 (r1 + Aeq' dy)
//   dt = G dz + ri,   dl = (xi - l o dt)/t.
#include "r2r/sparse_qp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <cstdio>
#include <cstdlib>

#include "r2r/error.hpp"
#include "util/infinity.hpp"
#include "util/clock.hpp"

namespace r2r::qp {

namespace {
using util::kInf;
using util::Clock;
using util::seconds_since;
double inf_norm(const Eigen::VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }
// Short dot product (band rows: length <= bandwidth): four accumulators so that it vectorises
// without reassociation flags, and no call overhead per row.
inline double dot(const double* __restrict a, const double* __restrict b, int len) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  int t = 0;
  for (; t + 4 <= len; t += 4) {
    s0 += a[t] * b[t];
    s1 += a[t + 1] * b[t + 1];
    s2 += a[t + 2] * b[t + 2];
    s3 += a[t + 3] * b[t + 3];
  }
  for (; t < len; ++t) s0 += a[t] * b[t];
  return (s0 + s1) + (s2 + s3);
}
}  // namespace

void SparseQpSettings::validate() const {
  check::at_least("sparse_qp.max_iter", static_cast<long>(max_iter), 1L);
  check::positive("sparse_qp.tol", tol);
  check::non_negative("sparse_qp.time_limit_s", time_limit_s);
  check::positive("sparse_qp.warm_push", warm_push);
}

SparseQpSolver::SparseQpSolver(int n, std::vector<Pair> pairs, SparseQpSettings settings)
    : n_(n), settings_(settings), pairs_(std::move(pairs)) {
  check::at_least("sparse_qp.n", static_cast<long>(n), 1L);
  settings_.validate();
  partner_.assign(static_cast<std::size_t>(n), -1);
  pair_row_.assign(pairs_.size(), 0);
  aeq_.resize(0, n);
  aeq_cols_.resize(0, n);
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const int j = pairs_[p].value, k = pairs_[p].bound;
    if (j < 0 || j >= n || k < 0 || k >= n || j == k)
      throw ConfigError("sparse_qp.pairs[" + std::to_string(p + 1) + "]: indices must be distinct and in [0, n)");
    if (partner_[static_cast<std::size_t>(j)] >= 0 || partner_[static_cast<std::size_t>(k)] >= 0)
      throw ConfigError("sparse_qp.pairs[" + std::to_string(p + 1) + "]: a variable may be in one pair only");
    partner_[static_cast<std::size_t>(j)] = k;
    partner_[static_cast<std::size_t>(k)] = j;
  }
  const std::size_t max_rows = 2 * static_cast<std::size_t>(n) + 2 * pairs_.size();
  i1_.reserve(max_rows);
  i2_.reserve(max_rows);
  a1_.reserve(max_rows);
  a2_.reserve(max_rows);
  d_.resize(static_cast<Eigen::Index>(max_rows));
  for (Eigen::VectorXd* v : {&z_, &rd_, &wd_, &atdy_, &boxc_, &inv_d_, &inv_o_, &dz_, &dza_, &r1_, &tmp_n_, &z_start_})
    v->setZero(n);
  for (Eigen::VectorXd* v : {&t_, &l_, &ri_, &dt_, &dl_, &dta_, &dla_, &xi_})
    v->setZero(static_cast<Eigen::Index>(max_rows));
}

void SparseQpSolver::set_equalities(const SparseRowMatrix& Aeq) {
  if (Aeq.cols() != n_)
    throw ConfigError("sparse_qp.Aeq: has " + std::to_string(Aeq.cols()) + " columns, must have n = " + std::to_string(n_));
  aeq_ = Aeq;
  aeq_.makeCompressed();
  aeq_cols_ = aeq_;
  aeq_cols_.makeCompressed();
  m_ = static_cast<int>(aeq_.rows());
  // Half-bandwidth of Aeq W^-1 Aeq': rows sharing a column, or a pair's two columns.
  int bw = 0;
  auto col_range = [&](int j, int& lo, int& hi) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(aeq_cols_, j); it; ++it) {
      lo = std::min(lo, static_cast<int>(it.row()));
      hi = std::max(hi, static_cast<int>(it.row()));
    }
  };
  for (int j = 0; j < n_; ++j) {
    int lo = m_, hi = -1;
    col_range(j, lo, hi);
    const int k = partner_[static_cast<std::size_t>(j)];
    if (k >= 0) col_range(k, lo, hi);
    if (hi >= lo) bw = std::max(bw, hi - lo);
  }
  bw_ = bw;
  if (band_.rows() < m_ || band_.cols() != bw_ + 1) band_.setZero(std::max<Eigen::Index>(m_, band_.rows()), bw_ + 1);
  // Assembly plan of S = Aeq W^-1 Aeq' (W^-1: diagonal inv_d plus a pair's off-diagonal inv_o):
  // S(r, q) += a_rj a_qj inv_d(j) for rows r >= q of column j, and for a pair (j, k), j < k,
  // a_rj a_qk inv_o(j) on (max, min) (twice on the diagonal). var >= 0: inv_d(var); < 0: inv_o(-var-1).
  asm_pos_.clear();
  asm_var_.clear();
  asm_coef_.clear();
  const int stride = static_cast<int>(band_.cols());
  auto plan = [&](int r, int q, int v, double c) {
    asm_pos_.push_back(r * stride + (q - r + bw_));
    asm_var_.push_back(v);
    asm_coef_.push_back(c);
  };
  using ColIt = Eigen::SparseMatrix<double, Eigen::ColMajor, int>::InnerIterator;
  for (int j = 0; j < n_; ++j) {
    for (ColIt a(aeq_cols_, j); a; ++a)
      for (ColIt b(aeq_cols_, j); b && b.row() <= a.row(); ++b)
        plan(static_cast<int>(a.row()), static_cast<int>(b.row()), j, a.value() * b.value());
    const int k = partner_[static_cast<std::size_t>(j)];
    if (k > j)
      for (ColIt a(aeq_cols_, j); a; ++a)
        for (ColIt b(aeq_cols_, k); b; ++b) {
          const int r = static_cast<int>(a.row()), q = static_cast<int>(b.row());
          const double v = a.value() * b.value();
          if (r == q) plan(r, q, -j - 1, 2.0 * v); else plan(std::max(r, q), std::min(r, q), -j - 1, v);
        }
  }
  if (y_.size() != m_) {
    y_.setZero(m_);
    for (Eigen::VectorXd* v : {&rp_, &dy_, &dya_, &tmp_m_}) v->setZero(m_);
  }
  info_.bandwidth = bw_;
}

void SparseQpSolver::set_warm_start(const Eigen::Ref<const Eigen::VectorXd>& z) {
  if (z.size() != n_) throw ConfigError("sparse_qp.warm_start: size " + std::to_string(z.size()) + " != n");
  z_start_ = z;
  have_start_ = z_start_.allFinite();
}

void SparseQpSolver::build_inequalities(const Vec& lb, const Vec& ub, const Vec& c) {
  i1_.clear();
  i2_.clear();
  a1_.clear();
  a2_.clear();
  int r = 0;
  lo_row_.assign(static_cast<std::size_t>(n_), -1);
  hi_row_.assign(static_cast<std::size_t>(n_), -1);
  auto add = [&](int j, double aj, int k, double ak, double d) {
    i1_.push_back(j);
    a1_.push_back(aj);
    i2_.push_back(k);
    a2_.push_back(ak);
    d_(r++) = d;
  };
  for (int j = 0; j < n_; ++j) {
    const auto q = static_cast<std::size_t>(j);
    if (lb(j) > -kInf) lo_row_[q] = r, add(j, 1.0, -1, 0.0, -lb(j));   // z_j - lb_j >= 0
    if (ub(j) < kInf) hi_row_[q] = r, add(j, -1.0, -1, 0.0, ub(j));    // ub_j - z_j >= 0
  }
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const int j = pairs_[p].value, k = pairs_[p].bound;
    const double cp = c(static_cast<Eigen::Index>(p));
    pair_row_[p] = r;
    add(k, 1.0, j, -1.0, cp);   // z_k - (z_j - c) >= 0
    add(k, 1.0, j, 1.0, -cp);   // z_k + (z_j - c) >= 0
  }
  mi_ = r;
}

// rd, rp, ri at the current iterate.
void SparseQpSolver::residuals(const Vec& h, const Vec& g, const Vec& beq) {
  rd_ = h.cwiseProduct(z_) + g;
  rd_.noalias() -= aeq_.transpose() * y_;
  rp_.noalias() = aeq_ * z_;
  rp_ -= beq;
  for (int i = 0; i < mi_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double gz = a1_[k] * z_(i1_[k]) + d_(i);
    rd_(i1_[k]) -= a1_[k] * l_(i);
    if (i2_[k] >= 0) {
      gz += a2_[k] * z_(i2_[k]);
      rd_(i2_[k]) -= a2_[k] * l_(i);
    }
    ri_(i) = gz - t_(i);
  }
}

// W = H + G' diag(l/t) G (block diagonal), its inverse, and the banded Cholesky of Aeq W^-1 Aeq'.
bool SparseQpSolver::factor(const Vec& h) {
  // Single-variable rows (bounds) go into the diagonal; the two rows of a pair are kept apart and
  // the 2x2 block is inverted as W = G'(G^-T Hb G^-1 + D)G, which stays accurate when both
  // multipliers are large (forming Hb + G'DG directly cancels catastrophically).
  wd_ = h;
  for (int i = 0; i < mi_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (i2_[k] < 0) wd_(i1_[k]) += l_(i) / t_(i) * a1_[k] * a1_[k];
  }
  for (int j = 0; j < n_; ++j) {
    inv_d_(j) = 1.0 / wd_(j);
    inv_o_(j) = 0.0;
  }
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const int j = pairs_[p].value, k = pairs_[p].bound;
    const int r1 = pair_row_[p], r2 = r1 + 1;
    const auto q1 = static_cast<std::size_t>(r1), q2 = static_cast<std::size_t>(r2);
    // G: rows r1, r2; columns (j, k). Rows store (i1 = k, a1), (i2 = j, a2).
    Eigen::Matrix2d G;
    G << a2_[q1], a1_[q1], a2_[q2], a1_[q2];
    const Eigen::Matrix2d Gi = G.inverse();
    Eigen::Matrix2d M = Gi.transpose() * Eigen::Vector2d(wd_(j), wd_(k)).asDiagonal() * Gi;
    M(0, 0) += l_(r1) / t_(r1);
    M(1, 1) += l_(r2) / t_(r2);
    const double det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    if (!(det > 0.0) || !std::isfinite(det)) return false;
    Eigen::Matrix2d Mi;
    Mi << M(1, 1) / det, -M(0, 1) / det, -M(1, 0) / det, M(0, 0) / det;
    const Eigen::Matrix2d Wi = Gi * Mi * Gi.transpose();
    inv_d_(j) = Wi(0, 0);
    inv_d_(k) = Wi(1, 1);
    inv_o_(j) = inv_o_(k) = 0.5 * (Wi(0, 1) + Wi(1, 0));
  }
  if (m_ == 0) return true;
  const int bw = bw_;
  auto band = band_.topRows(m_);
  band.setZero();
  // S = Aeq W^-1 Aeq' from the assembly plan of set_equalities: entry e adds coef_e * winv(var_e)
  // to band position pos_e (a flat loop instead of nested sparse iterators).
  double* bd = band_.data();
  const double* wdiag = inv_d_.data();
  const double* woff = inv_o_.data();
  for (std::size_t e = 0, ne = asm_pos_.size(); e < ne; ++e) {
    const int v = asm_var_[e];
    bd[asm_pos_[e]] += asm_coef_[e] * (v >= 0 ? wdiag[v] : woff[-v - 1]);
  }
  double dmax = 0.0;
  for (int i = 0; i < m_; ++i) dmax = std::max(dmax, band(i, bw));
  const double reg = 1e-14 * (1.0 + dmax);
  // In-place banded Cholesky, right-looking: column j of L, then a rank-1 update of the trailing
  // bw x bw triangle, row by row (each row update is a contiguous axpy that vectorises).
  if (col_.size() < bw + 1) col_.setZero(bw + 1);
  if (inv_l_.size() < m_) inv_l_.setZero(m_);
  double* col = col_.data();
  for (int j = 0; j < m_; ++j) {
    double d = band(j, bw) + reg;
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d), inv = 1.0 / ljj;
    band(j, bw) = ljj;
    inv_l_(j) = inv;
    const int hi = std::min(m_ - 1, j + bw);
    const int len = hi - j;
    for (int i = j + 1; i <= hi; ++i) col[i - j - 1] = band(i, j - i + bw) *= inv;
    for (int i = j + 1; i <= hi; ++i) {
      const double lij = col[i - j - 1];
      double* __restrict row = &band(i, j + 1 - i + bw);
      const int cnt = i - j;  // k = j+1..i
      for (int t = 0; t < cnt; ++t) row[t] -= lij * col[t];
    }
    (void)len;
  }
  return true;
}

void SparseQpSolver::apply_winv(const Eigen::VectorXd& r, Eigen::VectorXd& out) const {
  for (int j = 0; j < n_; ++j) {
    const int k = partner_[static_cast<std::size_t>(j)];
    out(j) = inv_d_(j) * r(j) + (k >= 0 ? inv_o_(j) * r(k) : 0.0);
  }
}

void SparseQpSolver::newton(const Vec& h, const Eigen::VectorXd& xi, Eigen::VectorXd& dz, Eigen::VectorXd& dy,
                            Eigen::VectorXd& dt, Eigen::VectorXd& dl) {
  // r1 = -rd + G'((xi - l o ri)/t)
  r1_ = -rd_;
  for (int i = 0; i < mi_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double w = (xi(i) - l_(i) * ri_(i)) / t_(i);
    r1_(i1_[k]) += a1_[k] * w;
    if (i2_[k] >= 0) r1_(i2_[k]) += a2_[k] * w;
  }
  apply_winv(r1_, tmp_n_);
  if (m_ > 0) {
    dy.noalias() = aeq_ * tmp_n_;
    dy = -rp_ - dy;
    // Solve L L' dy = rhs in the band.
    const int bw = bw_;
    const auto band = band_.topRows(m_);
    for (int i = 0; i < m_; ++i) {
      const int k0 = std::max(0, i - bw);
      double s = dy(i);
      if (i > k0) s -= dot(&band(i, k0 - i + bw), dy.data() + k0, i - k0);
      dy(i) = s * inv_l_(i);  // the reciprocal from factor(): no division on the solve's critical path
    }
    // L' dy = s, column-oriented: once dy(i) is known, subtract it from the rows it couples to
    // (row i of L is contiguous in the band; the row-oriented form walks L with a stride of bw + 1).
    for (int i = m_ - 1; i >= 0; --i) {
      const double di = dy(i) * inv_l_(i);
      dy(i) = di;
      const int k0 = std::max(0, i - bw);
      const double* __restrict li = &band(i, k0 - i + bw);
      double* __restrict yk = dy.data() + k0;
      for (int t = 0, cnt = i - k0; t < cnt; ++t) yk[t] -= li[t] * di;
    }
    atdy_.noalias() = aeq_.transpose() * dy;
    r1_ += atdy_;
  } else {
    atdy_.setZero();
  }
  apply_winv(r1_, dz);
  boxc_.setZero();
  for (int i = 0; i < mi_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double gdz = a1_[k] * dz(i1_[k]);
    if (i2_[k] >= 0) gdz += a2_[k] * dz(i2_[k]);
    dt(i) = gdz + ri_(i);
    dl(i) = (xi(i) - l_(i) * dt(i)) / t_(i);
    if (i2_[k] < 0) boxc_(i1_[k]) += a1_[k] * dl(i);
  }
  // A pair's multiplier steps from its two stationarity rows instead (G' dl = h dz + rd - Aeq'dy
  // - bound terms): (xi - l dt)/t amplifies the rounding error of dt by l/t near the optimum.
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const int j = pairs_[p].value, k = pairs_[p].bound;
    const int r1 = pair_row_[p];
    const auto q1 = static_cast<std::size_t>(r1), q2 = q1 + 1;
    Eigen::Matrix2d G;
    G << a2_[q1], a1_[q1], a2_[q2], a1_[q2];
    const Eigen::Vector2d rhs(h(j) * dz(j) + rd_(j) - atdy_(j) - boxc_(j), h(k) * dz(k) + rd_(k) - atdy_(k) - boxc_(k));
    const Eigen::Vector2d d = G.transpose().inverse() * rhs;
    dl(r1) = d(0);
    dl(r1 + 1) = d(1);
  }
}

double SparseQpSolver::step_to_boundary(const Eigen::VectorXd& v, const Eigen::VectorXd& dv) const {
  double a = 1.0;
  for (int i = 0; i < mi_; ++i)
    if (dv(i) < 0.0) a = std::min(a, -v(i) / dv(i));
  return a;
}

// Mehrotra's initial point: z from the primal warm start (or 0), one affine step from t = l = 1
// and y = 0, then t, l = max(1, |affine estimate|).
bool SparseQpSolver::cold_start(const Vec& h, const Vec& g, const Vec& beq, const Vec& lb, const Vec& ub) {
  const int mi = mi_;
  if (settings_.warm_start && have_start_) z_ = z_start_.cwiseMax(lb).cwiseMin(ub); else z_.setZero();
  y_.setZero();
  t_.head(mi).setOnes();
  l_.head(mi).setOnes();
  residuals(h, g, beq);
  if (!factor(h)) return false;
  for (int i = 0; i < mi; ++i) xi_(i) = -t_(i) * l_(i);
  newton(h, xi_, dza_, dya_, dta_, dla_);
  y_ += dya_;
  for (int i = 0; i < mi; ++i) {
    t_(i) = std::max(1.0, std::abs(t_(i) + dta_(i)));
    l_(i) = std::max(1.0, std::abs(l_(i) + dla_(i)));
  }
  return true;
}

// Predictor-corrector iterations from the current (t, l > 0) iterate until converged or capped.
QpStatus SparseQpSolver::iterate(const Vec& h, const Vec& g, const Vec& beq, int max_iter, Clock::time_point t0,
                                 int& it) {
  const int mi = mi_;
  auto ti = t_.head(mi);
  auto li = l_.head(mi);
  const double g_norm = inf_norm(g), b_norm = inf_norm(beq), d_norm = mi ? d_.head(mi).cwiseAbs().maxCoeff() : 0.0;
  const double tol = settings_.tol;
  for (it = 0;; ++it) {
    residuals(h, g, beq);
    const double mu = mi ? ti.dot(li) / mi : 0.0;
    const double obj = 0.5 * z_.dot(h.cwiseProduct(z_)) + g.dot(z_);
    // The dual residual relative to its largest terms, not only to g: with a small g (a state near
    // the reference) and a stiff H its rounding floor, ~eps ||H z||, lies above tol (1 + ||g||),
    // and the solve used to run into the iteration cap at a residual of ~1.5e-9 (docs/scaling.md).
    const double rd_scale = std::max(g_norm, h.cwiseProduct(z_).cwiseAbs().maxCoeff());  // no temporary vector
    const bool converged = inf_norm(rd_) <= tol * (1.0 + rd_scale) && inf_norm(rp_) <= tol * (1.0 + b_norm) &&
                           (mi == 0 || ri_.head(mi).cwiseAbs().maxCoeff() <= tol * (1.0 + d_norm)) &&
                           mu * mi <= tol * (1.0 + std::abs(obj));
    info_.objective = obj;
    info_.gap = mu;
    if (converged) return QpStatus::kSolved;
    if (it >= max_iter) return QpStatus::kMaxIterations;
    if (settings_.time_limit_s > 0.0 && seconds_since(t0) > settings_.time_limit_s) return QpStatus::kTimeLimit;
    if (!factor(h)) return QpStatus::kNumericalError;
    // Predictor (affine scaling).
    for (int i = 0; i < mi; ++i) xi_(i) = -t_(i) * l_(i);
    newton(h, xi_, dza_, dya_, dta_, dla_);
    double alpha = std::min(step_to_boundary(t_, dta_), step_to_boundary(l_, dla_));
    double mu_aff = 0.0;
    for (int i = 0; i < mi; ++i) mu_aff += (t_(i) + alpha * dta_(i)) * (l_(i) + alpha * dla_(i));
    mu_aff = mi ? mu_aff / mi : 0.0;
    const double sigma = mu > 0.0 ? std::pow(mu_aff / mu, 3) : 0.0;
    // Corrector.
    for (int i = 0; i < mi; ++i) xi_(i) = -t_(i) * l_(i) - dta_(i) * dla_(i) + sigma * mu;
    newton(h, xi_, dz_, dy_, dt_, dl_);
    alpha = std::min(1.0, 0.995 * std::min(step_to_boundary(t_, dt_), step_to_boundary(l_, dl_)));
    if (mi == 0) alpha = 1.0;
    z_ += alpha * dz_;
    y_ += alpha * dy_;
    ti += alpha * dt_.head(mi);
    li += alpha * dl_.head(mi);
    if (!z_.allFinite() || !y_.allFinite()) return QpStatus::kNumericalError;
  }
}

const SparseQpInfo& SparseQpSolver::solve(const Eigen::Ref<const Eigen::VectorXd>& h_in,
                                          const Eigen::Ref<const Eigen::VectorXd>& g_in,
                                          const Eigen::Ref<const Eigen::VectorXd>& beq_in,
                                          const Eigen::Ref<const Eigen::VectorXd>& lb_in,
                                          const Eigen::Ref<const Eigen::VectorXd>& ub_in,
                                          const Eigen::Ref<const Eigen::VectorXd>& c_in) {
  const auto t0 = Clock::now();
  if (h_in.size() != n_ || g_in.size() != n_ || lb_in.size() != n_ || ub_in.size() != n_ || beq_in.size() != m_ ||
      c_in.size() != static_cast<Eigen::Index>(pairs_.size()))
    throw ConfigError("sparse_qp.solve: wrong vector sizes (n = " + std::to_string(n_) + ", m = " + std::to_string(m_) +
                      ", pairs = " + std::to_string(pairs_.size()) + ")");
  info_ = SparseQpInfo{};
  info_.bandwidth = bw_;
  const auto &h = h_in, &g = g_in, &beq = beq_in, &lb = lb_in, &ub = ub_in, &c = c_in;
  const bool dual_start = settings_.warm_start && have_dual_start_;
  have_dual_start_ = false;  // consumed by this solve
  have_solution_ = false;    // set again if this solve succeeds
  bool ok = h.allFinite() && (h.array() > 0.0).all() && g.allFinite() && beq.allFinite() && c.allFinite() &&
            !lb.hasNaN() && !ub.hasNaN() && (lb.array() <= ub.array()).all() && (lb.array() < kInf).all() &&
            (ub.array() > -kInf).all();
  if (!ok) {
    info_.status = QpStatus::kInvalidInput;
    info_.solve_time_s = seconds_since(t0);
    return info_;
  }
  build_inequalities(lb, ub, c);
  QpStatus status = QpStatus::kNumericalError;
  int it = 0, total = 0;
  if (dual_start) {
    info_.warm_started = true;
    warm_point();
    status = iterate(h, g, beq, settings_.max_iter, t0, it);
    total += it;
    if (status == QpStatus::kMaxIterations || status == QpStatus::kNumericalError) info_.warm_fallback = true;
  }
  if (!dual_start || info_.warm_fallback) {
    if (cold_start(h, g, beq, lb, ub)) {
      status = iterate(h, g, beq, settings_.max_iter, t0, it);
      total += it;
    } else {
      status = QpStatus::kNumericalError;
    }
  }
  info_.status = status;
  info_.iterations = total;
  // Primal residual from z itself (equalities, bounds, pairs).
  const int mi = mi_;
  double pr = inf_norm(rp_);
  for (int i = 0; i < mi; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double gz = a1_[k] * z_(i1_[k]) + d_(i);
    if (i2_[k] >= 0) gz += a2_[k] * z_(i2_[k]);
    pr = std::max(pr, -gz);
  }
  info_.primal_residual = pr;
  info_.dual_residual = inf_norm(rd_);
  if (status == QpStatus::kSolved) keep_solution();
  info_.solve_time_s = seconds_since(t0);
  return info_;
}

}  // namespace r2r::qp
