// Sparse LMPC horizon QP (src/core/mpc/lmpc_sparse.hpp).
#include "mpc/lmpc_sparse.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <vector>
#include "util/infinity.hpp"

namespace r2r::detail {

namespace {
using util::kInf;

std::vector<qp::SparseQpSolver::Pair> make_pairs(int n, int h, bool l1) {
  std::vector<qp::SparseQpSolver::Pair> p;
  if (!l1) return p;
  for (int i = 0; i < n; ++i)
    for (int k = 1; k <= h; ++k) p.push_back({i * h * 4 + (k - 1) * 4 + 0, i * h * 4 + (k - 1) * 4 + 3});
  return p;
}
}  // namespace

SparseLmpcQp::SparseLmpcQp(int n, int horizon, bool l1, const Eigen::VectorXd& q, const Eigen::VectorXd& r,
                           double terminal_weight, double q_l1, double eps_slack, const qp::SparseQpSettings& settings)
    : n_(n),
      h_(horizon),
      c_(l1 ? 4 : 3),
      nv_(n * horizon * (l1 ? 4 : 3)),
      m_(2 * n * horizon),
      l1_(l1),
      q_(q),
      r_(r),
      wh_(terminal_weight),
      q_l1_(q_l1),
      eps_(eps_slack),
      solver_(n * horizon * (l1 ? 4 : 3), make_pairs(n, horizon, l1), settings) {
  const int nx = 2 * n;
  dx0.setZero(nx);
  w.setZero(nx, h_);
  xr.setZero(nx, h_);
  lb.setConstant(n, h_, -kInf);
  ub.setConstant(n, h_, kInf);
  hdiag_.setZero(nv_);
  g_.setZero(nv_);
  beq_.setZero(m_);
  zlb_.setConstant(nv_, -kInf);
  zub_.setConstant(nv_, kInf);
  centre_.setZero(l1 ? n * h_ : 0);
  a_.setZero(nx, nx);
  ax0_.setZero(nx);
  // Row order: groups g = 0..N of [v_{g-1},k, T_g,k] interleaved in k (the rows a state variable
  // touches then lie within two neighbouring groups: half-bandwidth 2H + 2).
  row_t_.assign(static_cast<std::size_t>(n * h_), 0);
  row_v_.assign(static_cast<std::size_t>(n * h_), 0);
  int next = 0;
  for (int g = 0; g <= n; ++g)
    for (int k = 1; k <= h_; ++k) {
      if (g >= 1) row_v_[static_cast<std::size_t>((g - 1) * h_ + k - 1)] = next++;
      if (g < n) row_t_[static_cast<std::size_t>(g * h_ + k - 1)] = next++;
    }
  for (int i = 0; i < n; ++i)
    for (int k = 1; k <= h_; ++k) {
      const double wk = k == h_ ? wh_ : 1.0;
      hdiag_(var(i, k, 0)) = 2.0 * wk * q_(i);
      hdiag_(var(i, k, 1)) = 2.0 * wk * q_(n + i);
      hdiag_(var(i, k, 2)) = r_(i);
      if (l1_) hdiag_(var(i, k, 3)) = eps_;
    }
}

void SparseLmpcQp::linearize(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  const int n = n_, H = h_;
  // Structure check: T_i row may touch T_{i-1}, T_i, v_{i-1}, v_i; v_i row T_i, T_{i+1}, v_i; B only v_i <- u_i.
  double outside = 0.0;
  for (int r = 0; r < 2 * n; ++r)
    for (int col = 0; col < 2 * n; ++col) {
      const int i = r % n, jc = col % n;
      const bool t_row = r < n, t_col = col < n;
      const bool ok = t_row ? (jc == i || jc == i - 1) : (t_col ? (jc == i || jc == i + 1) : jc == i);
      if (!ok) outside += std::abs(A(r, col));
    }
  for (int r = 0; r < 2 * n; ++r)
    for (int col = 0; col < n; ++col)
      if (!(r >= n && r - n == col)) outside += std::abs(B(r, col));
  if (outside != 0.0) throw std::logic_error("SparseLmpcQp: the model couples more than neighbouring spans");
  a_ = A;
  std::vector<Eigen::Triplet<double>> tr;
  tr.reserve(static_cast<std::size_t>(m_) * 7);
  auto row_t = [&](int i, int k) { return row_t_[static_cast<std::size_t>(i * H + k - 1)]; };
  auto row_v = [&](int i, int k) { return row_v_[static_cast<std::size_t>(i * H + k - 1)]; };
  for (int i = 0; i < n; ++i)
    for (int k = 1; k <= H; ++k) {
      const int rt = row_t(i, k), rv = row_v(i, k);
      tr.emplace_back(rt, var(i, k, 0), 1.0);
      tr.emplace_back(rv, var(i, k, 1), 1.0);
      tr.emplace_back(rv, var(i, k, 2), -B(n + i, i));
      if (k == 1) continue;  // x_0 is data
      // T_i row.
      tr.emplace_back(rt, var(i, k - 1, 0), -A(i, i));
      tr.emplace_back(rt, var(i, k - 1, 1), -A(i, n + i));
      if (i > 0) {
        tr.emplace_back(rt, var(i - 1, k - 1, 0), -A(i, i - 1));
        tr.emplace_back(rt, var(i - 1, k - 1, 1), -A(i, n + i - 1));
      }
      // v_i row.
      tr.emplace_back(rv, var(i, k - 1, 0), -A(n + i, i));
      tr.emplace_back(rv, var(i, k - 1, 1), -A(n + i, n + i));
      if (i + 1 < n) tr.emplace_back(rv, var(i + 1, k - 1, 0), -A(n + i, i + 1));
    }
  aeq_.resize(m_, nv_);
  aeq_.setFromTriplets(tr.begin(), tr.end());
  solver_.set_equalities(aeq_);
  // Primal-dual warm start maps: every variable, equality row and L1 pair of step k takes the last
  // solution's value of step k + 1 (the last step keeps its own: the shifted plan repeats it).
  std::vector<int> var_src(static_cast<std::size_t>(nv_)), eq_src(static_cast<std::size_t>(m_)), pair_src;
  for (int i = 0; i < n; ++i)
    for (int k = 1; k <= H; ++k) {
      const int ks = std::min(k + 1, H);
      for (int f = 0; f < c_; ++f) var_src[static_cast<std::size_t>(var(i, k, f))] = var(i, ks, f);
      eq_src[static_cast<std::size_t>(row_t(i, k))] = row_t(i, ks);
      eq_src[static_cast<std::size_t>(row_v(i, k))] = row_v(i, ks);
      if (l1_) pair_src.push_back(i * H + ks - 1);
    }
  solver_.set_shift(std::move(var_src), std::move(eq_src), std::move(pair_src));
}

const qp::SparseQpInfo& SparseLmpcQp::solve() {
  const int n = n_, H = h_;
  // beq: x_1 rows get A x_0 + w_0; later rows w_{k-1}.
  ax0_.noalias() = a_ * dx0;
  const Eigen::VectorXd& ax0 = ax0_;
  cost_const_ = 0.0;
  for (int i = 0; i < n; ++i)
    for (int k = 1; k <= H; ++k) {
      const double wk = k == H ? wh_ : 1.0;
      const double wt = w(i, k - 1) + (k == 1 ? ax0(i) : 0.0);
      const double wv = w(n + i, k - 1) + (k == 1 ? ax0(n + i) : 0.0);
      beq_(row_t_[static_cast<std::size_t>(i * H + k - 1)]) = wt;
      beq_(row_v_[static_cast<std::size_t>(i * H + k - 1)]) = wv;
      const double et = xr(i, k - 1), ev = xr(n + i, k - 1);
      g_(var(i, k, 0)) = -2.0 * wk * q_(i) * et;
      g_(var(i, k, 1)) = -2.0 * wk * q_(n + i) * ev;
      cost_const_ += wk * (q_(i) * et * et + q_(n + i) * ev * ev);
      zlb_(var(i, k, 2)) = lb(i, k - 1);
      zub_(var(i, k, 2)) = ub(i, k - 1);
      if (l1_) {
        g_(var(i, k, 3)) = q_l1_ * wk;
        centre_(i * H + (k - 1)) = et;
      }
    }
  // Warm start: the previous solution (primal and dual) shifted one step along each span's time
  // axis (set_shift's maps, linearize); without a solved previous step (the solver keeps only
  // solved ones) it starts cold.
  solver_.warm_start_from_shift();
  return solver_.solve(hdiag_, g_, beq_, zlb_, zub_, centre_);
}

void SparseLmpcQp::plan_du(Eigen::Ref<Eigen::VectorXd> out) const {
  for (int k = 0; k < h_; ++k)
    for (int i = 0; i < n_; ++i) out(k * n_ + i) = solver_.x()(var(i, k + 1, 2));
}

}  // namespace r2r::detail
