#pragma once
// Private to r2r_core: roller i's entry of a per-roller torque limit (metrics.cpp, diagnostics.cpp).
#include <cmath>
#include <cstddef>
#include <vector>

namespace r2r::eval_detail {

/// v[i]; v[0] when v has one entry (every roller); NaN when v is empty (no limit on that side) or too short.
inline double limit_of(const std::vector<double>& v, int i) {
  if (v.empty()) return std::nan("");
  if (v.size() == 1) return v[0];
  return static_cast<std::size_t>(i) < v.size() ? v[static_cast<std::size_t>(i)] : std::nan("");
}

}  // namespace r2r::eval_detail
