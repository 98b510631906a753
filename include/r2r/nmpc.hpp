#pragma once
// Nonlinear MPC reference (offline quality bound, not real-time): the full discrete model of
// eqs. (3)-(5) (noiseless) with the LMPC's cost, solved by Ipopt with multiple shooting and a warm
// start from the previous solution shifted by one step. docs/baselines.md.
//
//   min  sum_{k=1}^{H-1} ||x_k - x_ref,k||_Q + w_H ||x_H - x_ref,H||_Q + sum_{k=0}^{H-1} 1/2 du_k' R du_k
//   s.t. x_{k+1} = F(x_k, u_k, v0_k)  (eq. 5 without noise),  x_0 = measured,  u_min <= u_k <= u_max
// with du_k = u_k - u_eq[k]. Variables [u_0..u_{H-1}, x_1..x_H]. The Lagrangian Hessian is exact
// (F is bilinear: only the T_i v_i terms of eq. 3 have second derivatives).
// Only built when Ipopt is found (target r2r_nmpc, macro R2R_HAVE_NMPC). Unlike the other
// controllers, step() allocates (inside Ipopt); it still never throws.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"

namespace r2r {

struct NmpcSettings {
  int horizon = 9;                       ///< H (>= 2)
  std::vector<double> q;                 ///< diag Q (2N); empty = LmpcSettings::default_q
  double terminal_weight = 1.0;
  std::vector<double> du_max;            ///< Bryson, as LmpcSettings (empty = b J / R)
  double r_weight = 1.0, r_scale = 1.0;
  std::vector<double> u_min = {-50.0}, u_max = {50.0};  ///< [N m]; empty = none
  int max_iter = 200;                    ///< Ipopt iterations per step (deterministic cap; its iterate is used)
  /// Ipopt's max_cpu_time [s] per step (this Ipopt has no wall-time option); 0 = off (the default: a wall-time cap makes the torque
  /// depend on the machine's speed). On the cap the last iterate is used (status max_iterations).
  double time_limit_s = 0.0;
  double tol = 1e-8;                     ///< Ipopt tol
  int model_substeps = 1;                ///< prediction model sub-steps (include/r2r/prediction.hpp); > 1: L-BFGS Hessian
  void validate(int n) const;            ///< ConfigError naming nmpc.<field>
};

class LmpcController;
/// The NMPC settings that mirror an LMPC's (same Q, terminal weight, R, torque bounds and horizon):
/// how `r2r run -c nmpc` and the Python package build the NMPC from a scenario's [lmpc].
NmpcSettings nmpc_settings_like(const LmpcController& lmpc);

class NmpcController final : public Controller {
 public:
  NmpcController(const LineModel& model, double dt, NmpcSettings settings = {});
  ~NmpcController() override;
  std::string name() const override { return "nmpc"; }
  int n() const override;
  int horizon() const override;
  /// ipopt_status (last_ipopt_status()).
  void step_diagnostics(StepDiagnostics& out) const override;
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  /// False: Ipopt's linear solver (MUMPS) is not thread-safe. Every use of Ipopt here (construction,
  /// each solve, destruction) holds one process-wide mutex, so instances may live on any threads;
  /// the experiment runner also runs NMPC jobs one at a time.
  bool thread_safe() const override { return false; }
  TorqueBounds torque_limits() const override;
  /// Ipopt's return status of the last step (Ipopt::ApplicationReturnStatus as int).
  int last_ipopt_status() const;
  /// H x N planned torques of the last step [N m].
  const Eigen::MatrixXd& plan() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace r2r
