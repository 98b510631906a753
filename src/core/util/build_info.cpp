// r2r::build_info(): the configuration recorded by CMake plus what the compiler enabled here.
#include "r2r/build_info.hpp"

#include <Eigen/Core>

#include "r2r/build_config.hpp"
#include "r2r/mppi.hpp"

static_assert(EIGEN_MAX_ALIGN_BYTES == R2R_EIGEN_MAX_ALIGN_BYTES && EIGEN_MAX_STATIC_ALIGN_BYTES == R2R_EIGEN_MAX_ALIGN_BYTES,
              "r2r::core must be compiled with its Eigen alignment definitions (CMakeLists.txt)");

namespace r2r {

namespace {
const char* vector_isa() {
#if defined(__AVX512F__)
  return "avx512";
#elif defined(__AVX2__)
  return "avx2";
#elif defined(__AVX__)
  return "avx";
#elif defined(__SSE2__)
  return "sse2";
#else
  return "scalar";
#endif
}
}  // namespace

BuildInfo build_info() {
  BuildInfo b;
  b.version = R2R_VERSION_STRING;
  b.compiler = R2R_BUILD_COMPILER;
  b.isa_flags = R2R_BUILD_ISA_FLAGS;
  b.vector_isa = vector_isa();
  b.mppi_backend = mppi_backend();
  b.mppi_isas = mppi_isas_built();
  b.eigen_max_align_bytes = EIGEN_MAX_ALIGN_BYTES;
  return b;
}

std::string build_info_line() {
  const BuildInfo b = build_info();
  return "r2r " + b.version + " (" + b.compiler + ", " + b.isa_flags + ": " + b.vector_isa + ", MPPI backend " +
         b.mppi_backend + " of " + b.mppi_isas + ", Eigen align " + std::to_string(b.eigen_max_align_bytes) + ")";
}

}  // namespace r2r
