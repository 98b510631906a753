#pragma once
// Private to r2r_core (a test hook): work counter of Reference::validate's breakpoint scan.
#include <cstdint>

namespace r2r::detail {
/// Span evaluations (segment-tree leaf updates) of the breakpoint scans on this thread; tests reset
/// it and assert it grows linearly with N + breakpoints, not with N x breakpoints.
extern thread_local std::uint64_t reference_check_work;
}  // namespace r2r::detail
