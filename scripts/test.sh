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
echo "== installed package: install to a temporary prefix, build and run a consumer project"
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install build/release --prefix "$prefix/usr" >/dev/null
cmake -S examples/installed_package -B "$prefix/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix/usr" >/dev/null
cmake --build "$prefix/build" >/dev/null
"$prefix/build/consumer" scenarios/paper-tension-step.toml
echo "== installed r2r paper finds share/r2r/ (suite, scenarios) from another working directory"
(cd "$prefix" && "$prefix/usr/bin/r2r" paper --seeds 1 --samples 400 --ess-iterations 1 --shard 1/40 --no-plots \
   --out "$prefix/paper-slice" >/dev/null)
echo "all tests passed"
