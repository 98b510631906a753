// The portable backend's kernel table (backend.hpp): lane loops, vectorised by the compiler for
// its target; the rollout and the weighted row sums are the generic ones of the phase files.
#include "../../rollout.hpp"
#include "../../weights.hpp"
#include "portable.hpp"

namespace r2r::mppi_detail::portable {

const CpuBackend& backend() {
  // The ESS path has no regeneration here: it re-samples the needed lane groups.
  static const CpuBackend table =
      cpu_backend_table("portable", &rollout_block_generic, &weighted_row_sums_reference, nullptr);
  return table;
}

}  // namespace r2r::mppi_detail::portable
