#pragma once
// Private to r2r_io: what the "+drive" controller kinds and [quality] lmpc_exact hand the
// controllers (docs/where-mppi-wins.md, "Controllers that know the drive", "Exact LMPC forms").
#include <string>
#include <vector>

#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/quality.hpp"

namespace r2r::io {

/// The drive limits a "+drive" controller plans with: the plant's [effects.drive] rate_limit (a
/// roller without one gets 1e30, i.e. none) and delay. The lag is not passed on (no controller
/// models it). Throws ConfigError when the scenario has neither a rate limit nor a delay.
struct DriveLimits {
  std::vector<double> rate_limit;  ///< empty = none
  bool delay = false;
};
DriveLimits drive_limits_for(const std::string& kind, const ScenarioFile& file);

/// [quality] lmpc_exact = true: the LMPC's exact form of the criterion (limits: exact-penalty
/// slacks with limit_weight = 10 l1; max: the epigraph with max_weight = l1 N (H - 1 + w_H), the
/// L1 term's cost of raising every deviation by the same amount). l1 = the q_L1 of [cost]
/// (TrackingWeights::q_l1, > 0 by [cost]'s rules: the one q_L1 default lives there). Nothing for
/// other criteria or lmpc_exact = false.
void apply_exact_criterion(const QualitySettings& q, double l1, LmpcSettings& s, int n);

}  // namespace r2r::io
