#!/usr/bin/env bash
# The fast MPPI's CPU backends stay behind their kernel table (src/core/mppi/backend.hpp,
# docs/mppi.md "Backend"): the phase files (src/core/mppi/*.{cpp,hpp}) have no #if on the ISA and
# no intrinsics; intrinsics live in backend/avx512/ only; every CPU backend folder fills its table.
set -euo pipefail
cd "$(dirname "$0")/../src/core/mppi"
fail=0
for f in *.cpp *.hpp; do
  [ "$f" = backend.cpp ] && continue  # which backends are built: the one place with such an #if
  if grep -nE '^[[:space:]]*#[[:space:]]*(if|ifdef|ifndef|elif).*(AVX|R2R_MPPI_|__SSE|__ARM|ISA)' "$f"; then
    echo "$f: an #if on the ISA in a phase file (put the ISA-specific part in backend/<isa>/)"; fail=1
  fi
  if grep -nE '_mm512_|__m512|immintrin\.h' "$f"; then
    echo "$f: intrinsics in a phase file (they belong in backend/avx512/)"; fail=1
  fi
done
for f in $(find backend -name '*.cpp' -o -name '*.hpp' -o -name '*.cu'); do
  case "$f" in backend/avx512/*) continue ;; esac
  if grep -lE '_mm512_|__m512|immintrin\.h' "$f"; then echo "$f: AVX-512 intrinsics outside backend/avx512/"; fail=1; fi
done
for d in backend/*/; do
  isa=$(basename "$d")
  [ "$isa" = cuda ] && continue  # the CUDA backend replaces the whole step, not the kernel table
  grep -q "^namespace r2r::mppi_detail::$isa {" "$d/backend.cpp" 2>/dev/null &&
    grep -q "^const CpuBackend& backend() {" "$d/backend.cpp" ||
    { echo "$d: no backend.cpp defining r2r::mppi_detail::$isa::backend() (the folder's CpuBackend table)"; fail=1; }
  grep -q "^namespace $isa {" backend.hpp || { echo "backend.hpp does not declare $isa::backend()"; fail=1; }
done
exit $fail
