#pragma once
// Start-up from slack, the sequence lines use (docs/baselines.md "Start-up from slack"): the drives
// take the slack up in speed control at a crawl, then the line switches to tension control.
// A wrapper for any controller (the `+startup` suffix of make_controller):
//   take-up:  roller i runs in speed control, u_i = u_hold,i + kv (v_ref,i + c_i - v_i), with
//             c_i = crawl_speed while span i is slack (T_i < take_up_tension, default 10 % of
//             T_ref,i) and 0 once it is taut, and u_hold = LineModel::equilibrium_torque(T, v_ref)
//             at the *measured* tensions (the torque that holds them); clamped to the inner
//             controller's torque limits;
//   switch:   once every span has been taut for hold_steps consecutive steps, every later step is
//             the inner controller's (it was reset with the wrapper and sees the line from then on).
#include <memory>
#include <string>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"

namespace r2r {

struct StartupSettings {
  double crawl_speed = 0.005;   ///< [m/s] a slack span's downstream roller runs this much faster (> 0)
  double take_up_fraction = 0.1;  ///< a span is taut from this fraction of its reference on (0, 1]
  double kv = 2000.0;           ///< [N m s/m] the take-up speed loop's gain (the PI's default kv, > 0)
  int hold_steps = 5;           ///< steps every span must stay taut before the switch (>= 1)
  /// Throws ConfigError naming "startup.<field>" and the rule.
  void validate() const;
};

class StartupSequence final : public Controller {
 public:
  /// Throws ConfigError for a null inner controller or bad settings.
  StartupSequence(std::unique_ptr<Controller> inner, const LineModel& model, StartupSettings settings = {});
  std::string name() const override { return inner_->name() + "+startup"; }
  int n() const override { return inner_->n(); }
  int horizon() const override { return inner_->horizon(); }
  /// The inner controller's, then tension_control (0/1).
  void step_diagnostics(StepDiagnostics& out) const override;
  void reset() override;
  const ControlOutput& step(const ControlInput& in) override;
  bool thread_safe() const override { return inner_->thread_safe(); }
  const Controller* instance() const override { return inner_->instance(); }
  TorqueBounds torque_limits() const override { return inner_->torque_limits(); }
  std::vector<double> rate_limits() const override { return inner_->rate_limits(); }
  void command_sent(const Eigen::VectorXd& u) override {
    if (switched_) inner_->command_sent(u);
  }
  /// True once the switch to tension control happened (since reset()).
  bool tension_control() const { return switched_; }
  /// [s] time of the switch (NaN before it).
  double switch_time() const { return switch_time_; }
  const Controller& inner() const { return *inner_; }

 private:
  std::unique_ptr<Controller> inner_;
  LineModel model_;
  StartupSettings s_;
  bool switched_ = false;
  int taut_steps_ = 0;
  double switch_time_;
  ControlOutput out_;
  Eigen::VectorXd hold_;      // the holding torque of the last take-up step (step() does not allocate)
  Eigen::VectorXd lo_, hi_;  // the inner controller's torque limits per roller (+-inf: none), read once
};

}  // namespace r2r
