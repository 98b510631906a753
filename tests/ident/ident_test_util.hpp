#pragma once
// Set-ups shared by the identification tests (tests/ident): a generated line whose scenario [line]
// (the prior of a fit) is off the plant's (the truth), and an excitation as a torque schedule.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "r2r/ident/identification.hpp"
#include "r2r/line_generator.hpp"
#include "r2r/simulation.hpp"

namespace r2r::ident_test {

/// The generated line of `spans` spans (seed) as the plant; the scenario's [line] the same line
/// with E_i, J_i, f_i times scale(i) = {e, j, f}; duration [s], the event at t = 0.
template <class Scale>
Scenario mistuned_line(int spans, std::uint64_t seed, double duration, const Scale& scale) {
  LineGeneratorSettings g;
  g.spans = spans;
  g.seed = seed;
  Scenario sc = generate_line(g);
  sc.plant.params = sc.line;
  for (std::size_t i = 0; i < static_cast<std::size_t>(spans); ++i) {
    const std::array<double, 3> s = scale(i);
    sc.line.E[i] *= s[0];
    sc.line.J[i] *= s[1];
    sc.line.f[i] *= s[2];
  }
  sc.duration = duration;
  sc.event_time = 0.0;
  return sc;
}

/// The excitation's torque, each row held for its period.
inline TorqueSchedule excitation_torque(const ident::Excitation& e) {
  return [e](double t) {
    const long k = std::clamp<long>(std::lround(t / e.dt), 0, e.u.rows() - 1);
    return Eigen::VectorXd(e.u.row(k).transpose());
  };
}

}  // namespace r2r::ident_test
