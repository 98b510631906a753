#pragma once
// Private to r2r_core (a test hook): work counter of Reference::validate's breakpoint scan.
#include <cstdint>

namespace r2r::detail {
/// Span evaluations (segment-tree leaf updates) of the breakpoint scans on this thread; tests reset
/// it and assert it grows linearly with N + breakpoints, not with N x breakpoints.
std::uint64_t& reference_check_work();  // this thread's counter (a function: an extern thread_local
                                         // read across translation units tripped UBSan here)
}  // namespace r2r::detail
