#pragma once
// Reading MPPI settings ([mppi]) and cost terms ([cost]) from a scenario file. Keys and defaults
// are documented in docs/mppi.md ("Scenario file keys").
#include <optional>

#include "r2r/cost.hpp"
#include "r2r/line.hpp"
#include "r2r/mppi.hpp"

namespace r2r::io {

class TableReader;  // private to r2r_io (src/io/toml_reader.hpp)

/// Fills `settings` from the [mppi] table and `cost` from the [cost] table. Either may be null
/// (defaults). Every key of both tables is consumed: unknown keys throw ConfigError
/// "file:line: mppi.key: ..." (finish() is called on both). `l1` overrides the [cost] key `l1`
/// (the `--cost quadratic|quadratic+l1` flag). Settings are validated (MppiSettings::validate).
void read_mppi_config(TableReader* mppi_section, TableReader* cost_section, const LineModel& model,
                      MppiSettings& settings, CostSpec& cost, std::optional<bool> l1 = std::nullopt);

/// The default cost: Bryson's rule with |T - T_ref| <= 30 N (weight 3e5) and |v - v_ref| <=
/// 0.01 m/s (weight 1), i.e. Q_T = 333 N^-2, Q_v = 1e4 (s/m)^2; with l1, q_L1 = l1_factor * Q_11.
CostSpec default_mppi_cost(int n, bool l1 = false, double l1_factor = 1.0);

}  // namespace r2r::io
