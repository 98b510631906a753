#!/usr/bin/env bash
# Full check of the line generator: `r2r scenario` for N = 6..200, both events, loaded by `r2r run`
# with every controller for a few steps (the default test suite runs a small subset; this is the
# sweep). Usage: scripts/check_generated.sh [build/release/r2r] [steps]
set -euo pipefail
R2R=${1:-build/release/r2r}
STEPS=${2:-5}
dur=$(awk -v s="$STEPS" 'BEGIN { printf "%.2f", s * 0.01 }')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
controllers="mppi lmpc lmpc-l1 pi ff"
if "$R2R" run --help | grep -q nmpc; then controllers="$controllers nmpc"; fi
for n in 6 12 24 48 100 200; do
  for ev in tension-step speed-ramp; do
    f="$tmp/n$n-$ev.toml"
    "$R2R" scenario --spans "$n" --event "$ev" --seed 1 --duration "$dur" --out "$f" >/dev/null
    for c in $controllers; do
      if "$R2R" run -s "$f" -c "$c" --samples 1000 -o "$tmp/out.csv" >/dev/null 2>"$tmp/err"; then
        echo "ok   N=$n $ev $c"
      else
        echo "FAIL N=$n $ev $c: $(cat "$tmp/err")"
        exit 1
      fi
    done
  done
done
