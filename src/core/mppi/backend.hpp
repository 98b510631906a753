#pragma once
// Private to r2r_core: the kernel interface of the fast CPU MPPI. The phase files (sampling.cpp,
// rollout.cpp, weights.cpp, ...) hold the algorithm, compiled once; what depends on the CPU's
// instruction set is a table of kernels, one per backend folder:
//   backend/portable/  lane loops the compiler vectorises for its target (always built);
//   backend/avx512/    AVX-512 intrinsics (built where the compiler flags enable AVX-512F/DQ);
// each compiled into its own object library (CMakeLists.txt, r2r_mppi_<isa>). The controller's
// workspace holds the table MppiSettings::isa resolves to (Workspace::backend) and the phases call
// through it. The CUDA backend (backend/cuda/) replaces the whole step, not these kernels.
#include <cstddef>
#include <cstdint>

#include "r2r/mppi.hpp"
#include "workspace.hpp"

namespace r2r::mppi_detail {

/// The kernels one CPU backend implements. Every backend's entries give the same results to the
/// last bit where the tests say so (the noise stream, the weighted sums); the goldens pin each.
struct CpuBackend {
  const char* name;  ///< "avx512" | "portable"

  // ---- sampling phase (sampling.cpp) ----
  /// The block's perturbations du = clamp(u_nom + sigma eps) - u_nom (the torque limits only where
  /// ws.constants.has_limits) into w.perturbation, from the MPPI noise stream (docs/mppi.md).
  /// need (nullable): per 16-lane group whether it is used; a backend may skip the others.
  void (*sample_noise)(const Workspace&, BlockScratch&, int blk, std::uint32_t iteration, const std::uint8_t* need);

  // ---- rollout phase (rollout.cpp) ----
  /// The rollout without line effects or parameter uncertainty (those have one generic rollout
  /// each): avx512 the fused kernel (backend/avx512/rollout_fused.cpp), portable the generic loops
  /// (rollout_generic.cpp). Same contract as rollout_block (rollout.hpp).
  void (*rollout_nominal)(const Workspace&, BlockScratch&, int blk, double* part_sums);

  // ---- weights phase (weights.cpp) ----
  /// w = exp(-(S - ref_min) inv_t) of the block's costs into w.weight (fast_exp_neg, bit for bit).
  void (*block_weights)(const Workspace&, BlockScratch&, int blk, float ref_min, float inv_t);
  /// swe[j] = the lane-ordered double sum of the float lane partials of w x_j (weights.hpp,
  /// weighted_row_sums; bit for bit weighted_row_sums_reference).
  void (*weighted_row_sums)(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                            float* lanes);
  /// ESS (sum w)^2 / sum w^2 of all costs at temperature t (weights.hpp, ess_at).
  double (*ess_at)(const Workspace&, const float* costs, float m, double t, float* scratch);
  /// The ESS path's second pass of a block: its weighted sums from the regenerated noise of only
  /// the samples with a nonzero weight (weights in w.weight). nullptr: the backend has none, and
  /// the phase re-samples the needed 16-lane groups with sample_noise instead.
  void (*regenerate_weighted_sums)(Workspace&, BlockScratch&, int blk, std::uint32_t iteration, double ref_min,
                                   BlockRecord& rec);

  // ---- kernels without a workspace (the tests' hooks; sampling.hpp) ----
  void (*mppi_normals_fast)(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                            int count, std::uint32_t g, float* out);
  void (*icdf16_words16)(const std::uint32_t* w, bool high, float* z);
  void (*box_muller_words16)(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);
  void (*philox_lanes)(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                       std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                       std::uint32_t* o3);
};

/// Each backend folder's table (backend/<isa>/backend.cpp); avx512's only where it is built.
namespace portable {
const CpuBackend& backend();
}
namespace avx512 {
const CpuBackend& backend();
}

/// The table of isa (kAuto: see MppiIsa); throws ConfigError naming mppi.isa where unavailable.
const CpuBackend& cpu_backend(MppiIsa isa);
/// The table the functions without a workspace dispatch to (mppi_normals_fast, ...): auto's.
const CpuBackend& default_cpu_backend();
/// Whether this library has the AVX-512 backend, and whether this CPU runs it.
bool avx512_built();
bool avx512_supported_by_cpu();

/// Test hook: what isa = auto resolves to in this process (kAuto: the default rule). The release
/// build's tests run the MPPI tests once per backend this way (tests/mppi/isa_environment.cpp).
void set_auto_isa(MppiIsa isa);

}  // namespace r2r::mppi_detail
