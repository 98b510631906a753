// Linear MPC baselines "lmpc" and "lmpc-l1" (see include/r2r/lmpc.hpp, docs/baselines.md).
//
// Condensing without forming the dense prediction matrix (O(H^2 N^2 nx) instead of
// O(H^2 nx N^2 H)): with P_m = A^m B, Q_k the state weight at step k (Q for k < H, w_H Q at H),
//   M_{H-1} = Q_H,  M_j = Q_{j+1} + A' M_{j+1} A            (j = H-2..0)
//   Hessian  H_{jl} = 2 B' M_j P_{j-l} (j >= l) + delta_jl R    (of 1/2 z'Hz + g'z)
//   gradient g_j = 2 B' lambda_j,  lambda_{H-1} = Q_H e_H,  lambda_j = Q_{j+1} e_{j+1} + A' lambda_{j+1}
// where e_k = x_free,k - x_ref,k is the free-response tracking error.
#include "r2r/lmpc.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "mpc/lmpc_sparse.hpp"
#include "r2r/diagnostics.hpp"
#include "r2r/effects_model.hpp"
#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "r2r/prediction.hpp"
#include "util/clock.hpp"
#include "util/infinity.hpp"

namespace r2r {

namespace {
using util::kInf;
using util::Clock;
using util::seconds_since;

}  // namespace

const char* to_string(LmpcSolver s) {
  return s == LmpcSolver::kAuto ? "auto" : s == LmpcSolver::kDense ? "dense" : "sparse";
}
const char* to_string(LmpcFallback f) {
  return f == LmpcFallback::kNone ? "none" : f == LmpcFallback::kIterate ? "iterate" : "shifted_plan";
}

bool LmpcController::auto_uses_sparse(LmpcVariant variant, int n) {
  return n >= (variant == LmpcVariant::kL1 ? kAutoSparseFromL1 : kAutoSparseFromQuadratic);
}

const qp::DenseQpSolver& LmpcController::solver() const {
  if (!solver_) throw std::logic_error("LmpcController::solver(): this controller uses the sparse QP path");
  return *solver_;
}

LmpcController::~LmpcController() = default;

std::vector<double> LmpcSettings::default_q(int n, double w_t, double w_v) {
  std::vector<double> q(static_cast<std::size_t>(2 * n));
  for (int i = 0; i < n; ++i) {
    q[static_cast<std::size_t>(i)] = w_t / (30.0 * 30.0);       // [1/N^2]
    q[static_cast<std::size_t>(n + i)] = w_v / (0.01 * 0.01);   // [s^2/m^2]
  }
  return q;
}

void LmpcSettings::validate(int n) const {
  check::at_least("lmpc.horizon", static_cast<long>(horizon), 2L);
  if (!q.empty() && static_cast<int>(q.size()) != 2 * n)
    check::fail("lmpc.q size", static_cast<double>(q.size()), "must have 2N = " + std::to_string(2 * n) + " entries");
  for (std::size_t i = 0; i < q.size(); ++i)
    check::positive("lmpc.q[" + std::to_string(i + 1) + "] (Q must be positive definite)", q[i]);
  check::positive("lmpc.terminal_weight", terminal_weight);
  check::per_roller_size("lmpc.du_max", du_max, n, true);
  for (std::size_t i = 0; i < du_max.size(); ++i)
    check::positive("lmpc.du_max[" + std::to_string(i + 1) + "] (R must be positive definite)", du_max[i]);
  check::positive("lmpc.r_weight (R must be positive definite)", r_weight);
  check::positive("lmpc.r_scale (R must be positive definite)", r_scale);
  check::torque_bounds("lmpc", u_min, u_max, n);
  check::in_range("lmpc.model_substeps", static_cast<double>(model_substeps), 1.0, static_cast<double>(kMaxModelSubsteps));
  check::non_negative("lmpc.q_l1", q_l1);
  check::non_negative("lmpc.l1_band", l1_band);
  check::positive("lmpc.l1_regularization", l1_regularization);
  if (l1_regularization >= 1.0) check::fail("lmpc.l1_regularization", l1_regularization, "must be < 1");
  qp.validate();
  sparse_qp.validate();
  check::non_negative("lmpc.time_limit_s", time_limit_s);
  if (l1_band > 0.0 && solver == LmpcSolver::kSparse)
    check::fail("lmpc.l1_band", l1_band, "the dead-zone L1 is built on the dense path only (solver = \"dense\" or \"auto\")");
  validate_drive_and_exact(n);
}

// ---------------------------------------------------------------------------------------------

namespace {
int rows_for(const LmpcSettings& s, int n) {
  const int nu = n * s.horizon;
  return (s.variant == LmpcVariant::kL1 ? 2 * nu : 0) + (s.rate_limit.empty() ? 0 : n * (s.horizon - 1)) +
         (s.limit_weight > 0.0 ? 2 * nu : 0) + (s.max_weight > 0.0 ? 2 * nu : 0);
}
int vars_for(const LmpcSettings& s, int n) {
  const int nu = n * s.horizon;
  return (s.variant == LmpcVariant::kL1 ? 2 : 1) * nu + (s.limit_weight > 0.0 ? nu : 0) + (s.max_weight > 0.0 ? 1 : 0);
}
// Rows of the "+effects" lag state (one per roller with effects.drive.lag > 0).
int lag_states(const LmpcSettings& s, int n) {
  if (!s.effects_model_any()) return 0;
  int c = 0;
  for (int i = 0; i < n; ++i) c += per_roller_value(s.effects.drive.lag, i) > 0.0 ? 1 : 0;
  return c;
}
const LmpcSettings& validated(const LmpcSettings& s, int n, double dt) {
  check::positive("lmpc.dt", dt);
  s.validate(n);
  return s;
}
}  // namespace

LmpcController::LmpcController(const LineModel& model, double dt, LmpcSettings settings)
    : model_(model),
      dt_(dt),
      settings_(validated(settings, model.n(), dt)),
      n_(model.n()),
      nx_(2 * model.n() + lag_states(settings_, model.n())),
      h_(settings.horizon),
      nz_(vars_for(settings, model.n())),
      nrows_(rows_for(settings, model.n())) {
  const int n = n_, nx = nx_, H = h_;
  // The dead-zone L1, drive limits and exact criterion forms exist on the dense path only, so
  // auto keeps them there. So does a sub-stepped prediction model: m Euler steps per period couple
  // spans up to m apart, which the sparse QP's banded layout cannot hold.
  if (settings_.solver == LmpcSolver::kSparse && settings_.model_substeps > 1)
    throw ConfigError("lmpc.solver = \"sparse\" needs one prediction step per period, but model_substeps = " +
                      std::to_string(settings_.model_substeps) +
                      " (m sub-steps couple spans up to m apart); use solver = \"dense\" or \"auto\", or "
                      "[controller] model_substeps = 1");
  const bool use_sparse = settings_.solver == LmpcSolver::kSparse ||
                          (settings_.solver == LmpcSolver::kAuto && !settings_.dense_only() &&
                           settings_.model_substeps == 1 && auto_uses_sparse(settings_.variant, n));
  init_layout(dt);
  const auto q = settings_.q.empty() ? LmpcSettings::default_q(n) : settings_.q;
  q_ = Eigen::Map<const Eigen::VectorXd>(q.data(), 2 * n);  // the line states only: the lag states have no weight
  // Bryson's rule: R_ii = r_scale * r_weight / du_max_i^2, du_max default D_ii = b_i J_i / R_i.
  r_.resize(n);
  for (int i = 0; i < n; ++i) {
    const double d_ii = model.b_c()(i) / model.g_c()(i);  // [N m]
    const double du_max = settings_.du_max.empty() ? d_ii : expand_per_roller(settings_.du_max, n, 1.0)(i);
    r_(i) = settings_.r_scale * settings_.r_weight / (du_max * du_max);
  }
  u_min_ = settings_.u_min.empty() ? Eigen::VectorXd::Constant(n, -kInf) : expand_per_roller(settings_.u_min, n, 0.0);
  u_max_ = settings_.u_max.empty() ? Eigen::VectorXd::Constant(n, kInf) : expand_per_roller(settings_.u_max, n, 0.0);
  if (settings_.variant == LmpcVariant::kL1) {
    q_l1_ = settings_.q_l1 > 0 ? settings_.q_l1 : 100.0 * q_(0);
    eps_slack_ = settings_.l1_regularization * q_.head(n).minCoeff();
  }
  if (use_sparse) {
    qp::SparseQpSettings ss = settings_.sparse_qp;
    ss.warm_start = settings_.warm_start;
    if (settings_.time_limit_s > 0) ss.time_limit_s = settings_.time_limit_s;
    sparse_ = std::make_unique<detail::SparseLmpcQp>(n, H, settings_.variant == LmpcVariant::kL1, q_, r_,
                                                     settings_.terminal_weight, q_l1_, eps_slack_, ss);
  } else {
    qp::QpSettings ds = settings_.qp;
    if (settings_.time_limit_s > 0) ds.time_limit_s = settings_.time_limit_s;
    solver_.emplace(nz_, nrows_, ds);
  }
  t_lin_.setZero(n);
  v_lin_.setZero(n);
  u_lin_.setZero(n);
  a_.setZero(nx, nx);
  b_.setZero(nx, n);
  if (!use_sparse) {
    gamma_.setZero(nx, n * H);  // P_m = A^m B, block m
    w_.setZero(n, nx * H);      // Y_j = B' M_j, block j
    qp_.H.setZero(nz_, nz_);
    qp_.A.setZero(nrows_, nz_);
  }
  e_v0_.setZero(nx);
  c_.setZero(nx);
  qbar_.setZero(nx * H);
  xf_.setZero(nx * (H + 1));
  dev_.setZero(nx * (H + 1));
  tmp_nx_.setZero(nx);
  tmp_nx2_.setZero(nx);
  wk_.setZero(nx);
  qp_.g.setZero(nz_);
  qp_.lb.setConstant(nz_, -kInf);
  qp_.ub.setConstant(nz_, kInf);
  // Dead-zone L1 (l1_band > 0): s >= |e| - band needs s >= 0 as well.
  if (settings_.variant == LmpcVariant::kL1 && settings_.l1_band > 0.0) qp_.lb.segment(n * H, n * H).setZero();
  if (settings_.limit_weight > 0.0) qp_.lb.segment(lim_var0_, n * H).setZero();  // p >= 0
  if (max_var_ >= 0) qp_.lb(max_var_) = 0.0;                                      // s >= 0
  qp_.lA.setConstant(nrows_, -kInf);
  qp_.uA.setConstant(nrows_, kInf);
  shifted_.reserve(static_cast<std::size_t>(2 * nz_));
  du_prev_.setZero(n * H);
  u_last_.setZero(n);
  out_.u.setZero(n);
  diag_.plan.setZero(H, n);
  du_tmp_.setZero(n);
  if (!use_sparse) {
    m_scratch_.setZero(nx, nx);
    m_next_.setZero(nx, nx);
  }
  plan_prev_.setZero(H, n);
  du_cand_.setZero(n * H);
  du_shift_.setZero(n * H);
  xsim_.setZero(nx);
  xsim2_.setZero(nx);
  init_effects();
}

void LmpcController::step_diagnostics(StepDiagnostics& out) const {
  out.clear();
  out.add("qp_status", static_cast<double>(diag_.qp_status));
  out.add("qp_iterations", diag_.qp_iterations);
  out.add("active_constraints", diag_.active_constraints);
  out.add("qp_solve_time_s", diag_.qp_solve_time_s);
  out.add("build_time_s", diag_.build_time_s);
  out.add("relinearized", diag_.relinearized ? 1.0 : 0.0);
  out.add("sparse", diag_.sparse ? 1.0 : 0.0);
  out.add("fallback", static_cast<double>(diag_.fallback));
}

void LmpcController::reset() {
  have_lin_ = false;
  have_prev_ = false;
  have_last_ = false;
  if (solver_) solver_->reset_warm_start();
  if (sparse_) sparse_->reset();
  if (observer_) observer_->reset();
  du_prev_.setZero();
  out_ = ControlOutput{};
  out_.u.setZero(n_);
  diag_ = LmpcDiagnostics{};
  diag_.plan.setZero(h_, n_);
}

const ReferencePoint& LmpcController::ref_at(std::span<const ReferencePoint> ref, int k) const {
  return ref[static_cast<std::size_t>(std::min<int>(k, static_cast<int>(ref.size()) - 1))];
}

// Linearisation about the equilibrium of ref0 and the parts of the QP that depend on it only:
// the Hessian (factorised in the solver) and, for lmpc-l1, the constraint matrix.
void LmpcController::linearize(const ReferencePoint& ref0) {
  const int n = n_, nx = nx_, H = h_;
  t_lin_ = ref0.T;
  v_lin_ = ref0.v;
  u_lin_ = ref0.u_eq;
  v0_lin_ = ref0.v0;
  // The 2N model (a2_, b2_, c2_, e2_), then A, B, c, e_v0 (augment_model: the lag states, or a copy).
  x2_.resize(2 * n);
  c2_.resize(2 * n);  // drift() writes through a Ref: sized here
  x2_.head(n) = ref0.T;
  x2_.tail(n) = ref0.v;
  if (settings_.model_substeps > 1) {
    // The sub-stepped period map, linearised exactly (chain rule along its sub-steps); c = its
    // drift over the period at the linearisation point.
    predict_period(model_, x2_, ref0.u_eq, ref0.v0, dt_, settings_.model_substeps, c2_, &a2_, &b2_, &e2_);
    c2_ -= x2_;
  } else {
    model_.jacobians(x2_, ref0.v0, dt_, a2_, b2_);
    // dx+/dv0 from eq. (3) with T_0 = 0: only T_1 depends on v0, dT_1+/dv0 = -E_1 A_1 / L_1 dt.
    e2_.setZero(2 * n);
    e2_(0) = -model_.ea()(0) / model_.params().L[0] * dt_;
    // c = one-step drift at the linearisation point (zero at an exact equilibrium).
    model_.drift(x2_, ref0.u_eq, ref0.v0, c2_);
    c2_ *= dt_;
  }
  augment_model(ref0);
  // Q on the tensions and speeds; the lag states carry no weight.
  for (int k = 1; k <= H; ++k) {
    qbar_.segment((k - 1) * nx, 2 * n) = (k == H ? settings_.terminal_weight : 1.0) * q_;
    qbar_.segment((k - 1) * nx + 2 * n, nx - 2 * n).setZero();
  }
  if (sparse_) {
    sparse_->linearize(a_, b_);
    have_lin_ = true;
    return;
  }
  // P_m = A^m B.
  gamma_.leftCols(n) = b_;
  for (int m = 1; m < H; ++m) gamma_.middleCols(m * n, n).noalias() = a_ * gamma_.middleCols((m - 1) * n, n);
  // M_j backwards; Y_j = B' M_j.
  m_next_ = qbar_.segment((H - 1) * nx, nx).asDiagonal();  // M_{H-1} = Q_H
  w_.middleCols((H - 1) * nx, nx).noalias() = b_.transpose() * m_next_;
  for (int j = H - 2; j >= 0; --j) {
    m_scratch_.noalias() = m_next_ * a_;
    m_next_.noalias() = a_.transpose() * m_scratch_;
    m_next_.diagonal() += qbar_.segment(j * nx, nx);
    w_.middleCols(j * nx, nx).noalias() = b_.transpose() * m_next_;
  }
  // Hessian of the du block: H_{jl} = 2 Y_j P_{j-l} (j >= l), + R on the diagonal.
  const int nu = n * H;
  for (int j = 0; j < H; ++j)
    for (int l = 0; l <= j; ++l) {
      auto blk = qp_.H.block(j * n, l * n, n, n);
      blk.noalias() = 2.0 * w_.middleCols(j * nx, nx) * gamma_.middleCols((j - l) * n, n);
      if (l != j) qp_.H.block(l * n, j * n, n, n) = blk.transpose();
    }
  for (int j = 0; j < H; ++j) qp_.H.block(j * n, j * n, n, n).diagonal() += r_;
  // Symmetrise the diagonal blocks against round-off.
  for (int j = 0; j < H; ++j) {
    auto blk = qp_.H.block(j * n, j * n, n, n);
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b) blk(a, b) = blk(b, a) = 0.5 * (blk(a, b) + blk(b, a));
  }
  if (settings_.variant == LmpcVariant::kL1) {
    qp_.H.block(nu, nu, nu, nu).diagonal().setConstant(eps_slack_);
    // Rows for step k (1..H), span i: e = sum_{j<k} P_{k-1-j}.row(i) du_j + e_free.
    qp_.A.setZero();
    for (int k = 1; k <= H; ++k)
      for (int i = 0; i < n; ++i) {
        const int blk = (k - 1) * n + i;
        for (int j = 0; j < k; ++j) {
          const auto prow = gamma_.block(i, (k - 1 - j) * n, 1, n);
          qp_.A.block(2 * blk, j * n, 1, n) = prow;
          qp_.A.block(2 * blk + 1, j * n, 1, n) = prow;
        }
        qp_.A(2 * blk, nu + blk) = 1.0;       // e + s >= 0
        qp_.A(2 * blk + 1, nu + blk) = -1.0;  // e - s <= 0
      }
  }
  if (has_extra_rows()) build_extra_rows();
  if (nrows_ > 0) solver_->set_constraint_matrix(qp_.A);  // the L1 rows and/or the extra rows
  solver_->set_hessian(qp_.H);
  have_lin_ = true;
}

