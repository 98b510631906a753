#pragma once
// Private to r2r_core: deterministic float reductions over sample lanes (fixed order: 16 lane
// partials, then the lanes in order), so that every sum is the same whatever the thread count.
#include "workspace.hpp"

namespace r2r::mppi_detail {

/// Sum of x[0..count) in a fixed order: 16 lane partials, then the lanes in order.
inline double lane_sum(const float* __restrict x, int count) {
  float acc[kLanes] = {};
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += x[s + l];
  double total = 0.0;
  for (int l = 0; l < kLanes; ++l) total += acc[l];
  for (; s < count; ++s) total += x[s];
  return total;
}

/// The 16 lane partials of lane_sum / lane_dot (count a multiple of kLanes), into acc.
inline void lane_sum_partials(const float* __restrict x, int count, float* __restrict acc) {
  for (int l = 0; l < kLanes; ++l) acc[l] = 0.f;
  for (int s = 0; s < count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += x[s + l];
}
inline void lane_dot_partials(const float* __restrict w, const float* __restrict x, int count, float* __restrict acc) {
  for (int l = 0; l < kLanes; ++l) acc[l] = 0.f;
  for (int s = 0; s < count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += w[s + l] * x[s + l];
}

/// Dot product of w and x over count lanes, same fixed order.
inline double lane_dot(const float* __restrict w, const float* __restrict x, int count) {
  float acc[kLanes] = {};
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += w[s + l] * x[s + l];
  double total = 0.0;
  for (int l = 0; l < kLanes; ++l) total += acc[l];
  for (; s < count; ++s) total += static_cast<double>(w[s]) * x[s];
  return total;
}

inline float lane_min(const float* __restrict x, int count) {
  float acc[kLanes];
  for (int l = 0; l < kLanes; ++l) acc[l] = kInf;
  int s = 0;
  for (; s + kLanes <= count; s += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] = x[s + l] < acc[l] ? x[s + l] : acc[l];
  float m = kInf;
  for (int l = 0; l < kLanes; ++l) m = acc[l] < m ? acc[l] : m;
  for (; s < count; ++s) m = x[s] < m ? x[s] : m;
  return m;
}

}  // namespace r2r::mppi_detail
