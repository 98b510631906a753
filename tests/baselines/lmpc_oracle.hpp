#pragma once
// An independent LMPC prediction for tests, written from docs/baselines.md rather than from
// src/core/lmpc*.cpp: the discrete model linearised at reference[0]'s equilibrium with the affine
// parts taken from LineModel::step itself (drift c = step(x_e, u_e) - x_e; the unwind-speed column
// by differencing step() in v0, which enters it linearly), the prediction matrix Gamma built block
// by block from A^m B, and a reference that may move inside the horizon:
//   dx_0 = x - x_e,  dx_{k+1} = A dx_k + B (u_eq(ref_k) - u_e + du_k) + (v0(ref_k) - v0_e) e_v0 + c,
//   e_k = dx_k - (x_ref(ref_k) - x_e),  k = 1..H,  ref_k = ref[min(k, size - 1)],
//   J = sum_k w_k e_k' Q e_k + 1/2 du' R du  (+ lmpc-l1: q_L1 w_k |e_T| + eps/2 e_T^2).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/qp.hpp"
#include "r2r/reference.hpp"

namespace r2r::test {

struct LmpcPrediction {
  int n = 0, nx = 0, H = 0;
  Eigen::MatrixXd gamma;   ///< (nx H) x (n H): e = e_free + gamma du
  Eigen::VectorXd e_free;  ///< (nx H) tracking errors of the free response (du = 0), k = 1..H
  Eigen::VectorXd qbar;    ///< (nx H) w_k Q
  Eigen::VectorXd wk;      ///< (H) w_k (terminal weight at k = H)
  Eigen::VectorXd rbar;    ///< (n H)
  Eigen::VectorXd u_eq;    ///< (n H) u_eq(ref_k), k = 0..H-1