// Free response, gradient and bounds for the measured state x.
void LmpcController::build_gradient_and_bounds(const Eigen::VectorXd& x, std::span<const ReferencePoint> ref) {
  const int n = n_, nx = nx_, H = h_, nu = n * H;
  // Free response in deviation coordinates: dx_0 = x - x_e, dx_{k+1} = A dx_k + w_k.
  xf_.head(n) = x.head(n) - t_lin_;
  xf_.segment(n, n) = x.tail(n) - v_lin_;
  if (nx > 2 * n) set_lag_state(xf_.head(nx));
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    du_tmp_ = rk.u_eq - u_lin_;
    wk_.noalias() = b_ * du_tmp_;
    wk_ += (rk.v0 - v0_lin_) * e_v0_ + c_;
    xf_.segment((k + 1) * nx, nx).noalias() = a_ * xf_.segment(k * nx, nx);
    xf_.segment((k + 1) * nx, nx) += wk_;
  }
  // Tracking error of the free response e_k = dx_k - (x_ref,k - x_e), k = 1..H.
  double cst = 0.0;
  for (int k = 1; k <= H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    auto e = dev_.segment(k * nx, nx);
    e.head(n) = xf_.segment(k * nx, n) - (rk.T - t_lin_);
    e.segment(n, n) = xf_.segment(k * nx + n, n) - (rk.v - v_lin_);
    cst += e.cwiseProduct(qbar_.segment((k - 1) * nx, nx)).dot(e);
  }
  plan_const_ = cst;
  // lambda backwards, g_j = 2 B' lambda_j.
  tmp_nx_ = qbar_.segment((H - 1) * nx, nx).cwiseProduct(dev_.segment(H * nx, nx));  // lambda_{H-1}
  qp_.g.segment((H - 1) * n, n).noalias() = 2.0 * b_.transpose() * tmp_nx_;
  for (int j = H - 2; j >= 0; --j) {
    tmp_nx2_.noalias() = a_.transpose() * tmp_nx_;
    tmp_nx_ = tmp_nx2_ + qbar_.segment(j * nx, nx).cwiseProduct(dev_.segment((j + 1) * nx, nx));
    qp_.g.segment(j * n, n).noalias() = 2.0 * b_.transpose() * tmp_nx_;
  }
  // Torque bounds on du_k = u_k - u_eq[k].
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    qp_.lb.segment(k * n, n) = u_min_ - rk.u_eq;
    qp_.ub.segment(k * n, n) = u_max_ - rk.u_eq;
  }
  if (rate_rows_ > 0 || settings_.input_delay) first_move_bounds(ref);
  if (settings_.variant == LmpcVariant::kL1) {
    for (int k = 1; k <= H; ++k) {
      const double wk = k == H ? settings_.terminal_weight : 1.0;
      for (int i = 0; i < n; ++i) {
        const int blk = (k - 1) * n + i;
        const double ef = dev_(k * nx + i);  // free-response tension error
        qp_.g(nu + blk) = q_l1_ * wk;
        qp_.lA(2 * blk) = -ef - settings_.l1_band;  // e + s >= -band
        qp_.uA(2 * blk) = kInf;
        qp_.lA(2 * blk + 1) = -kInf;
        qp_.uA(2 * blk + 1) = -ef + settings_.l1_band;  // e - s <= band
      }
    }
  }
  if (has_extra_rows()) extra_bounds(ref);
}

