// The portable backend's weights kernels (backend.hpp): lane loops over fast_exp_neg.
#include "../../kernels.hpp"
#include "../../lanes.hpp"
#include "portable.hpp"

namespace r2r::mppi_detail::portable {

void block_weights(const Workspace& ws, BlockScratch& w, int blk, float ref_min, float inv_t) {
  const int b = ws.block;
  const float* __restrict sb = ws.block_costs(blk);
  float* __restrict wt = w.weight.p;
  for (int l = 0; l < b; ++l) wt[l] = fast_exp_neg(-(sb[l] - ref_min) * inv_t);
}

double ess_at(const Workspace& ws, const float* costs, float m, double t, float* __restrict scratch) {
  const long total = static_cast<long>(ws.nblocks) * ws.block;
  double sw = 0.0, sw2 = 0.0;
  const int b = ws.block;
  const float it_f = static_cast<float>(1.0 / t);
  for (long q0 = 0; q0 < total; q0 += b) {
    const float* __restrict sb = costs + static_cast<std::size_t>(q0);
    for (int l = 0; l < b; ++l) scratch[l] = fast_exp_neg(-(sb[l] - m) * it_f);
    sw += lane_sum(scratch, b);
    sw2 += lane_dot(scratch, scratch, b);
  }
  return sw2 > 0.0 ? sw * sw / sw2 : 0.0;
}

}  // namespace r2r::mppi_detail::portable
