#pragma once
// Time-varying set-points: piecewise-linear schedules for each span's tension and for v0; the
// velocity references follow eq. (15) at each time.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "r2r/line.hpp"

namespace r2r {

/// Piecewise-linear function of time through (times[k], values[k]); times non-decreasing.
/// A repeated time is a jump (the later value holds from that time on). Constant before the
/// first and after the last point.
class Schedule {
 public:
  Schedule() : Schedule(0.0) {}
  Schedule(double constant);  // NOLINT: implicit on purpose
  Schedule(std::vector<double> times, std::vector<double> values, const std::string& field = "schedule");
  static Schedule step(double t_event, double from, double to);
  static Schedule ramp(double t_start, double t_end, double from, double to);

  double at(double t) const;
  double min_value() const;
  double max_value() const;
  const std::vector<double>& times() const { return times_; }
  const std::vector<double>& values() const { return values_; }

 private:
  std::vector<double> times_, values_;
};

/// The reference at one instant: set-points, eq. (15) speeds and equilibrium torques.
struct ReferencePoint {
  double t = 0.0;       ///< [s]
  double v0 = 0.0;      ///< [m/s] unwind speed
  Eigen::VectorXd T;    ///< [N] tension set-points
  Eigen::VectorXd v;    ///< [m/s] eq. (15)
  Eigen::VectorXd u_eq; ///< [N m] equilibrium torques
  Eigen::VectorXd x() const;  ///< [T; v]
};

class Reference {
 public:
  /// tension: one schedule per span. Throws ConfigError if sizes mismatch.
  Reference(LineModel model, std::vector<Schedule> tension, Schedule v0);
  ReferencePoint at(double t) const;  // throws ConfigError if the set-point is not physical
  /// Checks every breakpoint up to t_end is physical (names "reference.tension[i]" / "reference.v0").
  /// O(N) when the schedules' extremes bound every set-point; otherwise O((N + B) log N) for B
  /// breakpoints on step schedules (plus, per time, the schedules then on a ramp), with the same
  /// outcome and message as checking at(t) at every breakpoint time in order.
  void validate(double t_end) const;
  int n() const { return model_.n(); }
  const std::vector<Schedule>& tension() const { return tension_; }
  const Schedule& v0() const { return v0_; }
  const LineModel& model() const { return model_; }

 private:
  void check_breakpoints(double t_end) const;
  LineModel model_;
  std::vector<Schedule> tension_;
  Schedule v0_;
};

}  // namespace r2r
