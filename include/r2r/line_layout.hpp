#pragma once
// Line layouts of the simulated plant (docs/model.md, "Line layouts"), each optional and OFF by
// default: with every layout off the plant is exactly the paper's (or the [effects]') plant.
//   dancer   a span whose length follows a loaded dancer arm; the arm position is an output
//   unwind   a tension-controlled unwind: a driven roll (radius, inertia) with its own tension loop
//   rewind   a tension-controlled rewind: roller N's torque from its own tension loop
//   lead     a lead (nip) roll in speed mode: roller j's torque from its own speed loop
// Like the effects, the layouts live only in the plant: the controllers keep their nominal model
// and meet a layout as model error. Where a layout's local loop drives a roller, the controllers'
// command for that roller is recorded but not applied.
#include <string>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/line_effects.hpp"

namespace r2r {

/// A dancer on span s (1-based): a roll on an arm, loaded by F, that lengthens the span by 2x
/// (after Dwivedula, Zhu & Pagilla 2006, passive dancers; x > 0 lengthens the span):
///   L_s(x) = L_s + 2x,   m x'' = F - 2 T_s - c x' - k x,   |x| <= travel (end stops)
///   L_s(x) dT_s/dt = E A (v_s - v_{s-1}) + T_{s-1} v_{s-1} - T_s v_s + (E A + T_s) 2 x'
struct DancerSettings {
  int span = 0;            ///< 1-based span with the dancer; 0 = off
  double mass = 5.0;       ///< m [kg] effective (reflected) mass of roll and arm (> 0)
  double damping = 200.0;  ///< c [N s/m] (>= 0)
  double stiffness = 0.0;  ///< k [N/m] arm spring (>= 0); 0 = a constant-force (air-cylinder) load
  double load = 0.0;       ///< F [N] (> 0); 0 in a file = 2 x the span's reference tension at t = 0
  double travel = 0.05;    ///< [m] end stops at +-travel (> 0, < L_s / 4)
  double position = 0.0;   ///< x(0) [m] (|x(0)| <= travel)
  bool enabled() const { return span > 0; }
};

/// A tension-controlled unwind (roller 0 as a driven roll). Its surface speed v_0 becomes a state:
///   dR/dt = -h v_0 / (2 pi R),   J(R) = J_core + 1/2 pi rho w (R^4 - R_core^4)
///   d(J w)/dt = R T_1 + u_0 - f w,   w = v_0 / R
/// and its torque u_0 comes from its own tension loop on span 1 (docs/model.md, "Tension loop").
struct UnwindSettings {
  bool enabled = false;
  double radius = 0.2;          ///< R(0) [m] full roll (>= core_radius, <= 10)
  double core_radius = 0.04;    ///< R_core [m] (> 0)
  double core_inertia = 0.05;   ///< J_core [kg m^2] core, shaft and motor (> 0)
  double thickness = 1e-4;      ///< h [m] (> 0)
  double density = 1400.0;      ///< rho [kg/m^3] (> 0)
  double width = 0.12;          ///< w [m] (> 0)
  double friction = 0.0;        ///< f [N m s/rad] (>= 0)
  double bandwidth = 20.0;      ///< w_c [rad/s] of the tension loop (> 0; at least the roll's own w_n)
  double damping_ratio = 0.7;   ///< zeta of the tension loop (> 0)
  double integral_time = 1.0;   ///< T_i [s] of the tension loop (> 0)
  double torque_max = 50.0;     ///< [N m] |u_0| limit (> 0)
};

/// A tension-controlled rewind: roller N's torque from its own tension loop on span N (with
/// [effects.rewind] on, with the wound radius and inertia); the controllers' u_N is not applied.
struct RewindLoopSettings {
  bool enabled = false;
  double bandwidth = 20.0;     ///< w_c [rad/s] (> 0; at least the roll's own w_n)
  double damping_ratio = 0.7;  ///< zeta (> 0)
  double integral_time = 1.0;  ///< T_i [s] (> 0)
  double torque_max = 50.0;    ///< [N m] |u_N| limit (> 0)
};

/// A lead (nip) roll in speed mode: roller j runs the PI speed loop
///   u_j = f_j v_j / R_j + (J_j / R_j) (w_s e + w_s^2 / 4 int e),   e = v_ref,j - v_j
/// (closed loop without the web: double pole at w_s / 2); the controllers' u_j is not applied.
struct LeadRollSettings {
  int roller = 0;            ///< 1-based roller in speed mode; 0 = off
  double bandwidth = 20.0;   ///< w_s [rad/s] (> 0)
  double torque_max = 50.0;  ///< [N m] |u_j| limit (> 0)
  bool enabled() const { return roller > 0; }
};

struct LineLayout {
  DancerSettings dancer;
  UnwindSettings unwind;
  RewindLoopSettings rewind;
  LeadRollSettings lead;
  bool any() const { return dancer.enabled() || unwind.enabled || rewind.enabled || lead.enabled(); }
  /// Throws ConfigError naming the field ("layout.dancer.travel", ...) and rule. n = rollers;
  /// fx: the plant's effects (a lead roll must not be a backlash roller or the rewind roll).
  void validate(const LineParams& plant_line, const LineEffects& fx) const;
};

/// The tension loop of a tension-controlled unwind or rewind roll (docs/model.md "Tension loop"):
/// the torque [N m] for radius R, inertia J, span E A / L, tension error e = T - T_ref, its rate
/// de = dT/dt of eq. (1) from the measured tensions and speeds, integral ie and holding torque u_hold
/// (f w - R T_ref for the unwind, f w + R T_ref for the rewind), before the torque limit:
///   w_n = R sqrt(E A / (L J)),  w_e = max(w_c, w_n),  kp = (w_e / w_n)^2 - 1,
///   u = u_hold + sign R (kp e + 2 zeta w_e / w_n^2 de + w_e^2 / (w_n^2 T_i) ie)
/// (closed loop s^3 + 2 zeta w_e s^2 + w_e^2 s + w_e^2 / T_i). sign = +1 for the unwind (upstream
/// of its span), -1 for the rewind (downstream).
double layout_tension_loop(double sign, double R, double J, double ea_over_l, double wc, double zeta, double ti,
                           double e, double de, double ie, double u_hold);

}  // namespace r2r
