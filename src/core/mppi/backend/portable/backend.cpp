// The portable backend's kernel table (backend.hpp): lane loops, vectorised by the compiler for
// its target; the rollout and the weighted row sums are the generic ones of the phase files.
#include "../../rollout.hpp"
#include "../../weights.hpp"
#include "portable.hpp"

namespace r2r::mppi_detail::portable {

const CpuBackend& backend() {
  static const CpuBackend table = {
      .name = "portable",
      .sample_noise = &sample_noise,
      .rollout_nominal = &rollout_block_generic,
      .block_weights = &block_weights,
      .weighted_row_sums = &weighted_row_sums_reference,
      .ess_at = &ess_at,
      .regenerate_weighted_sums = nullptr,  // the ESS path re-samples the needed lane groups
      .mppi_normals_fast = &mppi_normals_fast,
      .icdf16_words16 = &icdf16_words16,
      .box_muller_words16 = &box_muller_words16,
      .philox_lanes = &philox_lanes,
  };
  return table;
}

}  // namespace r2r::mppi_detail::portable