void LmpcController::safe_control(std::span<const ReferencePoint> ref) {
  const int n = n_;
  if (have_prev_) {
    // The previous plan, shifted by one step (with the delay its move 1 was emitted: move 2 next).
    out_.u = plan_prev_.row(std::min(settings_.input_delay ? 2 : 1, h_ - 1)).transpose();
  } else if (!ref.empty() && ref[0].u_eq.size() == n && ref[0].u_eq.allFinite()) {
    out_.u = ref[0].u_eq;
  } else if (have_last_) {
    out_.u = u_last_;
  } else {
    out_.u.setZero();
  }
  out_.u = out_.u.cwiseMax(u_min_).cwiseMin(u_max_);
  if (!out_.u.allFinite()) out_.u.setZero();
}

void LmpcController::plan_from(const Eigen::VectorXd& du, std::span<const ReferencePoint> ref) {
  const int n = n_;
  for (int k = 0; k < h_; ++k) {
    const ReferencePoint& rk = ref_at(ref, k);
    diag_.plan.row(k) = (rk.u_eq + du.segment(k * n, n)).cwiseMax(u_min_).cwiseMin(u_max_).transpose();
  }
}

void LmpcController::hold_output(std::span<const ReferencePoint> ref) {
  if (!out_.u.allFinite()) {
    out_.status = ControlStatus::kSolverFailed;
    have_prev_ = false;
    safe_control(ref);
  }
  u_last_ = out_.u;
  have_last_ = true;
}

