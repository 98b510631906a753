#pragma once
// What the linked r2r library was built with: version, compiler, CPU flags, the vector ISA the
// compiler actually enabled, the MPPI backend and Eigen's alignment. The installed package forces
// no CPU flags on consumers; this is where a user reads what the library itself needs.
#include <string>

namespace r2r {

struct BuildInfo {
  std::string version;       ///< e.g. "0.1.0"
  std::string compiler;      ///< e.g. "GNU 12.2.0"
  std::string isa_flags;     ///< the CPU flags of the library's own code, e.g. "-march=native"
  std::string vector_isa;    ///< what those flags enabled: "avx512", "avx2", "sse2", ...
  std::string mppi_backend;  ///< the CPU ISA path isa = auto runs: "avx512" | "portable"
  std::string mppi_isas;     ///< the CPU ISA paths built: "avx512 portable" | "portable" (R2R_MPPI_BACKEND)
  int eigen_max_align_bytes = 0;  ///< EIGEN_MAX_ALIGN_BYTES the library was compiled with
};

/// The build of the linked library (computed inside the library, not from the caller's flags).
BuildInfo build_info();
/// One line: "r2r 0.1.0 (GNU 12.2.0, -march=native: avx512, MPPI backend avx512 of avx512 portable,
/// Eigen align 64)": the path isa = auto uses, of those built.
std::string build_info_line();

}  // namespace r2r
