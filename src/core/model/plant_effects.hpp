#pragma once
// Private to r2r_core: the plant's integrator when line effects are on (include/r2r/line_effects.hpp,
// docs/model.md "Line effects"). The extended state z holds
//   [T^v_1..T^v_N, v_1..v_N, (R_N if rewind), (theta_1..theta_N if encoders), (w_m, d per backlash roller),
//    then the layouts' states (docs/model.md "Line layouts"): (x, x' of the dancer), (v_0, R_0, int e of a
//    tension-controlled unwind), (int e of a tension-controlled rewind), (int e of a lead roll)]
// with T^v the virtual tension (= T while the web is taut, the slack length when negative and
// slack is on).
#include <Eigen/Dense>
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "r2r/effects_model.hpp"
#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/line_layout.hpp"

namespace r2r::detail {

/// The backlash shaft's torque [N m] for twist d [rad] and twist rate dd = w_m - w_l [rad/s]
/// (docs/model.md "Backlash"): zero inside the dead band |d| <= gap; in contact the spring and
/// damper k dz(d) + c dd, limited so that it never has the sign opposite to the twist (a shaft
/// in contact can push but not pull: when the gap reopens faster than the spring relaxes, the
/// contact is lost instead; Nordin & Gutman 2002, "physical model").
double backlash_shaft_torque(const BacklashSettings& bl, double d, double dd);

/// Roller i's command of one period of dt through the drive's delay and slew-rate limit, as the
/// plant applies it (EffectsPlant::advance) and the observer mirrors it (EffectsObserver): under
/// delay the period before's command, then within rate_limit dt of the last limited torque. prev
/// (the command) and last (the limited torque) are updated; the current loop's lag follows the result.
inline double drive_command(const DriveSettings& d, int i, double cmd, double& prev, double& last, double dt) {
  double u = d.delay ? prev : cmd;
  prev = cmd;
  const double rl = per_roller_value(d.rate_limit, i);
  if (rl > 0.0) u = std::clamp(u, last - rl * dt, last + rl * dt);
  last = u;
  return u;
}

class EffectsPlant {
 public:
  EffectsPlant(const LineModel& model, const LineEffects& fx, bool rk4, int substeps, bool noise,
               std::uint64_t seed, const LineLayout& layout = {});
  void reset(const Eigen::VectorXd& x0);
  /// One control period with command u_cmd; k = the period index (noise counters).
  void advance(const Eigen::VectorXd& u_cmd, double v0, double dt, long k);

  /// Sets the whole state (the MPPI oracle's rollouts, mppi/reference.cpp): z (extended) and the
  /// torque acting now (the lag's state; also the rate limiter's and the delay's last values).
  void set_extended(const Eigen::VectorXd& z, const Eigen::VectorXd& applied);
  const Eigen::VectorXd& state() const { return x_; }       ///< physical [T, v]
  const Eigen::VectorXd& measured() const { return y_; }    ///< what the controllers see
  const Eigen::VectorXd& applied() const { return ua_; }    ///< torque applied over the last period
  const Eigen::VectorXd& extended() const { return z_; }
  double rewind_radius() const;                             ///< 0 without a rewind roll
  /// Measured motor speeds per backlash roller ([effects.backlash] motor_encoder; else empty).
  const Eigen::VectorXd& measured_motor_speed() const { return ym_; }
  /// The true hidden states (tension = the virtual tension T^v; Plant::true_effects).
  void true_effects(EffectsState& out) const;
  double rewind_inertia() const;                            ///< 0 without a rewind roll
  /// The continuous drift of z for applied torque u (exposed for tests).
  void derivative(const Eigen::VectorXd& z, const Eigen::VectorXd& u, double v0, Eigen::VectorXd& dz) const;

  // ---- line layouts (docs/model.md "Line layouts"; include/r2r/line_layout.hpp) ----
  void set_layout_reference(const Eigen::VectorXd& T_ref, const Eigen::VectorXd& v_ref);
  std::vector<std::string> layout_output_names() const;
  Eigen::VectorXd layout_outputs() const;
  /// The torque acting on roller i (0-based) in state z: a layout's local loop where one drives it
  /// (limited to its torque_max), else u (the command after the drive effects).
  double layout_torque(const Eigen::VectorXd& z, int i, double u, double v0) const;
  /// The unwind's torque u_0 (tension-controlled unwind; 0 without).
  double unwind_torque(const Eigen::VectorXd& z) const;
  int layout_offset() const { return ily_; }  ///< first layout state in z (-1: none)

 private:
  // The layouts' parts of derivative(): the dancer span's tension row, the layout states' rates.
  void layout_derivative(const Eigen::VectorXd& z, double v0, Eigen::VectorXd& dz) const;
  void layout_reset(const Eigen::VectorXd& x0);
  void layout_end_stops();  // the dancer's end stops after each sub-step
  double loop_torque(const Eigen::VectorXd& z, int which, double v0, double* raw) const;  // 0 unwind, 1 rewind, 2 lead

  double radius(const Eigen::VectorXd& z, int i) const;
  double tension(const Eigen::VectorXd& z, int i) const;  // physical, T_0 = T_{N+1} = 0 outside
  void update_outputs(long k, double dt);

  LineModel model_;
  LineEffects fx_;
  bool rk4_;
  int m_, n_;
  bool noise_;
  std::uint64_t seed_;
  int ir_ = -1, ith_ = -1, ibl_ = -1;     // offsets in z (-1: absent)
  std::vector<int> bl_slot_;              // per roller: backlash slot or -1
  Eigen::VectorXd z_, k1_, k2_, k3_, k4_, tmp_, x_, y_, ua_, ucmd_prev_, urate_, target_;
  std::vector<double> counts_;            // encoder counts at the last sample (whole numbers)
  Eigen::VectorXd ym_;                    // measured motor speeds (motor_encoder), per backlash roller
  std::vector<double> counts_m_;          // the motor encoders' counts at the last sample
  bool encoders_ = false;
  LineLayout ly_;
  int ily_ = -1, idn_ = -1, iuw_ = -1, irl_ = -1, ild_ = -1;  // layout offsets in z (-1: absent)
  bool overrides_ = false;                                    // a local loop drives a roller
  Eigen::VectorXd lref_T_, lref_v_;                           // the local loops' set-points
  double v0_last_ = 0.0;                                      // the unwind speed input of the last period
};

}  // namespace r2r::detail
