#pragma once
// Generated scenarios for large lines (docs/scaling.md): a heterogeneous N-span line whose
// parameters are drawn around Table 2, set-points inside the physical range and one event after a
// settled start. Everything is a function of the settings (same settings -> the same scenario, bit
// for bit, on any platform: the draws use std::mt19937_64's raw output, not std distributions).
//
// Rules (LineGeneratorSettings -> Scenario):
//  - E, A, L, R, J, f, b of every span/roller: Table 2 value x U[1 - spread, 1 + spread]
//    (spread = 0.2).
//  - dt = 0.01 s, duration 3 s, event at 0.5 s (the paper's timing), plant = the model (Euler,
//    1 substep, noise on, seed = settings.seed).
//  - tension_step: set-points U[24, 40] N (0.5 N grid); in every block of 6 consecutive spans one
//    span (drawn) starts at 20 N and steps to 44 N at the event (the paper's web-3 step, at the
//    paper's density of one stepped span per six); v0 = 0.01 m/s.
//  - speed_ramp: set-points U[24, 36] N (0.5 N grid); v0 ramps linearly from 0.01 to 0.10 m/s
//    over [0.5, 0.7] s (the paper's speed-up, as a 0.2 s ramp).
//  - Checked after drawing: every set-point is physical (LineModel::equilibrium) and every
//    equilibrium torque along the schedule is within 90 % of the +-50 N m torque limit.
#include <cstdint>

#include "r2r/simulation.hpp"

namespace r2r {

enum class LineEvent { tension_step, speed_ramp };
const char* to_string(LineEvent e);  ///< "tension-step" | "speed-ramp"

struct LineGeneratorSettings {
  int spans = 6;                                ///< N, 1..kMaxGeneratedSpans
  LineEvent event = LineEvent::tension_step;
  std::uint64_t seed = 1;                       ///< parameter draws and plant noise
};

inline constexpr int kMaxGeneratedSpans = 10000;
inline constexpr double kGeneratorSpread = 0.2;      ///< +-20 % around Table 2
inline constexpr double kGeneratorTorqueLimit = 50.0;  ///< [N m] the scenarios' torque limits

/// Throws ConfigError naming the field ("generator.spans") and rule on bad settings.
Scenario generate_line(const LineGeneratorSettings& settings);

}  // namespace r2r
