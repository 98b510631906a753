#pragma once
// Private to r2r_core: the ESS path's second pass on the AVX-512 backend. The weighted
// perturbation sums of a block from only its samples with a nonzero weight (weights in
// w.weight): their lane indices are compacted (vpcompressd), the counter-based noise is
// regenerated for exactly those samples (Philox counters need not be consecutive), clamped as
// in sample_block, and summed as w du per flat row in compacted order (deterministic); no
// perturbation buffer is written. The portable backend re-samples the needed 16-lane groups.
#include <cstdint>

#include "isa.hpp"
#include "workspace.hpp"

namespace r2r::mppi_detail {
R2R_MPPI_ISA_BEGIN

void regenerate_weighted_sums(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, double ref_min,
                              BlockRecord& rec);

R2R_MPPI_ISA_END
}  // namespace r2r::mppi_detail
