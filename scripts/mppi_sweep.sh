#!/usr/bin/env bash
# Sensitivity of MPPI on the paper's scenarios to iterations per step, the ESS temperature and the
# cost (docs/results.md, "What made MPPI work"). Prints one Markdown row per setting: mean over
# seeds of the average convergence time [s] and average maximum deviation [%].
#   scripts/mppi_sweep.sh [seeds=3]        (uses build/release/r2r)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-3}
r2r=${R2R_BIN:-build/release/r2r}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "| scenario | cost | iterations | target ESS | conv. time [s] | max dev. [%] | step median [ms] |"
echo "|---|---|---|---|---|---|---|"
for sc in tension-step speed-up; do
  for cost in quadratic quadratic+l1; do
    for it in 1 3 5; do
      for ess in 0 100 300 1000; do
        : > "$tmp/acc"
        for s in $(seq 1 "$seeds"); do
          "$r2r" run -s "scenarios/paper-$sc.toml" -c mppi --cost "$cost" --iterations "$it" \
                --target-ess "$ess" --seed "$s" -o "$tmp/run.csv" |
            awk '$1 == "avg" {c = $2; d = $3} /median/ {t = $4} END {print c, d, t}' >> "$tmp/acc"
        done
        label=$([ "$ess" = 0 ] && echo "off (lambda = 1)" || echo "$ess")
        awk -v sc="$sc" -v cost="$cost" -v it="$it" -v ess="$label" \
          '{c += $1; d += $2; t += $3; n++} END {printf "| %s | %s | %s | %s | %.2f | %.2f | %.1f |\n", sc, cost, it, ess, c/n, d/n, t/n}' "$tmp/acc"
      done
    done
  done
done
