#pragma once
// Private to r2r_core: the plant's integrator when line effects are on (include/r2r/line_effects.hpp,
// docs/model.md "Line effects"). The extended state z holds
//   [T^v_1..T^v_N, v_1..v_N, (R_N if rewind), (theta_1..theta_N if encoders), (w_m, d per backlash roller)]
// with T^v the virtual tension (= T while the web is taut, the slack length when negative and
// slack is on).
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "r2r/effects_model.hpp"
#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"

namespace r2r::detail {

/// The backlash shaft's torque [N m] for twist d [rad] and twist rate dd = w_m - w_l [rad/s]
/// (docs/model.md "Backlash"): zero inside the dead band |d| <= gap; in contact the spring and
/// damper k dz(d) + c dd, limited so that it never has the sign opposite to the twist (a shaft
/// in contact can push but not pull: when the gap reopens faster than the spring relaxes, the
/// contact is lost instead; Nordin & Gutman 2002, "physical model").
double backlash_shaft_torque(const BacklashSettings& bl, double d, double dd);

class EffectsPlant {
 public:
  EffectsPlant(const LineModel& model, const LineEffects& fx, bool rk4, int substeps, bool noise,
               std::uint64_t seed);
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

 private:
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
};

}  // namespace r2r::detail
