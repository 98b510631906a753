// The controllers' prediction model (include/r2r/prediction.hpp).
#include "r2r/prediction.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "r2r/error.hpp"

namespace r2r {
namespace {

void check_m(int m) {
  if (m < 1 || m > kMaxModelSubsteps)
    throw ConfigError("model_substeps: must be in [1, " + std::to_string(kMaxModelSubsteps) + "] (got " +
                      std::to_string(m) + ")");
}

// The operating point's rules, shared by the check and auto's search.
void check_point(const LineModel& model, const Eigen::VectorXd& x, double dt) {
  check::positive("dt", dt);
  if (x.size() != model.nx()) throw ConfigError("check_prediction: state has the wrong size");
}

// J_c = (A - I) / h for the step's Jacobian with any h (A is affine in h).
Eigen::MatrixXd continuous_jacobian(const LineModel& model, const Eigen::VectorXd& x, double v0) {
  Eigen::MatrixXd A, B;
  model.jacobians(x, v0, 1.0, A, B);
  A.diagonal().array() -= 1.0;
  return A;
}

std::vector<std::complex<double>> eigenvalues(const Eigen::MatrixXd& jc) {
  const Eigen::EigenSolver<Eigen::MatrixXd> es(jc, false);
  return {es.eigenvalues().begin(), es.eigenvalues().end()};
}

// The check of m sub-steps from the eigenvalues of J_c.
PredictionCheck evaluate(const std::vector<std::complex<double>>& lams, double dt, int m) {
  const double h = dt / m;
  PredictionCheck c;
  c.substeps = m;
  for (const std::complex<double>& lam : lams) {
    const std::complex<double> step = std::pow(1.0 + h * lam, m);
    const std::complex<double> exact = std::exp(lam * dt);
    c.spectral_radius = std::max(c.spectral_radius, std::abs(step));
    c.mode_error = std::max(c.mode_error, std::abs(step - exact));
    c.fastest_mode = std::max(c.fastest_mode, std::abs(lam));
    c.exact_radius = std::max(c.exact_radius, std::abs(exact));
  }
  return c;
}

bool good(const PredictionCheck& c) {
  const bool stable = c.spectral_radius <= std::max(1.0 + 1e-12, c.exact_radius + 1e-12);
  return stable && c.mode_error <= kModeErrorTolerance;
}

}  // namespace

PredictionCheck check_prediction(const LineModel& model, const Eigen::VectorXd& x, double v0, double dt, int m) {
  check_m(m);
  check_point(model, x, dt);
  const Eigen::MatrixXd jc = continuous_jacobian(model, x, v0);
  if (model.n() <= kDenseCheckSpans) return evaluate(eigenvalues(jc), dt, m);
  const double h = dt / m;
  PredictionCheck c;
  c.substeps = m;
  // Large lines: |lambda| <= Gershgorin's row bound; the period map's radius by power iteration
  // (its error bound then uses the Taylor remainder of one Euler sub-step per mode).
  double g = 0.0;
  for (int i = 0; i < jc.rows(); ++i) g = std::max(g, jc.row(i).cwiseAbs().sum());
  c.fastest_mode = g;
  const Eigen::MatrixXd step = Eigen::MatrixXd::Identity(jc.rows(), jc.cols()) + h * jc;
  Eigen::VectorXd v = Eigen::VectorXd::Ones(jc.rows()) / std::sqrt(static_cast<double>(jc.rows()));
  double log_growth = 0.0;
  const int iters = 200;
  for (int k = 0; k < iters; ++k) {
    for (int s = 0; s < m; ++s) v = step * v;
    const double nv = v.norm();
    if (!(nv > 0.0) || !std::isfinite(nv)) break;
    log_growth += std::log(nv);
    v /= nv;
  }
  c.spectral_radius = std::exp(log_growth / iters);
  const double z = g * h;
  c.mode_error = m * (std::exp(z) - 1.0 - z);  // m sub-steps, each off by at most e^{|h lambda|} - 1 - |h lambda|
  c.exact_radius = 1.0;
  return c;
}

PredictionCheck choose_prediction_substeps(const LineModel& model, const Eigen::VectorXd& x, double v0, double dt) {
  PredictionCheck c;
  if (model.n() <= kDenseCheckSpans) {
    // The eigenvalues do not depend on m: every count is checked, the smallest good one taken.
    check_point(model, x, dt);
    const std::vector<std::complex<double>> lams = eigenvalues(continuous_jacobian(model, x, v0));
    for (int m = 1; m <= kMaxModelSubsteps; ++m) {
      c = evaluate(lams, dt, m);
      if (good(c)) return c;
    }
  } else {
    // Large lines: each count needs its own power iteration; counts on a geometric grid.
    for (int m = 1; m <= kMaxModelSubsteps; m = m < 8 ? m + 1 : m + std::max(1, m / 8)) {
      c = check_prediction(model, x, v0, dt, m);
      if (good(c)) return c;
    }
  }
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "model_substeps: no sub-step count up to %d gives a stable and accurate prediction model at the "
                "reference's operating point (fastest mode %.4g 1/s, dt = %.4g s; with %d sub-steps: spectral "
                "radius %.4g, mode error %.3g); shorten the control period",
                kMaxModelSubsteps, c.fastest_mode, dt, c.substeps, c.spectral_radius, c.mode_error);
  throw ConfigError(buf);
}

void predict_period(const LineModel& model, const Eigen::VectorXd& x, const Eigen::VectorXd& u, double v0, double dt,
                    int m, Eigen::VectorXd& x_next, Eigen::MatrixXd* A, Eigen::MatrixXd* B, Eigen::VectorXd* e) {
  check_m(m);
  const int n = model.n(), nx = model.nx();
  const double h = dt / m;
  Eigen::MatrixXd ah, bh;
  Eigen::VectorXd d(nx);
  x_next = x;
  if (A) A->setIdentity(nx, nx);
  if (B) B->setZero(nx, n);
  if (e) e->setZero(nx);
  // dT_1/dv0 = -E_1 A_1 / L_1 (only span 1 sees the unwind speed).
  const double dv0 = -model.ea()(0) / model.params().L[0] * h;
  for (int s = 0; s < m; ++s) {
    if (A || B || e) {
      model.jacobians(x_next, v0, h, ah, bh);  // at the sub-step's start
      if (A) *A = ah * *A;
      if (B) *B = ah * *B + bh;
      if (e) {
        *e = ah * *e;
        (*e)(0) += dv0;
      }
    }
    model.drift(x_next, u, v0, d);
    x_next += h * d;
  }
}

}  // namespace r2r
