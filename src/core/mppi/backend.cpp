// The CPU backends of the fast MPPI (backend.hpp): which are built, which the CPU runs, what
// isa = auto resolves to, and the test hooks' dispatchers to the default backend.
#include "backend.hpp"

#include <atomic>
#include <string>

#include "r2r/error.hpp"
#include "sampling.hpp"
#include "weights.hpp"

namespace r2r::mppi_detail {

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
    return avx512::backend();
#else
    throw ConfigError("mppi.isa = \"avx512\": this build has no AVX-512 path (it is built where the compiler flags enable "
                      "AVX-512F/DQ, e.g. R2R_NATIVE on an AVX-512 CPU); built: " + mppi_isas_built() +
                      "; use isa = \"auto\" or \"portable\"");
#endif
  }
  return portable::backend();
}

const CpuBackend& default_cpu_backend() { return cpu_backend(MppiIsa::kAuto); }

// ---- the test hooks (sampling.hpp, weights.hpp): the default backend's kernels ----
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
