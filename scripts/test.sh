#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite three times: an optimised build,
# an ASan/UBSan build (memory errors and undefined behaviour fail the run) and the portable MPPI
# backend (R2R_MPPI_BACKEND=portable: no intrinsics; checked against the same oracle tests).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
jobs=$(nproc)
for preset in release asan portable; do
  echo "== $preset: configure + build"
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset" -j "$jobs"
  echo "== $preset: tests"
  ctest --preset "$preset" -j "$jobs"
done
echo "== examples"
./build/release/example_01_closed_loop >/dev/null
./build/release/example_02_custom_cost >/dev/null
./build/release/example_03_mppi_l1
echo "== installed package: install to a temporary prefix, build and run a consumer project"
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install build/release --prefix "$prefix/usr" >/dev/null
cmake -S examples/installed_package -B "$prefix/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix/usr" >/dev/null
cmake --build "$prefix/build" >/dev/null
"$prefix/build/consumer" scenarios/paper-tension-step.toml
echo "all tests passed"
