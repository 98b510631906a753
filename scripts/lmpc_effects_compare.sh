#!/usr/bin/env bash
# Issue 19 item 3: lmpc+effects against lmpc, lmpc+drive and mppi+effects on four real-* scenarios
# (r2r wins: seeds 1..${SEEDS:-3}, common random numbers), K = ${K:-3000} samples for the MPPI row
# (the scenario copies under OUT/scenarios differ from scenarios/ in [mppi] samples only).
# Usage: scripts/lmpc_effects_compare.sh [OUT] [build/release/r2r]; tables in OUT/tables.md.
set -euo pipefail
OUT=${1:-/tmp/lmpc_effects_compare}
R2R=${2:-build/release/r2r}
K=${K:-3000}
SEEDS=${SEEDS:-3}
mkdir -p "$OUT/scenarios"
files=()
for sc in real-drive-limits real-rewind real-backlash real-slack-startup; do
  sed "s/^samples = [0-9]*/samples = $K/" "scenarios/$sc.toml" > "$OUT/scenarios/$sc.toml"
  files+=("$OUT/scenarios/$sc.toml")
done
# lmpc+drive needs a rate limit or a delay: real-drive-limits only.
"$R2R" wins -s "${files[0]}" -c lmpc,lmpc+drive,lmpc+effects,lmpc-l1+effects,mppi+effects \
  --seeds "$SEEDS" --workers "${WORKERS:-2}" -o "$OUT/wins-drive"
"$R2R" wins -s "${files[@]:1}" -c lmpc,lmpc+effects,lmpc-l1+effects,mppi+effects \
  --seeds "$SEEDS" --workers "${WORKERS:-2}" -o "$OUT/wins-other"
echo "tables: $OUT/wins-drive/tables.md $OUT/wins-other/tables.md"
