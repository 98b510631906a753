#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite twice: an optimised build and an
# ASan/UBSan build (memory errors and undefined behaviour fail the run).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
jobs=$(nproc)
for preset in release asan; do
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
echo "all tests passed"
