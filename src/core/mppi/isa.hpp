#pragma once
// Private to r2r_core: the namespace of one CPU ISA path (backend.hpp). The phase files
// (sampling.cpp, weights.cpp, regenerate.cpp, rollout*.cpp: every src/core/mppi/*.cpp that opens
// `namespace r2r::mppi_detail::inline R2R_MPPI_ISA`) are compiled once per ISA path, with
// R2R_MPPI_ISA = isa_avx512 (and R2R_MPPI_BACKEND_AVX512) or isa_portable (CMakeLists.txt). Their
// headers declare the phase functions inside R2R_MPPI_ISA_BEGIN / R2R_MPPI_ISA_END: in a phase
// file that is the file's own inline namespace (so its calls stay within its ISA path); anywhere
// else (the controller, tests) they are the dispatchers of backend.cpp, which forward to the
// workspace's ISA path (Workspace::backend).
#if defined(R2R_MPPI_ISA)
#define R2R_MPPI_ISA_BEGIN inline namespace R2R_MPPI_ISA {
#define R2R_MPPI_ISA_END }
#else
#define R2R_MPPI_ISA_BEGIN
#define R2R_MPPI_ISA_END
#endif
