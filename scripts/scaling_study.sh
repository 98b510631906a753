#!/usr/bin/env bash
# The scaling study of docs/scaling.md as suites: suites/scaling-n<N>.toml (one per N, written by
# scripts/scaling_suites.py from the per-N tuning of scripts/scaling_tune.py: 10 generated lines x
# both events x PI, dense LMPC (N <= 100), sparse LMPC, sparse LMPC-L1, MPPI quadratic and
# quadratic+L1 with K sized per N). Each suite runs with
# `r2r study` into OUT/n<N>/ (run CSVs, manifest.txt, summary.csv, tables.md); then
# scripts/plot_scaling.py reads the manifests.
# Usage: scripts/scaling_study.sh OUT [r2r-binary]
# Environment: NS ("6 12 24 48 100 200"), SHARD ("" or I/M: run only that slice of every suite, e.g.
# on M machines; combine each N's shards with `r2r merge OUT*/n<N> --out OUT/n<N>`).
# Timings: one study at a time (--workers 1) so MPPI's 2 threads and the LMPC's one core are not
# shared with the study's other runs; other load on the machine still counts (docs/scaling.md).
set -euo pipefail
OUT=${1:?usage: scaling_study.sh OUT [r2r]}
R2R=${2:-build/release/r2r}
NS=${NS:-"6 12 24 48 100 200"}
HERE=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$OUT"
for n in $NS; do
  args=(study "$HERE/suites/scaling-n$n.toml" --out "$OUT/n$n" --workers 1 --no-plots)
  [ -n "${SHARD:-}" ] && args+=(--shard "$SHARD")
  echo "== N = $n ($(date -u +%H:%M:%S))"
  "$R2R" "${args[@]}" | tail -1
done
if [ -z "${SHARD:-}" ]; then
  /usr/bin/python3 "$HERE/scripts/plot_scaling.py" "$OUT" "$OUT"
fi
