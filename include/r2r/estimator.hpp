#pragma once
// State and disturbance estimation for every controller (docs/model.md, "Estimator").
//
// A steady-state Kalman filter on the controllers' line model, augmented with disturbance states
// (the standard offset-free disturbance model, Muske & Badgwell 2002, Pannocchia & Rawlings 2003):
//   x+  = f_d(x, u + d_u, v0)          (the model's discrete step, eq. 5, noiseless)
//   d_u+ = d_u,  d_y+ = d_y            (random walks: input torque offsets, speed-sensor offsets)
//   y   = [T; v + d_y]                 (load cells, encoders)
// n_d = N + N = n_y, and the augmented pair is observable for every line (docs/model.md), so at a
// closed-loop steady state the innovation is zero: the estimated tensions equal the measured ones.
// The gain K is the steady-state (a-priori Riccati) gain of the linearisation at the first
// reference point; prediction uses the nonlinear model.
//
// EstimatingController wraps any controller: the inner one sees x_hat instead of the measurement,
// and the estimated input disturbance is subtracted from its torque (u = u_inner - d_u), so a
// controller that is offset-free on its own model becomes offset-free on the plant.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"

namespace r2r {

struct EstimatorSettings {
  /// [N] load-cell noise sigma assumed by the filter (1 or N entries); the R of the tension channels.
  std::vector<double> tension_sigma = {0.05};
  /// [m/s] speed-measurement noise sigma (1 or N); default 0: use the model noise floor below.
  std::vector<double> speed_sigma = {1e-4};
  double tension_process_sigma = 0.05;  ///< [N] per step, model error of the tension equations
  double speed_process_scale = 1.0;     ///< x b_i sqrt(dt): the velocity noise of eq. (2) per step
  double disturbance_sigma = 0.05;      ///< [N m] per step random walk of d_u (slowest filter mode < 1 s on the paper line)
  double offset_sigma = 1e-5;           ///< [m/s] per step random walk of d_y
  bool output_offset = true;            ///< include d_y (needed for offset-free tensions, see above)
  /// The drive applies each command one period late ([effects.drive] delay): the time update uses
  /// the previous command (reference[0]'s equilibrium torque at the first step). Set by "+kf" for
  /// an inner controller that plans with the delay ("+drive"). Off by default.
  bool input_delay = false;
  int riccati_iterations = 60;          ///< cap of the doubling iterations (quadratic convergence)
  double riccati_tolerance = 1e-13;     ///< relative change of P that ends it
  /// Throws ConfigError naming "estimator.<field>" and the rule. n = rollers.
  /// Sub-steps of the filter's prediction model per period (include/r2r/prediction.hpp; set
  /// from a scenario's [controller] model_substeps, like the controllers'); 1 = eq. (5).
  int model_substeps = 1;
  void validate(int n) const;
};

class SteadyStateKalman {
 public:
  /// Linearises at (x_op, u_op, v0_op) and solves the Riccati equation. Throws ConfigError if it
  /// does not converge.
  SteadyStateKalman(const LineModel& model, double dt, const Eigen::VectorXd& x_op, const Eigen::VectorXd& u_op,
                    double v0_op, EstimatorSettings settings);
  int nx() const { return model_.nx(); }
  int na() const { return na_; }  ///< augmented dimension
  /// x_hat = measurement, disturbances 0.
  void reset(const Eigen::VectorXd& y);
  /// Measurement update with y (2N).
  void correct(const Eigen::VectorXd& y);
  /// Time update with the applied torque u and unwind speed v0 over one period.
  void predict(const Eigen::VectorXd& u, double v0);
  Eigen::Ref<const Eigen::VectorXd> x_hat() const { return z_.head(model_.nx()); }
  Eigen::Ref<const Eigen::VectorXd> d_u() const { return z_.segment(model_.nx(), model_.n()); }
  Eigen::Ref<const Eigen::VectorXd> d_y() const;
  const Eigen::MatrixXd& gain() const { return k_; }           ///< K (na x 2N), a-priori form
  const Eigen::MatrixXd& covariance() const { return p_; }     ///< steady a-priori P
  const Eigen::MatrixXd& a_aug() const { return a_; }
  const Eigen::MatrixXd& c_aug() const { return c_; }
  const Eigen::MatrixXd& q_aug() const { return q_; }
  const Eigen::MatrixXd& r_meas() const { return r_; }
  int riccati_iterations() const { return iters_; }
  /// Max-abs residual of the a-priori DARE P = A (P - P C'(C P C' + R)^-1 C P) A' + Q, relative to |P|.
  double riccati_residual() const;

 private:
  LineModel model_;
  double dt_;
  EstimatorSettings s_;
  int na_;
  Eigen::MatrixXd a_, c_, q_, r_, p_, k_;
  Eigen::VectorXd z_, innov_, xn_, ud_, empty_;
  int iters_ = 0;
};

class EstimatingController final : public Controller {
 public:
  /// op: the operating point of the filter's linearisation (e.g. the reference at t = 0).
  EstimatingController(std::unique_ptr<Controller> inner, const LineModel& model, double dt,
                       const ReferencePoint& op, EstimatorSettings settings = {});
  std::string name() const override { return inner_->name() + "+kf"; }
  int n() const override { return inner_->n(); }
  int horizon() const override { return inner_->horizon(); }
  void step_diagnostics(StepDiagnostics& out) const override { inner_->step_diagnostics(out); }
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  bool thread_safe() const override { return inner_->thread_safe(); }
  const Controller* instance() const override { return inner_->instance(); }
  TorqueBounds torque_limits() const override { return inner_->torque_limits(); }
  std::vector<double> rate_limits() const override { return inner_->rate_limits(); }
  void command_sent(const Eigen::VectorXd& u) override { inner_->command_sent(u); }
  const SteadyStateKalman* filter() const { return kf_.get(); }
  const Controller& inner() const { return *inner_; }

 private:
  std::unique_ptr<Controller> inner_;
  LineModel model_;
  double dt_;
  EstimatorSettings s_;
  std::unique_ptr<SteadyStateKalman> kf_;
  Eigen::VectorXd xh_, u_delayed_;  // u_delayed_: the command acting now (input_delay)
  Eigen::VectorXd u_lo_, u_hi_;     // the inner controller's torque limits (-inf/+inf: none)
  Eigen::VectorXd rate_step_;       // the inner's rate limit times dt (+inf: none)
  Eigen::VectorXd u_sent_;          // the last torque sent (the rate limit's reference)
  double v0_prev_ = 0.0;
  bool have_prev_ = false;
  ControlOutput out_;
};

}  // namespace r2r
