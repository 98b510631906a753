#pragma once
// The hand-built trajectories' grid of the metrics tests (test_metrics.cpp, torque_activity_test.cpp,
// band_test.cpp).
#include <cstddef>
#include <vector>

#include "r2r/metrics.hpp"
#include "r2r/line.hpp"
#include "r2r/simulation.hpp"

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

/// `steps` rows dt apart sitting exactly on constant set-points: tension T[i] on span i, speed v on
/// every roller, torque u[i] on roller i (u.size() = T.size()); compute time 0, status kOk.
inline Trajectory on_setpoints(const std::vector<double>& T, const std::vector<double>& u, int steps = kSteps,
                               double dt = kDt, double v = kV) {
  const int n = static_cast<int>(T.size());
  Trajectory tr;
  tr.n = n;
  tr.x.resize(steps, 2 * n);
  tr.x_ref.resize(steps, 2 * n);
  tr.u.resize(steps, n);
  for (int k = 0; k < steps; ++k) {
    tr.t.push_back(k * dt);
    tr.v0.push_back(v);
    for (int i = 0; i < n; ++i) {
      tr.x(k, i) = tr.x_ref(k, i) = T[static_cast<std::size_t>(i)];
      tr.x(k, n + i) = tr.x_ref(k, n + i) = v;
      tr.u(k, i) = u[static_cast<std::size_t>(i)];
    }
  }
  tr.compute_time_s.assign(static_cast<std::size_t>(steps), 0.0);
  tr.status.assign(static_cast<std::size_t>(steps), ControlStatus::kOk);
  return tr;
}

}  // namespace r2r::metrics_fixture
