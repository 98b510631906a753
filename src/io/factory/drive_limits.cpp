// "+drive" controller kinds and [quality] lmpc_exact (drive_limits.hpp).
#include "factory/drive_limits.hpp"

#include <algorithm>

#include "r2r/error.hpp"

namespace r2r::io {

DriveLimits drive_limits_for(const std::string& kind, const ScenarioFile& file) {
  const DriveSettings& d = file.scenario.plant.effects.drive;
  DriveLimits out;
  out.delay = d.delay;
  const bool any_rate = std::any_of(d.rate_limit.begin(), d.rate_limit.end(), [](double v) { return v > 0.0; });
  if (any_rate) {
    out.rate_limit = d.rate_limit;
    for (double& v : out.rate_limit)
      if (!(v > 0.0)) v = 1e30;  // that roller has none
  }
  if (!any_rate && !out.delay)
    throw ConfigError("--controller = " + kind + "+drive: " + file.path +
                      " has no [effects.drive] rate_limit or delay to plan with");
  return out;
}

void apply_exact_criterion(const QualitySettings& q, double l1, LmpcSettings& s, int n) {
  if (!q.lmpc_exact) return;
  if (q.criterion == Criterion::kLimits) {
    s.limit_weight = 10.0 * l1;
    s.t_min = q.t_min;
    s.t_max = q.t_max;
  } else if (q.criterion == Criterion::kMax) {
    s.max_weight = l1 * n * (s.horizon - 1 + s.terminal_weight);
  }
}

}  // namespace r2r::io
