#pragma once
// Private to r2r_core: the check of a quantity derived from settings (line_effects.cpp, line_layout.cpp).
#include <cmath>
#include <string>

#include "r2r/error.hpp"

namespace r2r::model_detail {

/// Throws ConfigError "field = value: gives what = d, must be finite and > 0 ..." unless d is.
inline void check_derived(const std::string& field, double value, const std::string& what, double d) {
  if (!std::isfinite(d) || !(d > 0.0))
    check::fail(field, value, "gives " + what + " = " + check::fmt(d) +
                                  ", must be finite and > 0 (the settings overflow or underflow it)");
}

}  // namespace r2r::model_detail
