#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite in two builds: an optimised one
# (whose ctest runs the MPPI tests on both CPU ISA paths, avx512 and portable, built into the same
# library: the "portable:" entries, label mppi_portable) and an ASan/UBSan one that builds only what
# its tests run (memory errors and undefined behaviour fail the run). docs/testing.md.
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
echo "== python: pytest tests/python and examples/python against build/release (/usr/bin/python3)"
test -f build/release/python/r2r/__init__.py || { echo "the Python package was not built (see CMake's 'r2r Python package' message)"; exit 1; }
rc=0
PYTHONPATH=build/release/python /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python || rc=$?
[ "$rc" -eq 5 ] && echo "pytest collected no tests in tests/python"
[ "$rc" -eq 0 ] || exit 1
for ex in examples/python/*.py; do
  echo "-- $ex"
  PYTHONPATH=build/release/python MPLBACKEND=Agg timeout 300 /usr/bin/python3 "$ex" --quick >/dev/null
done
echo "== installed package: install to a temporary prefix, build and run a consumer project"
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install build/release --prefix "$prefix/usr" >/dev/null
if grep -rq -- "-march" "$prefix"/usr/lib*/cmake/r2r/ "$prefix"/usr/lib/*/cmake/r2r/ 2>/dev/null; then
  echo "the installed CMake package forces -march on consumers"; exit 1
fi
cmake -S examples/installed_package -B "$prefix/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix/usr" \
  -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
cmake --build "$prefix/build" >/dev/null
if grep -q -- "-march" "$prefix/build/compile_commands.json"; then
  echo "the consumer was compiled with a -march flag it did not ask for"; exit 1
fi
"$prefix/build/consumer" scenarios/paper-tension-step.toml
echo "== installed r2r paper finds share/r2r/ (suite, scenarios) from another working directory"
(cd "$prefix" && "$prefix/usr/bin/r2r" paper --seeds 1 --samples 400 --ess-iterations 1 --shard 1/40 --no-plots \
   --out "$prefix/paper-slice" >/dev/null)
echo "== python package: cmake --install --component python into a temporary prefix, import from there"
cmake --install build/release --component python --prefix "$prefix/py" >/dev/null
site=$(cd "$prefix/py" && find . -name __init__.py -path "*/r2r/*" | head -1 | xargs dirname | xargs dirname)
(cd /tmp && PYTHONPATH="$prefix/py/$site" /usr/bin/python3 -c "import r2r; r2r.run(r2r.paper_tension_step(), 'pi')")
echo "all tests passed"
