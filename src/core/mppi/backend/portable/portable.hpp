#pragma once
// Private to the portable backend (src/core/mppi/backend/portable/): its kernels, the entries of
// its table (../../backend.hpp, CpuBackend, documents each; all of them are the ones of every CPU
// backend, ../cpu_kernels.hpp); compiled into r2r_mppi_portable.
#include <cstddef>
#include <cstdint>

#include "../../backend.hpp"

namespace r2r::mppi_detail::portable {

#include "../cpu_kernels.hpp"  // the kernels of every CPU backend

}  // namespace r2r::mppi_detail::portable
