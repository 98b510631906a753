#!/usr/bin/env bash
# Runs one shard of study suites with two r2r binaries (e.g. a build of an older commit and this
# one) and compares every run CSV cell for cell, the wall-clock column compute_time_s aside: the
# check that a refactor keeps the suites' metrics (docs/study.md, "Shards").
#   scripts/compare_shards.sh OLD_R2R NEW_R2R SUITE:I/N [SUITE:I/N ...]
# e.g. scripts/compare_shards.sh /tmp/old/r2r build/release/r2r where-mppi-wins-fair:7/30 scaling-n6:5/40
# SUITE is a file of suites/ (without .toml) or a path. Exit status 0: every run identical.
set -uo pipefail
[ $# -ge 3 ] || { sed -n 2,8p "$0"; exit 2; }
old=$1 new=$2; shift 2
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
drop() { awk -F, -v OFS=, 'NR==1{for(i=1;i<=NF;i++) if($i=="compute_time_s") c=i} {if(c){for(i=c;i<NF;i++) $i=$(i+1); NF--} print}' "$1"; }
fail=0
for spec in "$@"; do
  suite=${spec%%:*} shard=${spec#*:}
  [ -f "$suite" ] || suite=$root/suites/$suite.toml
  name=$(basename "$suite" .toml)
  for side in old new; do
    bin=$old; [ $side = new ] && bin=$new
    if ! "$bin" study "$suite" --shard "$shard" --out "$work/$side-$name" > "$work/$side-$name.log" 2>&1; then
      echo "$name $shard: the $side binary failed:"; tail -3 "$work/$side-$name.log"; fail=1; continue 2
    fi
  done
  n=0 d=0
  for f in "$work/old-$name"/runs/*.csv; do
    n=$((n + 1))
    g=$work/new-$name/runs/$(basename "$f")
    if [ ! -f "$g" ] || ! cmp -s <(drop "$f") <(drop "$g"); then d=$((d + 1)); echo "differs: $name $(basename "$f")"; fi
  done
  [ "$(ls "$work/new-$name"/runs | wc -l)" -eq "$n" ] || { echo "$name: the new binary wrote another number of runs"; d=$((d + 1)); }
  echo "$name shard $shard: $n runs, $d differ"
  [ $d -eq 0 ] || fail=1
done
exit $fail
