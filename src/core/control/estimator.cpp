// Steady-state Kalman filter with input- and output-disturbance states, and the wrapper that
// makes any controller act on its estimate (include/r2r/estimator.hpp, docs/model.md "Estimator").
#include "r2r/estimator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "r2r/prediction.hpp"

namespace r2r {

void EstimatorSettings::validate(int n) const {
  check::in_range("estimator.model_substeps", static_cast<double>(model_substeps), 1.0,
                  static_cast<double>(kMaxModelSubsteps));
  check::per_roller_size("estimator.tension_sigma", tension_sigma, n, false);
  check::per_roller_size("estimator.speed_sigma", speed_sigma, n, false);
  for (std::size_t i = 0; i < tension_sigma.size(); ++i)
    check::positive("estimator.tension_sigma[" + std::to_string(i + 1) + "]", tension_sigma[i]);
  for (std::size_t i = 0; i < speed_sigma.size(); ++i)
    check::positive("estimator.speed_sigma[" + std::to_string(i + 1) + "]", speed_sigma[i]);
  check::non_negative("estimator.tension_process_sigma", tension_process_sigma);
  check::non_negative("estimator.speed_process_scale", speed_process_scale);
  check::positive("estimator.disturbance_sigma", disturbance_sigma);
  check::positive("estimator.offset_sigma", offset_sigma);
  check::at_least("estimator.riccati_iterations", static_cast<long>(riccati_iterations), 1L);
  check::positive("estimator.riccati_tolerance", riccati_tolerance);
}

namespace {

// Structured doubling (Chu, Fan, Lin & Wang 2004) for the control-form DARE
//   X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q;  returns X (H_k -> X quadratically).
Eigen::MatrixXd dare_sda(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                         const Eigen::MatrixXd& R, int max_iter, double tol, int& iters) {
  const int n = static_cast<int>(A.rows());
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd Ak = A;
  Eigen::MatrixXd G = B * R.ldlt().solve(B.transpose());
  Eigen::MatrixXd H = Q;
  iters = 0;
  for (int k = 0; k < max_iter; ++k) {
    ++iters;
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(I + G * H);
    const Eigen::MatrixXd w1 = lu.solve(Ak);                // (I + G H)^-1 A
    const Eigen::MatrixXd w2 = lu.solve(G);                 // (I + G H)^-1 G
    const Eigen::MatrixXd Hn = H + Ak.transpose() * H * w1;
    const Eigen::MatrixXd Gn = G + Ak * w2 * Ak.transpose();
    Ak = Ak * w1;
    const double change = (Hn - H).cwiseAbs().maxCoeff() / std::max(1e-300, Hn.cwiseAbs().maxCoeff());
    H = 0.5 * (Hn + Hn.transpose());
    G = 0.5 * (Gn + Gn.transpose());
    if (change < tol) return H;
  }
  throw ConfigError("estimator: the Riccati equation did not converge in " + std::to_string(max_iter) +
                    " doubling steps (is the line model observable from [T; v]?)");
}

}  // namespace

SteadyStateKalman::SteadyStateKalman(const LineModel& model, double dt, const Eigen::VectorXd& x_op,
                                     const Eigen::VectorXd& u_op, double v0_op, EstimatorSettings settings)
    : model_(model), dt_(dt), s_(std::move(settings)) {
  const int n = model_.n(), nx = model_.nx();
  s_.validate(n);
  check::positive("estimator dt", dt);
  if (x_op.size() != nx || u_op.size() != n) throw ConfigError("estimator: operating point has the wrong size");
  const int nd = s_.output_offset ? 2 * n : n;
  na_ = nx + nd;
  Eigen::MatrixXd A, B;
  if (s_.model_substeps > 1) {
    Eigen::VectorXd xn;
    predict_period(model_, x_op, u_op, v0_op, dt, s_.model_substeps, xn, &A, &B);
  } else {
    model_.jacobians(x_op, v0_op, dt, A, B);  // A, B of one Euler step do not depend on u
  }
  a_.setIdentity(na_, na_);
  a_.topLeftCorner(nx, nx) = A;
  a_.block(0, nx, nx, n) = B;  // x+ = f(x, u + d_u)
  c_.setZero(nx, na_);
  c_.leftCols(nx).setIdentity();
  if (s_.output_offset) c_.block(n, nx + n, n, n).setIdentity();  // y_v = v + d_y
  const Eigen::VectorXd ts = expand_per_roller(s_.tension_sigma, n, 0.05);
  const Eigen::VectorXd vs = expand_per_roller(s_.speed_sigma, n, 1e-4);
  r_.setZero(nx, nx);
  q_.setZero(na_, na_);
  for (int i = 0; i < n; ++i) {
    r_(i, i) = ts[i] * ts[i];
    r_(n + i, n + i) = vs[i] * vs[i];
    q_(i, i) = s_.tension_process_sigma * s_.tension_process_sigma;
    const double bv = s_.speed_process_scale * model_.b_c()[i];
    q_(n + i, n + i) = std::max(bv * bv * dt, 1e-16);
    q_(nx + i, nx + i) = s_.disturbance_sigma * s_.disturbance_sigma;
    if (s_.output_offset) q_(nx + n + i, nx + n + i) = s_.offset_sigma * s_.offset_sigma;
  }
  // Filter DARE = control DARE of (A', C').
  p_ = dare_sda(a_.transpose(), c_.transpose(), q_, r_, s_.riccati_iterations, s_.riccati_tolerance, iters_);
  const Eigen::MatrixXd S = c_ * p_ * c_.transpose() + r_;
  k_ = S.ldlt().solve(c_ * p_).transpose();  // P C' S^-1 (S, P symmetric)
  z_.setZero(na_);
  innov_.setZero(nx);
  xn_.setZero(nx);
  ud_.setZero(n);
}

double SteadyStateKalman::riccati_residual() const {
  const Eigen::MatrixXd S = c_ * p_ * c_.transpose() + r_;
  const Eigen::MatrixXd post = p_ - p_ * c_.transpose() * S.ldlt().solve(c_ * p_);
  const Eigen::MatrixXd res = a_ * post * a_.transpose() + q_ - p_;
  return res.cwiseAbs().maxCoeff() / p_.cwiseAbs().maxCoeff();
}

Eigen::Ref<const Eigen::VectorXd> SteadyStateKalman::d_y() const {
  const int n = model_.n();
  return s_.output_offset ? z_.segment(model_.nx() + n, n) : empty_.head(0);
}

void SteadyStateKalman::reset(const Eigen::VectorXd& y) {
  z_.setZero();
  z_.head(model_.nx()) = y;
}

void SteadyStateKalman::correct(const Eigen::VectorXd& y) {
  innov_.noalias() = y - c_ * z_;
  z_.noalias() += k_ * innov_;
}

void SteadyStateKalman::predict(const Eigen::VectorXd& u, double v0) {
  const int n = model_.n(), nx = model_.nx();
  ud_ = u + z_.segment(nx, n);
  if (s_.model_substeps > 1) {  // the sub-stepped prediction model (include/r2r/prediction.hpp)
    const double h = dt_ / s_.model_substeps;
    for (int s = 0; s < s_.model_substeps; ++s) {
      model_.drift(z_.head(nx), ud_, v0, xn_);
      z_.head(nx) += h * xn_;
    }
    return;
  }
  model_.drift(z_.head(nx), ud_, v0, xn_);
  z_.head(nx) += dt_ * xn_;  // the model's Euler step, eq. (5) without noise
}

EstimatingController::EstimatingController(std::unique_ptr<Controller> inner, const LineModel& model, double dt,
                                           const ReferencePoint& op, EstimatorSettings settings)
    : inner_(std::move(inner)), model_(model), dt_(dt), s_(std::move(settings)) {
  if (!inner_) throw ConfigError("estimator: no inner controller");
  kf_ = std::make_unique<SteadyStateKalman>(model_, dt_, op.x(), op.u_eq, op.v0, s_);
  xh_.setZero(model_.nx());
  u_delayed_.setZero(model_.n());
  out_.u.setZero(model_.n());
  // The offset correction u - d_u must not leave the limits the inner controller holds its plan to
  // (found on real-slack-startup: mppi+kf emitted 75 N m against +-50).
  const TorqueBounds lim = inner_->torque_limits();
  const int n = model_.n();
  u_lo_.setConstant(n, -std::numeric_limits<double>::infinity());
  u_hi_.setConstant(n, std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i) {
    if (!lim.lo.empty()) u_lo_[i] = lim.lo[lim.lo.size() == 1 ? 0 : static_cast<std::size_t>(i)];
    if (!lim.hi.empty()) u_hi_[i] = lim.hi[lim.hi.size() == 1 ? 0 : static_cast<std::size_t>(i)];
  }
  // Nor the drive's rate limit the inner controller plans with (+drive / +effects: measured on
  // real-drive-limits, lmpc+effects+kf changed 0.28 N m per period against 0.10 allowed).
  const std::vector<double> rate = inner_->rate_limits();
  rate_step_.setConstant(n, std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i)
    if (!rate.empty()) rate_step_[i] = rate[rate.size() == 1 ? 0 : static_cast<std::size_t>(i)] * dt_;
  u_sent_.setZero(n);
}

void EstimatingController::reset() {
  inner_->reset();
  have_prev_ = false;
}

const ControlOutput& EstimatingController::step(const ControlInput& in) {
  const Eigen::VectorXd& y = *in.x;
  if (!state_is_valid(model_, y)) {
    // Bad measurement: keep the prediction (no correction) if there is one, else pass it through.
    if (!have_prev_) return inner_->step(in);
  } else if (!have_prev_) {
    kf_->reset(y);
  } else {
    kf_->correct(y);
  }
  xh_ = kf_->x_hat();
  ControlInput inner_in = in;
  inner_in.x = &xh_;
  const ControlOutput& o = inner_->step(inner_in);
  out_.status = o.status;
  out_.iterations = o.iterations;
  out_.cost = o.cost;
  out_.compute_time_s = o.compute_time_s;
  out_.u = o.u - kf_->d_u();
  for (int i = 0; i < out_.u.size(); ++i) {
    if (!std::isfinite(out_.u[i])) out_.u[i] = o.u[i];
    // The rate limit from the last torque sent (the first period: from the drive's history, the
    // reference's equilibrium torque, as the inner controller plans from), then the torque limits.
    const double prev = have_prev_ ? u_sent_[i] : in.reference[0].u_eq[i];
    if (std::isfinite(rate_step_[i]) && std::isfinite(prev))
      out_.u[i] = std::clamp(out_.u[i], prev - rate_step_[i], prev + rate_step_[i]);
    out_.u[i] = std::clamp(out_.u[i], u_lo_[i], u_hi_[i]);
  }
  u_sent_ = out_.u;
  // The inner controller's effects observer records what the drive gets, not its own command.
  inner_->command_sent(out_.u);
  if (s_.input_delay) {
    // The command of the previous period acts during this one (the first: the drive's history).
    if (!have_prev_) u_delayed_ = in.reference[0].u_eq;
    kf_->predict(u_delayed_, in.reference[0].v0);
    u_delayed_ = out_.u;
  } else {
    kf_->predict(out_.u, in.reference[0].v0);
  }
  have_prev_ = true;
  return out_;
}

}  // namespace r2r
