// LmpcController, dense path: the drive limits the controller plans with (rate rows, the delayed
// first move) and the exact forms of the [quality] criteria (limit slacks, max epigraph). See
// include/r2r/lmpc.hpp for the layout and docs/where-mppi-wins.md for how they were used.
//
// In the condensed QP the predicted tension of span i at step k is
//   T_k,i = T_free,k,i + sum_{j<k} P_{k-1-j}.row(i) du_j,   T_free = t_lin + x_free (tension part)
// so every tension row has the same du coefficients as the L1 rows of linearize().
#include <algorithm>
#include <limits>

#include "r2r/error.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/per_roller.hpp"
#include "util/infinity.hpp"

namespace r2r {

namespace {
using util::kInf;
}  // namespace

void LmpcSettings::validate_drive_and_exact(int n) const {
  check::per_roller_size("lmpc.rate_limit", rate_limit, n, true);
  for (std::size_t i = 0; i < rate_limit.size(); ++i) check::positive("lmpc.rate_limit[" + std::to_string(i + 1) + "]", rate_limit[i]);
  check::non_negative("lmpc.limit_weight", limit_weight);
  check::non_negative("lmpc.max_weight", max_weight);
  if (limit_weight > 0.0 && !(t_min < t_max)) check::fail("lmpc.t_max", t_max, "must be > lmpc.t_min = " + check::fmt(t_min));
  if (solver == LmpcSolver::kSparse) {
    if (!rate_limit.empty()) check::fail("lmpc.rate_limit", rate_limit[0], "rate constraints are built on the dense path only (solver = \"dense\" or \"auto\")");
    if (input_delay) check::fail("lmpc.input_delay", 1.0, "the delayed first move is built on the dense path only (solver = \"dense\" or \"auto\")");
    if (limit_weight > 0.0) check::fail("lmpc.limit_weight", limit_weight, "the exact limit penalty is built on the dense path only (solver = \"dense\" or \"auto\")");
    if (max_weight > 0.0) check::fail("lmpc.max_weight", max_weight, "the max-deviation epigraph is built on the dense path only (solver = \"dense\" or \"auto\")");
  }
  if (effects_model_any()) {
    effects.validate(n);
    if (solver == LmpcSolver::kSparse)
      check::fail("lmpc.effects", 1.0, "the lag states and the rewind model (\"+effects\") are built on the dense path only (solver = \"dense\" or \"auto\")");
  }
}

bool LmpcSettings::dense_only() const {
  return l1_band > 0.0 || !rate_limit.empty() || input_delay || limit_weight > 0.0 || max_weight > 0.0 ||
         effects_model_any();
}

void LmpcController::init_layout(double dt) {
  const int n = n_, H = h_;
  const int nu = n * H;
  const int nl1 = settings_.variant == LmpcVariant::kL1 ? nu : 0;
  lim_var0_ = nu + nl1;
  max_var_ = settings_.max_weight > 0.0 ? lim_var0_ + (settings_.limit_weight > 0.0 ? nu : 0) : -1;
  rate_row0_ = settings_.variant == LmpcVariant::kL1 ? 2 * nu : 0;
  rate_rows_ = settings_.rate_limit.empty() ? 0 : n * (H - 1);
  lim_row0_ = rate_row0_ + rate_rows_;
  lim_rows_ = settings_.limit_weight > 0.0 ? 2 * nu : 0;
  max_row0_ = lim_row0_ + lim_rows_;
  max_rows_ = settings_.max_weight > 0.0 ? 2 * nu : 0;
  rate_step_ = settings_.rate_limit.empty() ? Eigen::VectorXd::Constant(n, kInf)
                                            : Eigen::VectorXd(expand_per_roller(settings_.rate_limit, n, 0.0) * dt);
  u_prev_.setZero(n);
}

void LmpcController::build_extra_rows() {
  const int n = n_, H = h_;
  // Rate rows (constant): u_k - u_{k-1} = du_k - du_{k-1} + (u_eq,k - u_eq,k-1), k = 1..H-1.
  for (int k = 1; k < H && rate_rows_ > 0; ++k)
    for (int i = 0; i < n; ++i) {
      const int r = rate_row0_ + (k - 1) * n + i;
      qp_.A.row(r).setZero();
      qp_.A(r, k * n + i) = 1.0;
      qp_.A(r, (k - 1) * n + i) = -1.0;
    }
  // Tension rows of the limit and max blocks: the same prediction rows, a slack column each.
  auto tension_rows = [&](int row0, bool own_slack, int var) {
    for (int k = 1; k <= H; ++k)
      for (int i = 0; i < n; ++i) {
        const int blk = (k - 1) * n + i;
        const int r0 = row0 + 2 * blk, r1 = r0 + 1;
        qp_.A.row(r0).setZero();
        qp_.A.row(r1).setZero();
        for (int j = 0; j < k; ++j) {
          const auto prow = gamma_.block(i, (k - 1 - j) * n, 1, n);
          qp_.A.block(r0, j * n, 1, n) = prow;
          qp_.A.block(r1, j * n, 1, n) = prow;
        }
        const int c = own_slack ? var + blk : var;
        qp_.A(r0, c) = 1.0;   // T + p >= t_min  /  e + s >= 0
        qp_.A(r1, c) = -1.0;  // T - p <= t_max  /  e - s <= 0
      }
  };
  if (lim_rows_ > 0) {
    tension_rows(lim_row0_, true, lim_var0_);
    qp_.H.block(lim_var0_, lim_var0_, n * H, n * H).diagonal().setConstant(kExactSlackRegularization * settings_.limit_weight);
  }
  if (max_rows_ > 0) {
    tension_rows(max_row0_, false, max_var_);
    qp_.H(max_var_, max_var_) = kExactSlackRegularization * settings_.max_weight;
  }
}

void LmpcController::first_move_bounds(std::span<const ReferencePoint> ref) {
  const int n = n_;
  const ReferencePoint& r0 = ref_at(ref, 0);
  u_prev_ = (have_last_ ? u_last_ : r0.u_eq).cwiseMax(u_min_).cwiseMin(u_max_);
  if (settings_.input_delay) {
    // The drive applies the last command during this period: u_0 is known (lb = ub).
    qp_.lb.head(n) = u_prev_ - r0.u_eq;
    qp_.ub.head(n) = qp_.lb.head(n);
    return;
  }
  for (int i = 0; i < n; ++i) {
    qp_.lb(i) = std::max(u_min_(i), u_prev_(i) - rate_step_(i)) - r0.u_eq(i);
    qp_.ub(i) = std::min(u_max_(i), u_prev_(i) + rate_step_(i)) - r0.u_eq(i);
  }
}

void LmpcController::extra_bounds(std::span<const ReferencePoint> ref) {
  const int n = n_, nx = nx_, H = h_;
  for (int k = 1; k < H && rate_rows_ > 0; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    const ReferencePoint& rp = ref_at(ref, k - 1);
    for (int i = 0; i < n; ++i) {
      const int r = rate_row0_ + (k - 1) * n + i;
      const double shift = rk.u_eq(i) - rp.u_eq(i);
      qp_.lA(r) = -rate_step_(i) - shift;
      qp_.uA(r) = rate_step_(i) - shift;
    }
  }
  const double t_min = settings_.t_min, t_max = settings_.t_max >= 1e299 ? kInf : settings_.t_max;
  for (int k = 1; k <= H; ++k) {
    const double wk = k == H ? settings_.terminal_weight : 1.0;
    for (int i = 0; i < n; ++i) {
      const int blk = (k - 1) * n + i;
      if (lim_rows_ > 0) {
        const double t_free = t_lin_(i) + xf_(k * nx + i);
        qp_.lA(lim_row0_ + 2 * blk) = t_min - t_free;
        qp_.uA(lim_row0_ + 2 * blk) = kInf;
        qp_.lA(lim_row0_ + 2 * blk + 1) = -kInf;
        qp_.uA(lim_row0_ + 2 * blk + 1) = t_max - t_free;
        qp_.g(lim_var0_ + blk) = settings_.limit_weight * wk;
      }
      if (max_rows_ > 0) {
        const double ef = dev_(k * nx + i);  // free-response tension error
        qp_.lA(max_row0_ + 2 * blk) = -ef;
        qp_.uA(max_row0_ + 2 * blk) = kInf;
        qp_.lA(max_row0_ + 2 * blk + 1) = -kInf;
        qp_.uA(max_row0_ + 2 * blk + 1) = -ef;
      }
    }
  }
  if (max_var_ >= 0) qp_.g(max_var_) = settings_.max_weight;
}

// Codes 2 idx + side (qp.hpp). Per-step blocks move one step earlier; the last step's constraints
// also stay in place as the guess for the new last step; the epigraph variable stays.
void LmpcController::shift_warm_start(const std::vector<int>& active) {
  const int n = n_, nu = n * h_;
  const bool l1 = settings_.variant == LmpcVariant::kL1;
  shifted_.clear();
  for (int c : active) {
    const int idx = c >> 1, side = c & 1;
    if (idx == max_var_) {
      shifted_.push_back(c);
      continue;
    }
    // A block of count entries from first (solver index), per_step of them per step.
    auto take = [&](int first, int count, int per_step) {
      if (idx < first || idx >= first + count) return false;
      const int local = idx - first;
      if (local >= per_step) shifted_.push_back(2 * (idx - per_step) + side);
      if (local >= count - per_step) shifted_.push_back(c);
      return true;
    };
    (void)(take(0, nu, n) || (l1 && take(nu, nu, n)) || (lim_rows_ > 0 && take(lim_var0_, nu, n)) ||
           (l1 && take(nz_, 2 * nu, 2 * n)) || (rate_rows_ > 0 && take(nz_ + rate_row0_, rate_rows_, n)) ||
           (lim_rows_ > 0 && take(nz_ + lim_row0_, lim_rows_, 2 * n)) ||
           (max_rows_ > 0 && take(nz_ + max_row0_, max_rows_, 2 * n)));
  }
  solver_->set_warm_start(shifted_);
}

void LmpcController::rate_clamp_plan(Eigen::MatrixXd& plan) const {
  if (settings_.input_delay) plan.row(0) = u_prev_.transpose();
  if (rate_rows_ == 0) return;
  for (int k = settings_.input_delay ? 1 : 0; k < h_; ++k)
    for (int i = 0; i < n_; ++i) {
      const double prev = k == 0 ? u_prev_(i) : plan(k - 1, i);
      plan(k, i) = std::clamp(plan(k, i), prev - rate_step_(i), prev + rate_step_(i));
      plan(k, i) = std::clamp(plan(k, i), u_min_(i), u_max_(i));
    }
}

}  // namespace r2r