  Eigen::VectorXd errors(const Eigen::VectorXd& du) const { return e_free + gamma * du; }
  /// du of an absolute H x N plan.
  Eigen::VectorXd du_of(const Eigen::MatrixXd& plan) const {
    Eigen::VectorXd du(n * H);
    for (int k = 0; k < H; ++k) du.segment(k * n, n) = plan.row(k).transpose() - u_eq.segment(k * n, n);
    return du;
  }
  double quadratic_cost(const Eigen::VectorXd& du) const {
    const Eigen::VectorXd e = errors(du);
    return e.dot(qbar.cwiseProduct(e)) + 0.5 * du.dot(rbar.cwiseProduct(du));
  }
  double l1_cost(const Eigen::VectorXd& du, double q_l1, double eps) const {
    const Eigen::VectorXd e = errors(du);
    double c = quadratic_cost(du);
    for (int k = 0; k < H; ++k)
      for (int i = 0; i < n; ++i) {
        const double et = e(k * nx + i);
        c += q_l1 * wk(k) * std::abs(et) + 0.5 * eps * et * et;
      }
    return c;
  }
  /// The unconstrained minimiser of the quadratic cost (no torque limits).
  Eigen::VectorXd unconstrained() const {
    const Eigen::MatrixXd Hd = 2.0 * gamma.transpose() * qbar.asDiagonal() * gamma + Eigen::MatrixXd(rbar.asDiagonal());
    return -Hd.ldlt().solve(2.0 * gamma.transpose() * qbar.asDiagonal() * e_free);
  }
  /// The lmpc-l1 QP in the variables [du (n H), s (n H)], 1/2 z'Hz + g'z with eps/2 s^2 on the
  /// slacks, rows e_T +- s, the torque limits as bounds (built here, for an independent solver).
  qp::QpProblem l1_qp(double q_l1, double eps, double u_min, double u_max) const {
    const int nu = n * H;
    qp::QpProblem p;
    p.H = Eigen::MatrixXd::Zero(2 * nu, 2 * nu);
    p.H.topLeftCorner(nu, nu) = 2.0 * gamma.transpose() * qbar.asDiagonal() * gamma + Eigen::MatrixXd(rbar.asDiagonal());
    p.H.bottomRightCorner(nu, nu).diagonal().setConstant(eps);
    p.g = Eigen::VectorXd::Zero(2 * nu);
    p.g.head(nu) = 2.0 * gamma.transpose() * qbar.asDiagonal() * e_free;
    for (int k = 0; k < H; ++k) p.g.segment(nu + k * n, n).setConstant(q_l1 * wk(k));
    p.lb = Eigen::VectorXd::Constant(2 * nu, -1e20);
    p.ub = Eigen::VectorXd::Constant(2 * nu, 1e20);
    for (int j = 0; j < nu; ++j) {
      p.lb(j) = u_min - u_eq(j);
      p.ub(j) = u_max - u_eq(j);
    }
    p.A = Eigen::MatrixXd::Zero(2 * nu, 2 * nu);
    p.lA.resize(2 * nu);
    p.uA.resize(2 * nu);
    for (int k = 0; k < H; ++k)
      for (int i = 0; i < n; ++i) {
        const int b = k * n + i;
        const auto row = gamma.row(k * nx + i);
        const double ef = e_free(k * nx + i);
        p.A.row(2 * b).head(nu) = row;  // e + s >= 0
        p.A(2 * b, nu + b) = 1.0;
        p.lA(2 * b) = -ef;
        p.uA(2 * b) = 1e20;
        p.A.row(2 * b + 1).head(nu) = row;  // e - s <= 0
        p.A(2 * b + 1, nu + b) = -1.0;
        p.lA(2 * b + 1) = -1e20;
        p.uA(2 * b + 1) = -ef;
      }
    return p;
  }
};

inline LmpcPrediction lmpc_prediction(const LineModel& model, double dt, const Eigen::VectorXd& x,
                                      std::span<const ReferencePoint> ref, int H, const Eigen::VectorXd& q,
                                      const Eigen::VectorXd& r, double terminal_weight) {
  LmpcPrediction p;
  const int n = model.n(), nx = 2 * n;
  p.n = n;
  p.nx = nx;
  p.H = H;
  auto at = [&](int k) -> const ReferencePoint& {
    return ref[static_cast<std::size_t>(std::min<int>(k, static_cast<int>(ref.size()) - 1))];
  };
  const ReferencePoint& r0 = at(0);
  const Eigen::VectorXd xe = r0.x();
  Eigen::MatrixXd A, B;
  model.jacobians(xe, r0.v0, dt, A, B);
  const Eigen::VectorXd s0 = model.step(xe, r0.u_eq, r0.v0, dt);
  const Eigen::VectorXd c = s0 - xe;
  const Eigen::VectorXd ev0 = model.step(xe, r0.u_eq, r0.v0 + 1.0, dt) - s0;
  p.gamma = Eigen::MatrixXd::Zero(nx * H, n * H);
  for (int k = 1; k <= H; ++k)
    for (int j = 0; j < k; ++j) {
      Eigen::MatrixXd P = B;
      for (int m = 0; m < k - 1 - j; ++m) P = A * P;
      p.gamma.block((k - 1) * nx, j * n, nx, n) = P;
    }
  p.e_free.resize(nx * H);
  p.qbar.resize(nx * H);
  p.wk.resize(H);
  p.rbar.resize(n * H);
  p.u_eq.resize(n * H);
  Eigen::VectorXd dx = x - xe;
  for (int k = 0; k < H; ++k) {
    const ReferencePoint& rk = at(k);
    dx = A * dx + B * (rk.u_eq - r0.u_eq) + (rk.v0 - r0.v0) * ev0 + c;
    p.e_free.segment(k * nx, nx) = dx - (at(k + 1).x() - xe);
    p.wk(k) = k + 1 == H ? terminal_weight : 1.0;
    p.qbar.segment(k * nx, nx) = p.wk(k) * q;
    p.rbar.segment(k * n, n) = r;
    p.u_eq.segment(k * n, n) = rk.u_eq;
  }
  return p;
}

}  // namespace r2r::test
