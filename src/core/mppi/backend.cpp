// The CPU ISA paths of the fast MPPI (backend.hpp): which are built, which the CPU runs, what
// isa = auto resolves to, and the dispatchers the controller and the tests call (isa.hpp).
#include "backend.hpp"

#include <atomic>
#include <string>

#include "r2r/error.hpp"
#include "rollout.hpp"
#include "sampling.hpp"
#include "weights.hpp"

namespace r2r::mppi_detail {

#if defined(R2R_MPPI_HAVE_AVX512_PATH)
namespace isa_avx512 {
const CpuBackend& backend_table();
}
#endif
namespace isa_portable {
const CpuBackend& backend_table();
void weighted_row_sums_reference(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                                 float* lanes);
}

bool avx512_built() {
#if defined(R2R_MPPI_HAVE_AVX512_PATH)
  return true;
#else
  return false;
#endif
}

bool avx512_supported_by_cpu() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  // CPUID and the OS's saving of the ZMM registers (XCR0), as libgcc checks them.
  static const bool ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
  return ok;
#else
  return false;
#endif
}

namespace {
std::atomic<int> g_auto_isa{static_cast<int>(MppiIsa::kAuto)};

MppiIsa resolve(MppiIsa isa) {
  if (isa == MppiIsa::kAuto) {
    const auto forced = static_cast<MppiIsa>(g_auto_isa.load(std::memory_order_relaxed));
    if (forced != MppiIsa::kAuto) return forced;
    return avx512_built() && avx512_supported_by_cpu() ? MppiIsa::kAvx512 : MppiIsa::kPortable;
  }
  return isa;
}
}  // namespace

void set_auto_isa(MppiIsa isa) { g_auto_isa.store(static_cast<int>(isa), std::memory_order_relaxed); }

const CpuBackend& cpu_backend(MppiIsa isa) {
  const MppiIsa r = resolve(isa);
  if (r == MppiIsa::kAvx512) {
#if defined(R2R_MPPI_HAVE_AVX512_PATH)
    if (!avx512_supported_by_cpu())
      throw ConfigError("mppi.isa = \"avx512\": this CPU does not support AVX-512F/DQ; use isa = \"auto\" or \"portable\"");
    return isa_avx512::backend_table();
#else
    throw ConfigError("mppi.isa = \"avx512\": this build has no AVX-512 path (it is built where the compiler flags enable "
                      "AVX-512F/DQ, e.g. R2R_NATIVE on an AVX-512 CPU); built: " + mppi_isas_built() +
                      "; use isa = \"auto\" or \"portable\"");
#endif
  }
  return isa_portable::backend_table();
}

const CpuBackend& default_cpu_backend() { return cpu_backend(MppiIsa::kAuto); }

// ---- dispatchers (isa.hpp): the phase functions outside the phase files ----
void sample_block(const Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const std::uint8_t* need) {
  ws.backend->sample_block(ws, w, blk, iteration, need);
}
void rollout_block(const Workspace& ws, BlockScratch& w, int blk, double* part_sums) {
  ws.backend->rollout_block(ws, w, blk, part_sums);
}
void accumulate_block(Workspace& ws, BlockScratch& w, int blk, double temperature) {
  ws.backend->accumulate_block(ws, w, blk, temperature);
}
CostSummary summarize_costs(Workspace& ws) { return ws.backend->summarize_costs(ws); }
double ess_at(const Workspace& ws, const float* costs, float m, double t, float* scratch) {
  return ws.backend->ess_at(ws, costs, m, t, scratch);
}
double temperature_for_target(const Workspace& ws, const CostSummary& summary, double target, float* scratch) {
  return ws.backend->temperature_for_target(ws, summary, target, scratch);
}
double temperature_with_following_r(Workspace& ws, CostSummary& summary, double target, float* scratch) {
  return ws.backend->temperature_with_following_r(ws, summary, target, scratch);
}
void reweight_block(Workspace& ws, BlockScratch& w, int blk, std::uint32_t iteration, const CostSummary& summary,
                    double temperature) {
  ws.backend->reweight_block(ws, w, blk, iteration, summary, temperature);
}
Combined combine_blocks(Workspace& ws, double temperature, std::span<double> part_sums) {
  return ws.backend->combine_blocks(ws, temperature, part_sums);
}
void mppi_normals_fast(std::uint64_t seed, std::uint32_t step, std::uint32_t iteration, std::uint32_t sample0, int count,
                       std::uint32_t g, float* out) {
  default_cpu_backend().mppi_normals_fast(seed, step, iteration, sample0, count, g, out);
}
void icdf16_words16(const std::uint32_t* w, bool high, float* z) { default_cpu_backend().icdf16_words16(w, high, z); }
void box_muller_words16(const std::uint32_t* a, const std::uint32_t* b, float* zc, float* zs) {
  default_cpu_backend().box_muller_words16(a, b, zc, zs);
}
void weighted_row_sums(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe, float* lanes) {
  default_cpu_backend().weighted_row_sums(wt, rows, stride, nrows, swe, lanes);
}
void weighted_row_sums_reference(const float* wt, const float* rows, std::size_t stride, int nrows, double* swe,
                                 float* lanes) {
  isa_portable::weighted_row_sums_reference(wt, rows, stride, nrows, swe, lanes);  // the same loops on every path
}

}  // namespace r2r::mppi_detail

namespace r2r {

const char* to_string(MppiIsa v) {
  switch (v) {
    case MppiIsa::kAuto: return "auto";
    case MppiIsa::kAvx512: return "avx512";
    case MppiIsa::kPortable: return "portable";
  }
  return "?";
}

const char* mppi_backend() { return mppi_detail::default_cpu_backend().name; }

std::string mppi_isas_built() { return mppi_detail::avx512_built() ? "avx512 portable" : "portable"; }

bool mppi_isa_available(MppiIsa isa) {
  if (isa != MppiIsa::kAvx512) return true;
  return mppi_detail::avx512_built() && mppi_detail::avx512_supported_by_cpu();
}

const char* mppi_resolve_isa(MppiIsa isa) { return mppi_detail::cpu_backend(isa).name; }

int mppi_block_size(int n, int horizon_points, int samples) {
  return mppi_detail::choose_block_size(n, horizon_points, samples);
}

}  // namespace r2r
