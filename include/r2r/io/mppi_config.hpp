#pragma once
// Reading MPPI settings ([mppi]) and its cost ([cost]) from a scenario file. Keys, rules and
// defaults: `r2r keys mppi`, `r2r keys cost` (docs/mppi.md, "Scenario file keys").
#include "r2r/cost.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"

namespace r2r::io {

/// Fills `settings` from [mppi] (with the torque limits of [controller]) and `cost` from [cost]
/// (the flags --samples, --cost, ... are section values of the file by now: io::flag_section_value);
/// the file's run seed keys the sampling unless [mppi] seed is given. `horizon` in the file and
/// settings.horizon count control moves (8 when the file has none, as MppiSettings{}); Algorithm
/// 1's H is mppi_steps(settings). Throws ConfigError "file:line: mppi.key: rule"; validates
/// (MppiSettings::validate).
void read_mppi_config(const ScenarioFile& file, MppiSettings& settings, CostSpec& cost);

/// The default cost of a scenario without [cost]: Bryson's rule with |T - T_ref| <= 30 N (weight
/// 3e5) and |v - v_ref| <= 0.01 m/s (weight 1), i.e. Q_T = 333 N^-2, Q_v = 1e4 (s/m)^2; with l1,
/// q_L1 = 100 Q_11 (the paper's, and lmpc-l1's default).
CostSpec default_mppi_cost(int n, bool l1 = false);

}  // namespace r2r::io
