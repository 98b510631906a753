#pragma once
// Private to r2r_core: the kernel interface of the fast CPU MPPI. One table of the phase functions
// per ISA path (avx512, portable), each compiled from the same phase files into its own namespace
// (isa.hpp); the controller's workspace holds the table MppiSettings::isa resolves to.
#include <cstdint>
#include <span>

#include "r2r/mppi.hpp"
#include "workspace.hpp"

namespace r2r::mppi_detail {

struct CpuBackend {
  const char* name;  ///< "avx512" | "portable"
  // The phases (sampling.hpp, rollout.hpp, weights.hpp).
  void (*sample_block)(const Workspace&, BlockScratch&, int blk, std::uint32_t iteration, const std::uint8_t* need);
  void (*rollout_block)(const Workspace&, BlockScratch&, int blk, double* part_sums);
  void (*accumulate_block)(Workspace&, BlockScratch&, int blk, double temperature);
  CostSummary (*summarize_costs)(Workspace&);
  double (*ess_at)(const Workspace&, const float* costs, float m, double t, float* scratch);
  double (*temperature_for_target)(const Workspace&, const CostSummary&, double target, float* scratch);
  double (*temperature_with_following_r)(Workspace&, CostSummary&, double target, float* scratch);
  void (*reweight_block)(Workspace&, BlockScratch&, int blk, std::uint32_t iteration, const CostSummary&, double temperature);
  Combined (*combine_blocks)(Workspace&, double temperature, std::span<double> part_sums);
  // Kernels without a workspace (the tests' hooks).
  void (*mppi_normals_fast)(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0,
                            int count, std::uint32_t g, float* out);
  void (*icdf16_words16)(const std::uint32_t* w, bool high, float* z);
  void (*box_muller_words16)(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs);
  void (*weighted_row_sums)(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes);
  void (*philox_lanes)(const std::uint32_t* c0, int count, std::uint32_t c1, std::uint32_t c2, std::uint32_t c3,
                       std::uint32_t k0, std::uint32_t k1, std::uint32_t* o0, std::uint32_t* o1, std::uint32_t* o2,
                       std::uint32_t* o3);
};

// Each ISA path's table is mppi_detail::isa_<path>::backend_table() (backend_table.cpp, compiled
// per ISA path; declared where used, in backend.cpp: its namespace is inline in the phase files).

/// The table of isa (kAuto: see MppiIsa); throws ConfigError naming mppi.isa where unavailable.
const CpuBackend& cpu_backend(MppiIsa isa);
/// The table the functions without a workspace dispatch to (mppi_normals_fast, ...): auto's.
const CpuBackend& default_cpu_backend();
/// Whether this library has the AVX-512 path, and whether this CPU runs it.
bool avx512_built();
bool avx512_supported_by_cpu();

/// Test hook: what isa = auto resolves to in this process (kAuto: the default rule). The release
/// build's tests run the MPPI tests once per ISA path this way (tests/mppi/isa_environment.cpp).
void set_auto_isa(MppiIsa isa);

}  // namespace r2r::mppi_detail
