#pragma once
// Private to r2r_io: the [layout] section of a scenario (docs/model.md "Line layouts").
#include <vector>

#include "r2r/line_layout.hpp"
#include "r2r/reference.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

/// Reads [layout] (sub-tables dancer, unwind, rewind, lead) into ly. Every rule violation names
/// file, line, key and rule. n = spans; tension = the reference's schedules (the dancer's default
/// load is twice its span's set-point at t = 0); fx = the plant's effects (combinations refused).
void read_line_layout(TableReader& layout, int n, const std::vector<Schedule>& tension, const LineEffects& fx,
                      LineLayout& ly);

}  // namespace r2r::io
