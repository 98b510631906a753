#pragma once
// Private to r2r_core: the sampling phase. The MPPI noise stream (documented in docs/mppi.md
// and at mppi_normal in r2r/mppi.hpp) scaled by sigma and clamped to the torque limits:
// du = clamp(u_nom + sigma eps) - u_nom, per flat row (i-1)N + r and lane.
#include <cstdint>

#include "workspace.hpp"

namespace r2r::mppi_detail {

/// The block's clamped perturbations into w.perturbation (with ws.drive_clamp also clamped along
/// each sequence to the rate limit from ws.u_start, the first control pinned under the delay). need (nullable): per 16-lane group,
/// whether it is used (the ESS path's second pass skips groups whose weights are all exactly
/// zero; their stale, finite values get weight 0).
void sample_block(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration,
                  const std::uint8_t* need = nullptr);

// ---- the test hooks: the default backend's kernels (backend.hpp) ----
/// The fast float normals: out[j * count + s] = normal of flat index 4 g + j (j < 4) of sample
/// sample0 + s, s < count (the controller's kernels; for distribution tests).
void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                       int count, std::uint32_t g, float* out);

/// icdf16 of 16 words with the backend's kernel (the vector form on AVX-512): z[l] = the normal
/// of the low (high: the high) 16 bits of w[l] (for tests against the exact quantiles).
void icdf16_words16(const std::uint32_t* w, bool high, float* z);

/// Box-Muller of 16 word pairs with the backend's kernel (the vector form on AVX-512): zc, zs
/// as box_muller_lanes (for edge-case tests).
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);

}  // namespace r2r::mppi_detail
