#pragma once
// The controller sections of a scenario file as plain settings: [controller], [cost], [mppi],
// [lmpc], [lmpc_l1], [pi], [quality] and [estimator], read and validated once — when the file is
// read (io::parse_scenario), when keys are set over it (io::with_section_values) and when its
// scenario is replaced (io::with_scenario) — and then only looked at. Keys, rules and defaults:
// `r2r keys SECTION` (docs/scenarios.md).
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "r2r/estimator.hpp"
#include "r2r/line_effects.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"
#include "r2r/pi.hpp"
#include "r2r/quality.hpp"

namespace r2r::io {

/// [cost]. The defaults are the paper's (section 5.1): Bryson's rule with |T - T_ref| <= 30 N
/// (weight 3e5) and |v - v_ref| <= 0.01 m/s (weight 1), q_L1 = 100 Q_11.
struct CostSettings {
  double tension_max = 30.0;      // [N]
  double tension_weight = 3e5;
  double velocity_max = 0.01;     // [m/s]
  double velocity_weight = 1.0;
  std::vector<double> q_tension;  // explicit Q entries (1 or N); empty = Bryson
  std::vector<double> q_velocity;
  bool l1 = false;
  std::optional<double> q_l1;     // explicit q_L1; absent = q_l1_factor * Q_11
  double q_l1_factor = 100.0;
  std::optional<double> band;     // TensionBand term if given
  double band_weight = 1.0;
  bool band_count = false;
  std::optional<double> t_min, t_max;  // TensionLimits term if either is given
  double limits_weight = 1e4;
  double terminal_weight = 1.0;
};

/// [controller]: what every controller shares unless its own section says otherwise.
struct SharedSettings {
  std::vector<double> u_min = {-50.0}, u_max = {50.0};  // [N m]
  bool torque_limits = true;
  int model_substeps = 0;  // prediction model sub-steps per period; 0 = auto (prediction_config.hpp)
};

/// One key of a controller section and its value as a TOML literal ("0.3", "[1, 2, 3]", "\"clamping\"").
struct SectionValue {
  std::string section;  ///< controller, cost, mppi, lmpc, lmpc_l1, pi, quality or estimator
  std::string key;
  std::string toml_value;
};

/// Every controller section of a scenario, read for its line (`n` spans) and its sensors.
struct ControllerSettings {
  int n = 0;                ///< the spans they were read for
  /// The rest of the scenario they depend on (the "+kf" filter's defaults: the encoders' quantum
  /// 2 pi R / (counts dt), the load cells' sigma): the roller radii, the period and the sensors
  /// they were read for. The factory refuses settings read for another scenario.
  std::vector<double> read_for_radius;
  double read_for_dt = 0.0;
  MeasurementSettings read_for_sensors;
  SharedSettings controller;  ///< [controller]
  CostSettings cost;          ///< [cost]
  /// [mppi] over [controller]'s torque limits, validated. Its seed is the file's (or the default):
  /// the run seed's rule is applied by io::read_mppi_config.
  MppiSettings mppi;
  LmpcSettings lmpc;        ///< [lmpc] over [cost] and [controller], validated
  LmpcSettings lmpc_l1;     ///< [lmpc_l1] over [lmpc], validated
  PiSettings pi;            ///< [pi] over [controller], validated
  QualitySettings quality;  ///< [quality]
  EstimatorSettings estimator;  ///< [estimator] over the defaults of [effects.measurement]
  /// The sections and keys given ("mppi", "mppi.seed": the file's and those set over it); a
  /// section's defaults are not given.
  std::set<std::string> given;
  bool has(const std::string& section_or_key) const { return given.count(section_or_key) != 0; }
};

}  // namespace r2r::io
