#pragma once
// Private to the AVX-512 backend (src/core/mppi/backend/avx512/): its kernels, the entries of its
// table (../../backend.hpp, CpuBackend, documents each); compiled into r2r_mppi_avx512.
#include <cstddef>
#include <cstdint>

#include "../../backend.hpp"

namespace r2r::mppi_detail::avx512 {

// sampling.cpp
void sample_noise(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need);
void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out);
void icdf16_words16(const std::uint32_t* w, bool high, float* z);
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);
void philox_lanes(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                  std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                  std::uint32_t* o3);
// rollout_fused.cpp: the built-in terms, the control part and the dynamics in one pass per step.
void rollout_block_fused(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);
// weights.cpp
void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t);
void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes);
double ess_at(const Workspace& ws, const float* costs, float m, double t, float* scratch);
// regenerate.cpp: the ESS path's second pass. The weighted perturbation sums of a block from only
// its samples with a nonzero weight (weights in w.weight): their lane indices are compacted
// (vpcompressd), the counter-based noise is regenerated for exactly those samples (Philox counters
// need not be consecutive), clamped as in sample_noise, and summed as w du per flat row in
// compacted order (deterministic); no perturbation buffer is written.
void regenerate_weighted_sums(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, double ref_min,
                              BlockRecord& rec);

}  // namespace r2r::mppi_detail::avx512
