// Primal-dual warm start of the sparse interior-point QP solver (include/r2r/sparse_qp.hpp): the
// last solution moved through index maps (the MPC's one-step shift), pushed back into the interior.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "r2r/error.hpp"
#include "r2r/sparse_qp.hpp"

namespace r2r::qp {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
void check_map(const std::vector<int>& map, std::size_t size, int range, const char* name) {
  if (map.size() != size) throw ConfigError(std::string("sparse_qp.shift: ") + name + " has the wrong size");
  for (int v : map)
    if (v < -1 || v >= range) throw ConfigError(std::string("sparse_qp.shift: ") + name + " index out of range");
}
}  // namespace

void SparseQpSolver::set_shift(std::vector<int> var_src, std::vector<int> eq_src, std::vector<int> pair_src) {
  check_map(var_src, static_cast<std::size_t>(n_), n_, "var_src");
  check_map(eq_src, static_cast<std::size_t>(m_), m_, "eq_src");
  check_map(pair_src, pairs_.size(), static_cast<int>(pairs_.size()), "pair_src");
  var_src_ = std::move(var_src);
  eq_src_ = std::move(eq_src);
  pair_src_ = std::move(pair_src);
}

void SparseQpSolver::keep_solution() {
  z_start_ = z_;
  have_start_ = true;
  sol_z_ = z_;
  sol_y_ = y_;
  sol_llo_.setConstant(n_, kNaN);
  sol_lhi_.setConstant(n_, kNaN);
  for (int j = 0; j < n_; ++j) {
    const auto q = static_cast<std::size_t>(j);
    if (lo_row_[q] >= 0) sol_llo_(j) = l_(lo_row_[q]);
    if (hi_row_[q] >= 0) sol_lhi_(j) = l_(hi_row_[q]);
  }
  sol_lpair_.resize(static_cast<Eigen::Index>(2 * pairs_.size()));
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    sol_lpair_(static_cast<Eigen::Index>(2 * p)) = l_(pair_row_[p]);
    sol_lpair_(static_cast<Eigen::Index>(2 * p + 1)) = l_(pair_row_[p] + 1);
  }
  have_solution_ = true;
}

void SparseQpSolver::warm_start_from_shift() {
  if (!have_solution_ || var_src_.empty() || sol_y_.size() != m_) return;
  z_start_.resize(n_);
  st_llo_.resize(n_);
  st_lhi_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const int s = var_src_[static_cast<std::size_t>(j)];
    z_start_(j) = s >= 0 ? sol_z_(s) : 0.0;
    st_llo_(j) = s >= 0 ? sol_llo_(s) : kNaN;
    st_lhi_(j) = s >= 0 ? sol_lhi_(s) : kNaN;
  }
  st_y_.resize(m_);
  for (int r = 0; r < m_; ++r) {
    const int s = eq_src_[static_cast<std::size_t>(r)];
    st_y_(r) = s >= 0 ? sol_y_(s) : 0.0;
  }
  st_lpair_.resize(static_cast<Eigen::Index>(2 * pairs_.size()));
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const int s = pair_src_[p];
    for (int side = 0; side < 2; ++side)
      st_lpair_(static_cast<Eigen::Index>(2 * p) + side) = s >= 0 ? sol_lpair_(2 * s + side) : kNaN;
  }
  have_start_ = z_start_.allFinite();
  have_dual_start_ = have_start_ && st_y_.allFinite();
}

// The initial iterate of a primal-dual warm start: z, y from the shifted solution; every slack
// from z (t = G z + d) and every multiplier from its shifted row, pushed to at least
// warm_push * (1 + the largest |slack|), resp. warm_push * (1 + the largest |multiplier|), so the
// iterate is strictly interior and not too close to the boundary (an interior point stalls when it
// starts on it). A row without a source starts with multiplier 1.
void SparseQpSolver::warm_point() {
  const int mi = mi_;
  z_ = z_start_;
  y_ = st_y_;
  for (int i = 0; i < mi; ++i) l_(i) = kNaN;
  for (int j = 0; j < n_; ++j) {
    const auto q = static_cast<std::size_t>(j);
    if (lo_row_[q] >= 0) l_(lo_row_[q]) = st_llo_(j);
    if (hi_row_[q] >= 0) l_(hi_row_[q]) = st_lhi_(j);
  }
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    l_(pair_row_[p]) = st_lpair_(static_cast<Eigen::Index>(2 * p));
    l_(pair_row_[p] + 1) = st_lpair_(static_cast<Eigen::Index>(2 * p + 1));
  }
  // Floors relative to the largest slack and multiplier of the shifted point (one scale per kind:
  // per-row floors leave the products t_i l_i badly unbalanced and cost a tail of iterations).
  double lmax = 0.0, tmax = 0.0;
  for (int i = 0; i < mi; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double gz = a1_[k] * z_(i1_[k]) + d_(i);
    if (i2_[k] >= 0) gz += a2_[k] * z_(i2_[k]);
    t_(i) = gz;
    if (!std::isfinite(l_(i))) l_(i) = 1.0;
    lmax = std::max(lmax, std::abs(l_(i)));
    tmax = std::max(tmax, std::abs(gz));
  }
  const double t_floor = settings_.warm_push * (1.0 + tmax), l_floor = settings_.warm_push * (1.0 + lmax);
  for (int i = 0; i < mi; ++i) {
    t_(i) = std::max(t_(i), t_floor);
    l_(i) = std::max(l_(i), l_floor);
  }
}

}  // namespace r2r::qp
