// The AVX-512 backend's kernel table (backend.hpp): 16 lanes per register, the fused rollout and
// the ESS path's regeneration of only the nonzero-weight samples' noise.
#include "avx512.hpp"

namespace r2r::mppi_detail::avx512 {

const CpuBackend& backend() {
  static const CpuBackend table =
      cpu_backend_table("avx512", &rollout_block_fused, &weighted_row_sums, &regenerate_weighted_sums);
  return table;
}

}  // namespace r2r::mppi_detail::avx512
