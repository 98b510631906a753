#!/usr/bin/env bash
# Quick comparison for issue 19: mppi vs mppi+effects (and +kf) vs lmpc on four real-* scenarios,
# seeds 1..3, K = ${K:-3000} samples for every MPPI row (the paper's 30 000 is 10x the time on the
# generic effects path). Prints one line per run: scenario, controller, seed, avg IAE [N s],
# avg max_dev [%], median step time. Usage: scripts/mppi_effects_compare.sh [build/release/r2r]
set -euo pipefail
R2R=${1:-build/release/r2r}
K=${K:-3000}
for sc in real-backlash real-slack-startup real-drive-rate-delay real-rewind; do
  for c in mppi mppi+effects mppi+effects+kf lmpc; do
    for seed in 1 2 3; do
      out=$("$R2R" run -s "scenarios/$sc.toml" -c "$c" --seed "$seed" --samples "$K" 2>&1)
      avg=$(echo "$out" | awk '$1 == "avg" {print $4, $3}')
      st=$(echo "$out" | awk '/^step time/ {print $4}')
      fin=$(echo "$out" | grep -c "non-finite" || true)
      echo "$sc $c $seed IAE_avg=${avg% *} maxdev_avg=${avg#* } step_ms=$st nonfinite_msgs=$fin"
    done
  done
done
