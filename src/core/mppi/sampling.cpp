// The sampling phase: the backend's noise kernel (Philox -> normal transform -> scale -> clamp,
// straight into the block's L1/L2-resident perturbation buffer; backend.hpp), then the drive
// limits along each sequence.
#include "sampling.hpp"

#include <algorithm>

#include "backend.hpp"

namespace r2r::mppi_detail {

namespace {

// Drive limits (MppiSettings::rate_limit / input_delay): along each lane's sequence, in time
// order, u_i = clamp(u_nom,i + du_i, u_{i-1} - r dt, u_{i-1} + r dt) with u_0 = ws.u_start, and the
// first control pinned to u_start under the delay; du_i is replaced by u_i - u_nom,i. The input
// is already within the torque limits and so is u_start, so the result stays within them (it lies
// between u_{i-1} and the limited sample). Rows of rollers without a limit are left untouched.
void drive_clamp_block(const Workspace& ws, BlockScratch& w) {
  const int n = ws.n, b = ws.block;
  const auto ub = static_cast<std::size_t>(b);
  const bool delay = ws.settings.input_delay;
  for (int r = 0; r < n; ++r) {
    const float d = ws.rate_step[static_cast<std::size_t>(r)];
    const bool limited = d < kInf;
    for (int i = 0; i < ws.h - 1; ++i) {
      const bool pin = delay && i == 0;
      if (!limited && !pin) continue;
      const std::size_t j = static_cast<std::size_t>(i * n + r);
      float* __restrict e = w.perturbation + j * ub;
      const float un = ws.u_nominal[j];
      if (pin) {
        const float du0 = ws.u_start[static_cast<std::size_t>(r)] - un;
        for (int l = 0; l < b; ++l) e[l] = du0;
      } else if (i == 0) {
        const float u0 = ws.u_start[static_cast<std::size_t>(r)];
        for (int l = 0; l < b; ++l) e[l] = std::clamp(un + e[l], u0 - d, u0 + d) - un;
      } else {
        const float* __restrict ep = w.perturbation + (j - static_cast<std::size_t>(n)) * ub;
        const float unp = ws.u_nominal[j - static_cast<std::size_t>(n)];
        for (int l = 0; l < b; ++l) {
          const float prev = unp + ep[l];
          e[l] = std::clamp(un + e[l], prev - d, prev + d) - un;
        }
      }
    }
  }
}

}  // namespace

void sample_block(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  ws.backend->sample_noise(ws, w, blk, iteration, need);
  if (ws.drive_clamp) drive_clamp_block(ws, w);
}

}  // namespace r2r::mppi_detail