const ControlOutput& LmpcController::step(const ControlInput& in) {
  const auto t0 = Clock::now();
  const int n = n_, H = h_, nu = n * H;
  diag_.relinearized = false;
  diag_.build_time_s = 0.0;
  diag_.qp_solve_time_s = 0.0;
  diag_.qp_iterations = 0;
  out_.iterations = 0;
  out_.cost = 0.0;
  const bool ref_ok = !in.reference.empty() && in.reference[0].T.size() == n && in.reference[0].v.size() == n &&
                      in.reference[0].u_eq.size() == n && in.reference[0].T.allFinite() &&
                      in.reference[0].v.allFinite() && in.reference[0].u_eq.allFinite() &&
                      std::isfinite(in.reference[0].v0);
  if (in.x == nullptr || !ref_ok || !state_is_valid(model_, *in.x) || (observer_ && !observer_->usable(in))) {
    out_.status = ControlStatus::kInvalidState;
    diag_.qp_status = qp::QpStatus::kUnsolved;
    safe_control(in.reference);
    if (observer_) observer_->commanded(out_.u);
    out_.compute_time_s = seconds_since(t0);
    return out_;
  }
  bool model_changed = false;
  const std::span<const ReferencePoint> ref = observer_ ? effects_update(in, model_changed) : in.reference;
  const ReferencePoint& r0 = ref[0];
  if (!have_lin_ || model_changed || r0.v0 != v0_lin_ || r0.T != t_lin_) {
    const auto tb = Clock::now();
    linearize(r0);
    diag_.relinearized = true;
    diag_.build_time_s = seconds_since(tb);
  }
  diag_.fallback = LmpcFallback::kNone;
  diag_.sparse = sparse_ != nullptr;
  if (sparse_) {
    step_sparse(*in.x, ref);
    if (observer_) observer_->commanded(out_.u);
    out_.compute_time_s = seconds_since(t0);
    return out_;
  }
  build_gradient_and_bounds(*in.x, ref);

  // Warm start: the previous active set shifted by one step (codes 2*idx + side, see qp.hpp);
  // the constraints of the last step are also kept in place as the guess for the new last step.
  if (settings_.warm_start)
    shift_warm_start(solver_->active_set());
  else
    solver_->reset_warm_start();
  const qp::QpInfo& info = solver_->solve(qp_.g, qp_.lb, qp_.ub, qp_.lA, qp_.uA);
  diag_.qp_status = info.status;
  diag_.qp_iterations = info.iterations;
  diag_.active_constraints = info.active_constraints;
  diag_.qp_solve_time_s = info.solve_time_s;
  out_.iterations = info.iterations;

  const bool capped = info.status == qp::QpStatus::kMaxIterations || info.status == qp::QpStatus::kTimeLimit;
  const bool usable = (info.status == qp::QpStatus::kSolved || capped) && solver_->x().allFinite();
  if (!usable) {
    out_.status = ControlStatus::kSolverFailed;
    safe_control(ref);
  } else {
    du_cand_ = solver_->x().head(nu);
    if (capped) apply_fallback(*in.x, du_cand_, ref);
    plan_from(du_cand_, ref);
    rate_clamp_plan(diag_.plan);
    out_.u = diag_.plan.row(settings_.input_delay ? 1 : 0).transpose();
    out_.status = capped ? ControlStatus::kMaxIterations : ControlStatus::kOk;
    out_.cost = capped ? plan_cost(*in.x, du_cand_, ref) : info.objective + plan_const_;
    plan_prev_ = diag_.plan;
    have_prev_ = true;
  }
  hold_output(ref);
  if (observer_) observer_->commanded(out_.u);
  out_.compute_time_s = seconds_since(t0);
  return out_;
}

