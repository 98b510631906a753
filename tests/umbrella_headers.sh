#!/usr/bin/env bash
# Every public header is reachable from an umbrella header: include/r2r/*.hpp from r2r/r2r.hpp
# (except nmpc.hpp, its own library, and the umbrellas), include/r2r/io/*.hpp and r2r/study.hpp (the
# study engine, library r2r::study on top of r2r::io) from r2r/io.hpp.
set -euo pipefail
cd "$(dirname "$0")/../include"
fail=0
for h in r2r/*.hpp; do
  case "$h" in r2r/r2r.hpp|r2r/io.hpp|r2r/nmpc.hpp|r2r/study.hpp) continue ;; esac
  grep -qx "#include \"$h\"" r2r/r2r.hpp || { echo "r2r/r2r.hpp does not include $h"; fail=1; }
done
for h in r2r/io/*.hpp r2r/study.hpp; do
  grep -qx "#include \"$h\"" r2r/io.hpp || { echo "r2r/io.hpp does not include $h"; fail=1; }
done
for u in r2r/r2r.hpp r2r/io.hpp; do
  for inc in $(sed -n 's/^#include "\(.*\)"$/\1/p' "$u"); do
    [ -f "$inc" ] || { echo "$u includes $inc, which does not exist"; fail=1; }
  done
done
exit $fail
