#!/usr/bin/env bash
# The tables and figures of docs/where-mppi-wins.md.
#
# 1. The fair rerun (issue 19), through `r2r study`: suites/where-mppi-wins-fair.toml (six
#    real-line scenarios and four of them with every drive held to 500 N m/s, x the rows, 10 seeds),
#    suites/where-mppi-wins-rewind.toml (the winding roll with and without the limit, 3 seeds),
#    suites/where-mppi-wins-control.toml (what the rollout effects add on backlash); the figure
#    (docs/figures/where-mppi-wins-fair.png) and the doc's compact tables. About 40 minutes on 2 cores.
# 2. With FIRST=1 also the first comparison (issue 10: every line-effect and criterion scenario x
#    {PI, LMPC, LMPC-L1, MPPI} with and without the Kalman estimator at the paper's settings, the
#    '+drive' rows, the exact criterion forms, the NMPC bound, the first figure): ~25 more minutes.
#
# Usage: scripts/where_mppi_wins.sh [OUT_DIR] [SEEDS]     (SEEDS replaces the fair suite's 10)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-build/where-mppi-wins}
SEEDS=${2:-10}
R2R=${R2R:-build/release/r2r}
mkdir -p "$OUT"
"$R2R" study suites/where-mppi-wins-fair.toml --seeds "$SEEDS" --workers 2 -o "$OUT/fair"
"$R2R" study suites/where-mppi-wins-rewind.toml --workers 2 -o "$OUT/fair-rewind"
"$R2R" study suites/where-mppi-wins-control.toml --seeds "$SEEDS" --workers 1 -o "$OUT/fair-control"
# Sampling the parameter uncertainty (the doc's last section).
"$R2R" study suites/uncertainty-mismatch.toml --seeds "$SEEDS" --workers 2 -o "$OUT/uncertainty-mismatch"
"$R2R" study suites/uncertainty-modulus.toml --seeds "$SEEDS" --workers 2 -o "$OUT/uncertainty-modulus"
/usr/bin/python3 scripts/plot_where_mppi_wins_fair.py "$OUT/where-mppi-wins-fair.png" \
  "$OUT/fair/summary.csv" "$OUT/fair-rewind/summary.csv"
# The compact tables of the doc (IAE, band, torque activity, step time per row and scenario).
/usr/bin/python3 scripts/where_mppi_wins_tables.py "$OUT/fair/tables.md" "$OUT/fair-rewind/tables.md" \
  "$OUT/fair-control/tables.md" | tee "$OUT/fair-tables.md"
[ "${FIRST:-0}" = 1 ] || exit 0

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
