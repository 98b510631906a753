#pragma once
// Decentralised PI tension control, one loop per span, the way industrial lines are run
// (docs/baselines.md). Pairing: span i (between roller i-1 and roller i) is regulated by the
// torque of roller i, its downstream roller. By eq. (1), dT_i/dt = (E A / L_i)(v_i - v_{i-1}) + ...:
// the unwind speed v_0 is the exogenous line-speed master, so roller 1 is the only actuator that
// draws span 1, roller 2 then draws span 2 against roller 1, and so on; each roller's torque
// raises its own span's tension (positive gain) and the coupling it causes downstream (it
// unloads span i+1) is rejected by the next loop. The reverse pairing (span i by roller i-1)
// would leave span 1 without an actuator.
//
//   u_i = u_eq,i(ref) + kp_i e_i + I_i + kv_i (v_ref,i - v_i),   e_i = T_ref,i - T_i,
//   u_i saturated to [u_min, u_max]
//   I_i += dt (ki_i e_i)                               (clamping: frozen while saturated and e pushes further)
//   I_i += dt (ki_i e_i + (u_sat - u_unsat) / T_t)     (back-calculation)
// with the equilibrium torque of the current reference as feed-forward (holds the speeds of eq. 15
// and the set-point tensions when the errors are zero). The kv term is the proportional speed loop
// every industrial drive closes under its tension loop (roller i's own speed against its eq. 15
// reference); it damps the speed and stops a tension correction in one span from travelling down
// the line as a wave. kv = 0 gives the pure tension PI.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"

namespace r2r {

enum class AntiWindup {
  kClamping,         ///< conditional integration
  kBackCalculation,  ///< integrator tracks the saturated output with time constant tracking_time
};
const char* to_string(AntiWindup a);

struct PiSettings {
  /// Proportional gain [N m / N] (1 entry = all spans, or N). Default tuning: docs/baselines.md.
  std::vector<double> kp = {30.0};
  /// Integral gain [N m / (N s)] (1 entry or N).
  std::vector<double> ki = {10.0};
  /// Speed-loop gain [N m s / m] (1 entry or N); 0 = pure tension PI.
  std::vector<double> kv = {2000.0};
  /// Torque limits [N m] (absolute): empty = none, 1 entry = all rollers, or N entries.
  std::vector<double> u_min = {-50.0};
  std::vector<double> u_max = {50.0};
  AntiWindup anti_windup = AntiWindup::kBackCalculation;
  /// Back-calculation tracking time T_t [s]; 0 = T_i = kp / ki of each loop.
  double tracking_time = 0.0;
  bool feed_forward = true;  ///< add the reference's equilibrium torque
  /// Throws ConfigError naming the field (pi.<name>), value and rule. n = spans.
  void validate(int n) const;
};

class PiController final : public Controller {
 public:
  /// dt [s]: control period. Throws ConfigError on bad settings.
  PiController(const LineModel& model, double dt, PiSettings settings = {});
  std::string name() const override { return "pi"; }
  int n() const override { return n_; }
  int horizon() const override { return 1; }
  TorqueBounds torque_limits() const override { return {settings_.u_min, settings_.u_max}; }
  void reset() override;
  /// integrator_max_abs: max_i |I_i| [N m].
  void step_diagnostics(StepDiagnostics& out) const override;
  const ControlOutput& step(const ControlInput& in) override;
  const PiSettings& settings() const { return settings_; }
  /// Diameter-adapted gains of the rewind (the winder's last roller N; docs/baselines.md "PI on the
  /// rewind"): from then on, at a step whose ControlInput::rewind_radius r is > 0, roller N uses
  ///   kp_N s, ki_N s, kv_N s with s = (J(r) / J_N) (R_N / r)   (roller N's plant gain r / J(r),
  ///                                     scheduled so the loops keep the bandwidths tuned at R_N, J_N),
  ///   feed-forward u_eq,N + (r - R_N) T_ref,N + f v_ref,N (1/r - 1/R_N)   (holding torque at r),
  /// with J(r) = J_core + 1/2 pi rho w (r^4 - R_core^4) from the rewind's settings. R_N, J_N: the
  /// controller's line. A step with rewind_radius = 0 uses the fixed gains. Throws ConfigError
  /// (pi.rewind.*) on settings that fail RewindSettings' rules.
  void adapt_to_rewind(const RewindSettings& rewind);
  bool rewind_adapted() const { return rewind_.enabled; }
  /// The gains (kp, ki, kv) roller N would use at rewind radius r [m] (the fixed ones when not adapted).
  Eigen::Vector3d rewind_gains(double r) const;
  /// Integrator states I_i [N m].
  const Eigen::VectorXd& integrators() const { return integ_; }

 private:
  LineModel model_;
  double dt_;
  PiSettings settings_;
  int n_;
  Eigen::VectorXd kp_, ki_, kv_, u_min_, u_max_, tt_, integ_, u_last_;
  bool have_last_ = false;
  RewindSettings rewind_;  ///< enabled: the diameter-adapted gains of roller N
  ControlOutput out_;
};

}  // namespace r2r
