// LmpcController: the sparse QP path and the fallback at an iteration/time cap
// (include/r2r/lmpc.hpp, docs/baselines.md "Bounded solve time").
#include <algorithm>
#include <cmath>

#include "mpc/lmpc_sparse.hpp"
#include "r2r/lmpc.hpp"

namespace r2r {

// The QP's plan cost of du by simulating the linear prediction model (same terms as the QP:
// tracking cost, 1/2 du'R du, and for lmpc-l1 q_L1 w_k |e| + eps/2 e^2 with s = |e| exactly).
double LmpcController::plan_cost(const Eigen::VectorXd& x, const Eigen::VectorXd& du,
                                 std::span<const ReferencePoint> ref) {
  const int n = n_, nx = nx_, H = h_;
  xsim_.head(n) = x.head(n) - t_lin_;
  xsim_.segment(n, n) = x.tail(n) - v_lin_;
  if (nx > 2 * n) set_lag_state(xsim_);
  double cost = 0.0, max_dev = 0.0;
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    du_tmp_ = rk.u_eq - u_lin_ + du.segment(k * n, n);
    xsim2_.noalias() = a_ * xsim_;
    xsim2_.noalias() += b_ * du_tmp_;
    xsim2_ += (rk.v0 - v0_lin_) * e_v0_ + c_;
    xsim_ = xsim2_;
    const ReferencePoint& r1 = ref_at(ref, k + 1);
    const double wk = k + 1 == H ? settings_.terminal_weight : 1.0;
    for (int i = 0; i < n; ++i) {
      const double et = xsim_(i) - (r1.T(i) - t_lin_(i));
      const double ev = xsim_(n + i) - (r1.v(i) - v_lin_(i));
      cost += qbar_(k * nx + i) * et * et + qbar_(k * nx + n + i) * ev * ev;
      if (settings_.variant == LmpcVariant::kL1) cost += q_l1_ * wk * std::abs(et) + 0.5 * eps_slack_ * et * et;
      if (settings_.limit_weight > 0.0) {  // exact limit penalty (lmpc_constraints.cpp)
        const double t = t_lin_(i) + xsim_(i);
        const double p = std::max({0.0, t - settings_.t_max, settings_.t_min - t});
        cost += settings_.limit_weight * (wk * p + 0.5 * kExactSlackRegularization * p * p);
      }
      max_dev = std::max(max_dev, std::abs(et));
    }
    cost += 0.5 * du.segment(k * n, n).cwiseProduct(r_).dot(du.segment(k * n, n));
  }
  if (settings_.max_weight > 0.0)  // the epigraph term
    cost += settings_.max_weight * (max_dev + 0.5 * kExactSlackRegularization * max_dev * max_dev);
  return cost;
}

// Defined fallback at a cap: the better (by plan cost) of the capped iterate projected onto the
// torque limits and the previous plan shifted by one step. Both are feasible plans.
void LmpcController::apply_fallback(const Eigen::VectorXd& x, Eigen::VectorXd& du, std::span<const ReferencePoint> ref) {
  const int n = n_, H = h_;
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    du.segment(k * n, n) = du.segment(k * n, n).cwiseMax(u_min_ - rk.u_eq).cwiseMin(u_max_ - rk.u_eq);
  }
  diag_.fallback = LmpcFallback::kIterate;
  if (!have_prev_) return;
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    du_shift_.segment(k * n, n) = plan_prev_.row(std::min(k + 1, H - 1)).transpose() - rk.u_eq;
  }
  const double j_it = du.allFinite() ? plan_cost(x, du, ref) : INFINITY;
  const double j_sh = plan_cost(x, du_shift_, ref);
  if (!(j_it <= j_sh)) {
    du = du_shift_;
    diag_.fallback = LmpcFallback::kShiftedPlan;
  }
}

void LmpcController::step_sparse(const Eigen::VectorXd& x, std::span<const ReferencePoint> ref) {
  const int n = n_, H = h_;
  detail::SparseLmpcQp& sp = *sparse_;
  sp.dx0.head(n) = x.head(n) - t_lin_;
  sp.dx0.tail(n) = x.tail(n) - v_lin_;
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    du_tmp_ = rk.u_eq - u_lin_;
    sp.w.col(k).noalias() = b_ * du_tmp_;
    sp.w.col(k) += (rk.v0 - v0_lin_) * e_v0_ + c_;
    const ReferencePoint& r1 = ref_at(ref, k + 1);
    sp.xr.col(k).head(n) = r1.T - t_lin_;
    sp.xr.col(k).tail(n) = r1.v - v_lin_;
    sp.lb.col(k) = u_min_ - rk.u_eq;
    sp.ub.col(k) = u_max_ - rk.u_eq;
  }
  const qp::SparseQpInfo& info = sp.solve();
  diag_.qp_status = info.status;
  diag_.qp_iterations = info.iterations;
  diag_.active_constraints = 0;
  diag_.qp_solve_time_s = info.solve_time_s;
  out_.iterations = info.iterations;
  const bool capped = info.status == qp::QpStatus::kMaxIterations || info.status == qp::QpStatus::kTimeLimit ||
                      info.status == qp::QpStatus::kNumericalError;
  sp.plan_du(du_cand_);
  const bool usable = (info.status == qp::QpStatus::kSolved || capped) && du_cand_.allFinite();
  if (!usable) {
    out_.status = ControlStatus::kSolverFailed;
    safe_control(ref);
  } else {
    if (capped) apply_fallback(x, du_cand_, ref);
    plan_from(du_cand_, ref);
    out_.u = diag_.plan.row(0).transpose();
    out_.status = capped ? ControlStatus::kMaxIterations : ControlStatus::kOk;
    out_.cost = capped ? plan_cost(x, du_cand_, ref) : info.objective + sp.cost_constant();
    plan_prev_ = diag_.plan;
    have_prev_ = true;
  }
  hold_output(ref);
}

}  // namespace r2r