// ---------------------------------------------------------------------------------------------

double max_control_amplitude(const LineModel& model, const Trajectory& tr) {
  const int n = tr.n;
  double amp = 0.0;
  Eigen::VectorXd T(n), v(n);
  for (int k = 0; k < tr.steps(); ++k) {
    T = tr.x_ref.row(k).head(n).transpose();
    v = tr.x_ref.row(k).tail(n).transpose();
    const Eigen::VectorXd ueq = model.equilibrium_torque(T, v);
    amp = std::max(amp, (tr.u.row(k).transpose() - ueq).cwiseAbs().maxCoeff());
  }
  return amp;
}

RScaleCalibration calibrate_r_scale(const std::function<double(double)>& amplitude, double target, double lo,
                                    double hi, double rel_tol, int max_evaluations) {
  check::positive("calibration.lo", lo);
  if (!(hi > lo)) check::fail("calibration.hi", hi, "must be > calibration.lo = " + check::fmt(lo));
  check::positive("calibration.target", target);
  check::positive("calibration.rel_tol", rel_tol);
  check::at_least("calibration.max_evaluations", static_cast<long>(max_evaluations), 3L);
  // The arithmetic of the paper's study (r2r study / paper, match_amplitude): bisection on
  // log(r_scale) by midpoints only (the ends are never evaluated), the amplitude decreasing as
  // r_scale grows; stop once the bracket is narrower than log1p(rel_tol) or after
  // max_evaluations - 1 midpoints; the result is the bracket's (log) midpoint, and the last
  // evaluation is the amplitude there.
  RScaleCalibration res;
  const double tol = std::log1p(rel_tol);
  double l = std::log(lo), h = std::log(hi);
  bool above = false, below = false;  // a midpoint's amplitude above / at or below the target
  while (res.evaluations < max_evaluations - 1) {
    const double mid = 0.5 * (l + h);
    ++res.evaluations;
    if (amplitude(std::exp(mid)) > target) {
      l = mid;
      above = true;
    } else {
      h = mid;
      below = true;
    }
    if (h - l < tol) break;
  }
  res.r_scale = std::exp(0.5 * (l + h));
  res.amplitude = amplitude(res.r_scale);
  ++res.evaluations;
  res.bracketed = above && below;
  return res;
}

}  // namespace r2r
