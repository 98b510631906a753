#!/usr/bin/env bash
# The "where does MPPI win" suite of docs/where-mppi-wins.md: every line-effect and criterion
# scenario x {PI, LMPC, LMPC-L1, MPPI} with and without the Kalman estimator, 10 seeds (common random
# numbers), two jobs at a time; the 4-minute winding scenario with 3 seeds. Takes ~10 minutes on 2
# cores. Usage: scripts/where_mppi_wins.sh [OUT_DIR] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-build/where-mppi-wins}
SEEDS=${2:-10}
R2R=${R2R:-build/release/r2r}
CTRL=pi,lmpc,lmpc+kf,lmpc-l1,lmpc-l1+kf,mppi,mppi+kf
"$R2R" wins --seeds "$SEEDS" --workers 2 -c "$CTRL" -o "$OUT/effects" \
  -s scenarios/real-slack-startup.toml scenarios/real-drive-limits.toml scenarios/real-measurement.toml \
     scenarios/real-mismatch.toml scenarios/real-backlash.toml \
     scenarios/criterion-band.toml scenarios/criterion-limits.toml scenarios/criterion-max.toml
"$R2R" wins --seeds 3 --workers 2 -c pi,lmpc,lmpc+kf,lmpc-l1+kf,mppi+kf -o "$OUT/rewind" -s scenarios/real-rewind.toml
cat "$OUT/effects/tables.md" "$OUT/rewind/tables.md"
