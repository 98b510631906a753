#pragma once
// The hand-built trajectories' grid of the metrics tests (test_metrics.cpp, torque_activity_test.cpp).
#include "r2r/metrics.hpp"
#include "r2r/line.hpp"

namespace r2r::metrics_fixture {

inline constexpr double kDt = 0.1;     // [s] coarse sampling keeps the hand arithmetic short
inline constexpr int kSteps = 20;      // t_k = 0.0 .. 1.9 s
inline constexpr double kEvent = 0.5;  // [s] event row k_e = 5; window k = 5..19 (15 rows)
inline constexpr double kV = 0.01;     // [m/s] reference speed of every roller

inline MetricOptions opts() {
  MetricOptions o;
  o.event_time = kEvent;
  return o;
}

/// Two spans of the paper line (Table 2).
inline const LineModel& model2() {
  static const LineModel m(LineParams::paper(2));
  return m;
}

}  // namespace r2r::metrics_fixture
