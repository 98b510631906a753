// The kernel table of one CPU ISA path (backend.hpp): compiled once per ISA path (isa.hpp).
#include "backend.hpp"
#include "kernels.hpp"
#include "rollout.hpp"
#include "sampling.hpp"
#include "weights.hpp"

namespace r2r::mppi_detail::inline R2R_MPPI_ISA {  // compiled once per ISA path (isa.hpp)

const CpuBackend& backend_table() {
#if defined(R2R_MPPI_AVX512)
  static constexpr const char* kName = "avx512";
#else
  static constexpr const char* kName = "portable";
#endif
  static const CpuBackend table = {
      .name = kName,
      .sample_block = &sample_block,
      .rollout_block = &rollout_block,
      .accumulate_block = &accumulate_block,
      .summarize_costs = &summarize_costs,
      .ess_at = &ess_at,
      .temperature_for_target = &temperature_for_target,
      .temperature_with_following_r = &temperature_with_following_r,
      .reweight_block = &reweight_block,
      .combine_blocks = &combine_blocks,
      .mppi_normals_fast = &mppi_normals_fast,
      .icdf16_words16 = &icdf16_words16,
      .box_muller_words16 = &box_muller_words16,
      .weighted_row_sums = &weighted_row_sums,
      .philox_lanes = &philox_lanes,
  };
  return table;
}

}  // namespace r2r::mppi_detail
