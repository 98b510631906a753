#pragma once
// Private to the portable backend (src/core/mppi/backend/portable/): its kernels, the entries of
// its table (../../backend.hpp, CpuBackend, documents each); compiled into r2r_mppi_portable.
#include <cstddef>
#include <cstdint>

#include "../../backend.hpp"

namespace r2r::mppi_detail::portable {

// sampling.cpp
void sample_noise(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need);
void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out);
void icdf16_words16(const std::uint32_t* w, bool high, float* z);
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);
void philox_lanes(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                  std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                  std::uint32_t* o3);
// weights.cpp
void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t);
double ess_at(const Workspace& ws, const float* costs, float m, double t, float* scratch);

}  // namespace r2r::mppi_detail::portable
