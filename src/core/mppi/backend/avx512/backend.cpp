// The AVX-512 backend's kernel table (backend.hpp): 16 lanes per register, the fused rollout and
// the ESS path's regeneration of only the nonzero-weight samples' noise.
#include "avx512.hpp"

namespace r2r::mppi_detail::avx512 {

const CpuBackend& backend() {
  static const CpuBackend table = {
      .name = "avx512",
      .sample_noise = &sample_noise,
      .rollout_nominal = &rollout_block_fused,
      .block_weights = &block_weights,
      .weighted_row_sums = &weighted_row_sums,
      .ess_at = &ess_at,
      .regenerate_weighted_sums = &regenerate_weighted_sums,
      .mppi_normals_fast = &mppi_normals_fast,
      .icdf16_words16 = &icdf16_words16,
      .box_muller_words16 = &box_muller_words16,
      .philox_lanes = &philox_lanes,
  };
  return table;
}

}  // namespace r2r::mppi_detail::avx512
