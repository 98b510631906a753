#pragma once
// The line effects as a controller models them (issue 19, docs/mppi.md "Rollouts with the line
// effects"): which effects a rollout holds, and the reconstruction of their hidden states from
// what a line can know (its measurements and its own commands).
//
//   hidden state            reconstructed from
//   applied torque (lag)    the command history through the drive's delay, rate limit and lag
//                           (deterministic: exact while the drive model is the plant's)
//   slack length            the virtual tension T^v integrated from the measured speeds while the
//                           load cell reads zero (T^v = measured T while it reads > 0)
//   rewind radius           as measured (ControlInput::rewind_radius: the winder's diameter
//                           calculation)
//   backlash twist, motor   by default the plant's encoders measure the roller (load) speeds
//   speed                   only: the shaft is taken as loaded in contact, w_m = w_l and
//                           d = alpha sign(u) + u / k with u the reconstructed applied torque (the
//                           plant's own initial state). With [effects.backlash] motor_encoder = true
//                           (the servo drive's own encoder on the motor, ControlInput::motor_speed):
//                           w_m as measured and d integrated from the loaded initial state,
//                           d += dt (w_m - v / R) per period (with encoder counts the measured
//                           speeds are count differences, so the sum is the count difference of
//                           motor and roller: exact to two counts; exact speeds: trapezoid)
//
// "+oracle" (EffectsObserver with oracle = true): the plant's TRUE hidden states instead
// (ControlInput::plant_effects, filled by the simulation only): an upper bound that no real line
// has. The virtual tension of a slack span (T^v <= 0) is the plant's; a taut span keeps the
// load cell's reading, as without the oracle (the measurement is no hidden state).
#include <Eigen/Dense>

#include "r2r/controller.hpp"
#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"

namespace r2r {

/// The effects that change a rollout's dynamics: slack, a lag > 0 on some roller, rewind,
/// backlash. (The measurement is no dynamics; the drive's rate limit and delay are planned with as
/// under "+drive", MppiSettings::rate_limit / input_delay.)
bool rollout_effects_any(const LineEffects& fx);
/// fx with only what rollout_effects_any looks at (measurement, rate limit and delay removed).
LineEffects rollout_effects(const LineEffects& fx);

/// Explicit-Euler sub-steps per control period dt that a rollout with fx needs: 1, or with backlash
/// the smallest m with h = dt / m <= c / (2 k): the shaft's relative mode (stiffness k, damping c,
/// both over J_m and J_l) then decays under explicit Euler (it is stable for h < c / k only).
/// Throws ConfigError for backlash with damping = 0 (no explicit-Euler step is stable).
int effects_min_substeps(const LineEffects& fx, double dt);

/// The effects' hidden state at the start of a control period.
struct EffectsState {
  Eigen::VectorXd tension;      ///< N: virtual tension T^v [N] (= T while taut)
  Eigen::VectorXd applied;      ///< N: torque acting at the start of the period [N m] (the lag's state)
  double rewind_radius = 0.0;   ///< [m] (0 without a rewind roll)
  Eigen::VectorXd motor_speed;  ///< per backlash roller (LineEffects::backlash.rollers order) [rad/s]
  Eigen::VectorXd twist;        ///< per backlash roller [rad]
};

/// Reconstructs EffectsState step by step. Call update() at the start of each control step (with
/// the measurement the controller sees) and commanded() with the torque it then sends.
class EffectsObserver {
 public:
  /// line: the controller's line (its model); fx: the plant's effects (all of them: the drive's
  /// delay and rate limit shape the applied torque); dt: the control period.
  /// oracle: "+oracle", update(in) returns the plant's true hidden states (in.plant_effects).
  EffectsObserver(const LineParams& line, const LineEffects& fx, double dt, bool oracle = false);
  void reset();
  /// y: measured [T, v] (size 2N); rewind_radius: measured; v0: the unwind speed of the period
  /// now starting (the reference's: an exogenous known speed, held over the period);
  /// motor_speed: the measured motor speeds of the backlash rollers (motor_encoder; null: none).
  const EffectsState& update(const Eigen::VectorXd& y, double rewind_radius, double v0,
                             const Eigen::VectorXd* motor_speed = nullptr);
  /// update() with what the controller sees (in.x, in.rewind_radius, in.reference[0].v0,
  /// in.motor_speed); under oracle the plant's hidden states (in.plant_effects) in place of the
  /// reconstruction (which is still run, so that the command history stays current).
  /// Needs usable(in).
  const EffectsState& update(const ControlInput& in);
  /// False when update(in) cannot run: the oracle without in.plant_effects (or of the wrong size).
  bool usable(const ControlInput& in) const;
  bool oracle() const { return oracle_; }
  /// The command sent for the period now starting (a wrapper's command_sent() replaces it).
  void commanded(const Eigen::VectorXd& u);
  /// What the last update() returned (the oracle's state under oracle).
  const EffectsState& state() const { return oracle_ ? o_ : s_; }

 private:
  LineParams p_;
  LineEffects fx_;
  double dt_;
  int n_;
  bool oracle_ = false;
  bool started_ = false, have_cmd_ = false, have_twist_ = false;
  EffectsState s_, o_;
  Eigen::VectorXd cmd_, cmd_prev_, urate_, y_prev_, wm_prev_;
  double v0_prev_ = 0.0;
};

}  // namespace r2r
