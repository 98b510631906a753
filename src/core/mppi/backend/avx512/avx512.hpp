#pragma once
// Private to the AVX-512 backend (src/core/mppi/backend/avx512/): its kernels, the entries of its
// table (../../backend.hpp, CpuBackend, documents each; those of every CPU backend are in
// ../cpu_kernels.hpp); compiled into r2r_mppi_avx512.
#include <cstddef>
#include <cstdint>

#include "../../backend.hpp"

namespace r2r::mppi_detail::avx512 {

#include "../cpu_kernels.hpp"  // the kernels of every CPU backend

// rollout_fused.cpp: the built-in terms, the control part and the dynamics in one pass per step.
void rollout_block_fused(const Workspace& ws, BlockScratch& w, int blk, double* part_sums);
// weights.cpp
void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes);
// regenerate.cpp: the ESS path's second pass. The weighted perturbation sums of a block from only
// its samples with a nonzero weight (weights in w.weight): their lane indices are compacted
// (vpcompressd), the counter-based noise is regenerated for exactly those samples (Philox counters
// need not be consecutive), clamped as in sample_noise, and summed as w du per flat row in
// compacted order (deterministic); no perturbation buffer is written.
void regenerate_weighted_sums(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, double ref_min,
                              BlockRecord& rec);

}  // namespace r2r::mppi_detail::avx512
