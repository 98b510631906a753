#!/usr/bin/env bash
# The "where does MPPI win" suite of docs/where-mppi-wins.md: every line-effect and criterion
# scenario x {PI, LMPC, LMPC-L1, MPPI} with and without the Kalman estimator, 10 seeds (common random
# numbers), two jobs at a time; the 4-minute winding scenario with 3 seeds; the controllers that
# know the drive ('+drive') on the two drive scenarios; the LMPCs' exact criterion forms
# ([quality] lmpc_exact); the NMPC offline bound on two scenarios (3 seeds, only if built with
# Ipopt); the figure. Takes ~25 minutes on 2 cores. Usage: scripts/where_mppi_wins.sh [OUT_DIR] [SEEDS]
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
DRIVE=pi,lmpc,lmpc+kf,lmpc+drive,lmpc-l1,lmpc-l1+kf,lmpc-l1+drive,mppi,mppi+kf,mppi+drive,lmpc+drive+kf,lmpc-l1+drive+kf,mppi+drive+kf
"$R2R" wins --seeds "$SEEDS" --workers 2 -c "$DRIVE" -o "$OUT/drive" \
  -s scenarios/real-drive-limits.toml scenarios/real-drive-rate-delay.toml
"$R2R" wins --seeds "$SEEDS" --workers 2 -c lmpc,lmpc-l1 -o "$OUT/exact" \
  -s scenarios/criterion-limits.toml scenarios/criterion-limits-exact.toml \
     scenarios/criterion-max.toml scenarios/criterion-max-exact.toml
# NMPC: an offline bound (Ipopt; it does not fit the 10 ms period reliably, docs/where-mppi-wins.md).
"$R2R" wins --seeds 3 --workers 2 -c lmpc,nmpc -o "$OUT/nmpc" \
  -s scenarios/real-slack-startup.toml scenarios/real-mismatch.toml ||
  echo "nmpc rows skipped (is r2r built with Ipopt?)" >&2
/usr/bin/python3 scripts/plot_where_mppi_wins.py "$OUT/where-mppi-wins.png" "$OUT/effects/summary.csv" \
  "$OUT/drive/summary.csv" "$OUT/exact/summary.csv"
cat "$OUT"/*/tables.md
