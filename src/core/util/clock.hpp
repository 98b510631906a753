#pragma once
// Private to the libraries (r2r_core, r2r_fieldbus): the clock of every compute-time and wall-time figure (steady, monotonic).
#include <chrono>

namespace r2r::util {

using Clock = std::chrono::steady_clock;

/// [s] elapsed since t0.
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
/// [s] of a duration.
inline double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace r2r::util
