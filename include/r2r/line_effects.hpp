#pragma once
// Real-line effects of the simulated plant (docs/model.md, "Line effects"), each optional and OFF
// by default: with every effect off the plant integrates exactly the paper's eqs. (1)-(2).
//   slack        T = max(0, .) with the slack length taken up before tension builds
//   drive        torque rate limit, first-order current-loop lag, one-period actuation delay
//   measurement  load-cell noise per span, encoder quantisation of the roller speeds
//   rewind       a winding roll as the last roller: radius and inertia follow the wound web
//   backlash     a dead band (and a compliant shaft) between a motor and its roller
// Controllers see the measurement; metrics and Trajectory::x hold the true (physical) state.
#include <vector>

#include "r2r/line.hpp"

namespace r2r {

/// Largest accepted effects.measurement.encoder_counts (a 32-bit count per revolution). With it the
/// counts are held as exact integers in doubles (|count| < 2^53) for any angle below 2^21 * 2 pi rad,
/// and their difference never overflows (docs/scenarios.md, "Line effects").
inline constexpr double kMaxEncoderCounts = 4294967296.0;

/// Slack web: span i carries a virtual tension T_i^v = E_i A_i xi_i (xi: the strain of the
/// unstretched web length in the span). The physical tension is T_i = max(0, T_i^v); while
/// T_i^v < 0 the span holds the slack length -T_i^v L_i / (E_i A_i) [m], which the rollers have to
/// take up again before tension builds.
struct SlackSettings {
  bool enabled = false;
};

/// Drive realism per roller (entries: 1 value for all rollers or N). 0 = that effect off.
struct DriveSettings {
  std::vector<double> rate_limit;  ///< [N m/s] max |du/dt| of the applied torque (> 0), 0 = none
  std::vector<double> lag;         ///< [s] time constant tau of the current loop (0 .. kMaxLag), 0 = none
  static constexpr double kMaxLag = 10.0;  ///< [s] a current loop slower than this is not a drive
  bool delay = false;              ///< the command of period k acts in period k+1
  bool enabled() const;
};

/// Measurement seen by the controllers. Noise draws: Philox stream 1, counters (step, 0, span),
/// independent of the plant noise (stream 0) and the same for every controller.
struct MeasurementSettings {
  std::vector<double> tension_sigma;   ///< [N] load-cell noise sigma per span (>= 0), 0 = exact
  std::vector<double> encoder_counts;  ///< counts per revolution per roller (>= 16), 0 = exact speed
  bool enabled() const;
};

/// The last roller N is a rewind roll: R_N and J_N follow the wound web.
///   dR/dt = h v_N / (2 pi R),   J = J_core + 1/2 pi rho w (R^4 - R_core^4)
///   J dw/dt = -R T_N + u - f w - (dJ/dt) w   (w = v_N / R)
/// The unwind (roller 0) stays an exogenous surface-speed source (docs/model.md says why).
struct RewindSettings {
  bool enabled = false;
  double thickness = 1e-4;     ///< h [m] web thickness (> 0)
  double density = 1400.0;     ///< rho [kg/m^3] (> 0)
  double width = 0.12;         ///< w [m] (> 0)
  double core_radius = 0.04;   ///< R_core [m] (> 0)
  double core_inertia = 0.95;  ///< J_core [kg m^2] (> 0): inertia of core, shaft and motor
  double radius = 0.04;        ///< R(0) [m] (>= core_radius)
};

/// Backlash between motor and roller i (after Dwivedula and Pagilla 2013): motor inertia
/// J_m = motor_fraction J_i, roller J_l = (1 - motor_fraction) J_i, a shaft of stiffness k and
/// damping c with a dead band of half-width alpha on the twist d = theta_m - theta_l:
///   tau_s = k dz(d) + c (w_m - w_l) [|d| > alpha],  dz(d) = d - alpha sign(d) if |d| > alpha, else 0.
struct BacklashSettings {
  std::vector<int> rollers;     ///< 1-based rollers with backlash (empty = off)
  double gap = 0.0;             ///< alpha [rad] half-width of the dead band (>= 0)
  double stiffness = 1e3;       ///< k [N m/rad] (> 0)
  double damping = 5.0;         ///< c [N m s/rad] (>= 0)
  double motor_fraction = 0.1;  ///< J_m / J_i, in (0, 1)
  /// A motor encoder on each backlash roller (a servo drive's own encoder sits on the motor; the
  /// roller encoders measure the load side): Plant::measured_motor_speed, counted with the
  /// roller's effects.measurement.encoder_counts where set, else exact. Off: roller speeds only.
  bool motor_encoder = false;
  bool enabled() const { return !rollers.empty(); }
};

struct LineEffects {
  SlackSettings slack;
  DriveSettings drive;
  MeasurementSettings measurement;
  RewindSettings rewind;
  BacklashSettings backlash;
  /// True if any effect changes the plant's dynamics or measurement.
  bool any() const;
  /// Throws ConfigError naming the field ("effects.drive.lag[2]", ...) and rule. n = rollers.
  /// Includes the derived quantities that need no line: the rewind inertia J(R) and its rate over
  /// R in [core_radius, 10 m] at the state's speed bound, the core's R/J and R^2/J.
  void validate(int n) const;
  /// validate(n) plus what the effects derive with the plant's line (and, for dt > 0, the control
  /// period), with the rules of a state (state_is_valid): finite, |T| < E*A, |v| < kMaxSpeed.
  ///   measurement: tension_sigma[i] < E_i A_i; one encoder count per period, 2 pi R_i / (counts dt),
  ///                finite and < kMaxSpeed
  ///   backlash:    J_m = motor_fraction J_i and J_l = J_i - J_m > 0; k/J_m, k/J_l, c/J_m, c/J_l,
  ///                R_i/J_l, R_i^2/J_l finite
  void validate(const LineParams& plant_line, double dt = 0.0) const;
};

/// The per-roller value of a 1-or-N setting (0 when empty).
double per_roller_value(const std::vector<double>& v, int i);

}  // namespace r2r
