#pragma once
// Scenarios (plain data) and the open-/closed-loop simulation drivers.
#include <Eigen/Dense>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "r2r/band.hpp"
#include "r2r/controller.hpp"
#include "r2r/line.hpp"
#include "r2r/plant.hpp"
#include "r2r/reference.hpp"

namespace r2r {

struct Scenario {
  std::string name = "scenario";
  LineParams line = LineParams::paper(6);   ///< the controllers' model (and the plant's by default)
  std::vector<Schedule> tension;            ///< [N] set-point schedule per span
  Schedule v0 = 0.01;                       ///< [m/s] unwind speed schedule
  double dt = 0.01;                         ///< [s] control period and discrete-model step
  double duration = 3.0;                    ///< [s]
  double event_time = 0.5;                  ///< [s] when the studied event happens (metrics)
  std::optional<Eigen::VectorXd> x0;        ///< initial state; default: equilibrium at t = 0
  PlantOptions plant;
  bool preview = false;  ///< controllers see future set-points (true) or hold the current (false)
  /// The tolerance band the run is judged by ([quality] band and band_unit; `--band`): the
  /// metrics' convergence band and the band criterion (include/r2r/band.hpp).
  ToleranceBand band;
  /// Throws ConfigError naming the field and rule.
  void validate() const;
  int steps() const;  ///< number of control periods, round(duration / dt)
  Reference reference() const;
  Eigen::VectorXd initial_state() const;
};

/// The paper's case studies (section 5.2 and 5.3) with the event at t = 0.5 s, 3 s long.
Scenario paper_tension_step();
Scenario paper_speed_up();

/// One row per control period k: the state at t_k and the torque applied from t_k to t_k + dt.
struct Trajectory {
  int n = 0;
  std::vector<double> t, v0;
  Eigen::MatrixXd x;      ///< steps x 2N  [T, v]
  Eigen::MatrixXd u;      ///< steps x N
  Eigen::MatrixXd x_ref;  ///< steps x 2N  [T_ref, v_ref]
  std::vector<double> compute_time_s;   ///< controller step() time (0 open loop)
  std::vector<ControlStatus> status;
  /// The plant's layout outputs at each step (docs/model.md "Line layouts"), e.g. the dancer
  /// position "dancer_x" [m]: steps x layout_names.size(); both empty without a layout.
  std::vector<std::string> layout_names;
  Eigen::MatrixXd layout;
  int steps() const { return static_cast<int>(t.size()); }
};

/// Torque as a function of time (open loop). Return size N.
using TorqueSchedule = std::function<Eigen::VectorXd(double t)>;

/// Open-loop run: torque from `torque`, or the reference's equilibrium torques if empty.
Trajectory simulate_open_loop(const Scenario& sc, const TorqueSchedule& torque = {});

/// Closed-loop run of `controller` (reset first) on the scenario's plant.
Trajectory run_closed_loop(const Scenario& sc, Controller& controller);

}  // namespace r2r
