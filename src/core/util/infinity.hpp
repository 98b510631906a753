#pragma once
// Private to r2r_core: +infinity, the "no bound" of the QP and the controllers' limits.
#include <limits>

namespace r2r::util {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace r2r::util
