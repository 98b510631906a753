// R2R_TEST_MPPI_ISA=auto|avx512|portable: the CPU ISA path isa = auto resolves to in this test
// binary (tests/CMakeLists.txt runs the MPPI tests once more with "portable"). Unset: the default.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "mppi/backend.hpp"

namespace {
const bool kIsaFromEnvironment = [] {
  const char* v = std::getenv("R2R_TEST_MPPI_ISA");
  if (v == nullptr || *v == '\0') return false;
  const std::string s = v;
  r2r::MppiIsa isa;
  if (s == "auto") {
    isa = r2r::MppiIsa::kAuto;
  } else if (s == "avx512") {
    isa = r2r::MppiIsa::kAvx512;
  } else if (s == "portable") {
    isa = r2r::MppiIsa::kPortable;
  } else {
    std::fprintf(stderr, "R2R_TEST_MPPI_ISA = '%s': must be auto, avx512 or portable\n", v);
    std::exit(2);
  }
  if (!r2r::mppi_isa_available(isa)) {
    std::fprintf(stderr, "R2R_TEST_MPPI_ISA = '%s': this build or CPU cannot run it (built: %s)\n", v,
                 r2r::mppi_isas_built().c_str());
    std::exit(2);
  }
  r2r::mppi_detail::set_auto_isa(isa);
  return true;
}();
}  // namespace
