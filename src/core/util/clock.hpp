#pragma once
// Private to r2r_core: the clock of every compute-time and wall-time figure (steady, monotonic).
#include <chrono>

namespace r2r::util {

using Clock = std::chrono::steady_clock;

/// [s] elapsed since t0.
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace r2r::util
