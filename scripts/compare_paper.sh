#!/usr/bin/env bash
# Compares an `r2r paper` output directory with a reference one (e.g. /work/golden/paper) on
# everything that is not a wall-clock time:
#   runs/*.csv   byte for byte without the compute_time_s column,
#   summary.csv  byte for byte on the reference's columns (newer columns, e.g. diverged_runs, ignored),
#   tables.md    byte for byte without the step-time columns (median, p99, deadline misses) and,
#                with --ignore-descriptions, without the "Controllers:" descriptions.
# Usage: scripts/compare_paper.sh [--ignore-descriptions] OUT REFERENCE   (exit 0: identical)
set -euo pipefail
ignore_desc=0
if [[ "${1:-}" == "--ignore-descriptions" ]]; then ignore_desc=1; shift; fi
out=$1 ref=$2
fail=0
drop_compute() { awk -F, -v OFS=, 'NR==1{for(i=1;i<=NF;i++) if($i=="compute_time_s") c=i} {if(c){for(i=c;i<NF;i++) $i=$(i+1); NF--} print}' "$1"; }
for f in "$ref"/runs/*.csv; do
  name=$(basename "$f")
  if [[ ! -f "$out/runs/$name" ]]; then echo "missing: runs/$name"; fail=1; continue; fi
  cmp -s <(drop_compute "$f") <(drop_compute "$out/runs/$name") || { echo "differs: runs/$name"; fail=1; }
done
ncol=$(head -1 "$ref/summary.csv" | awk -F, '{print NF}')
cmp -s <(cut -d, -f1-"$ncol" "$out/summary.csv") "$ref/summary.csv" || { echo "differs: summary.csv"; fail=1; }
mask_tables() {
  awk -v d="$ignore_desc" '
    /^\| / && gsub(/\|/, "|") == 9 && !/IAE/ { n = split($0, c, "|"); s = ""; for (i = 1; i <= 6; i++) s = s c[i] "|"; print s; next }
    d && /^- `/ { sub(/`: .*/, "`"); print; next }
    { print }' "$1"
}
cmp -s <(mask_tables "$ref/tables.md") <(mask_tables "$out/tables.md") || { echo "differs: tables.md"; fail=1; }
[[ $fail == 0 ]] && echo "identical to $ref (wall-clock columns aside): $(ls "$ref"/runs/*.csv | wc -l) runs, summary.csv, tables.md"
exit $fail
