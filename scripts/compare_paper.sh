#!/usr/bin/env bash
# Compares an `r2r paper` output directory with a reference one (e.g. /work/golden/paper) on
# everything that is not a wall-clock time, and on what both sides have: a newer output may add
# rows (controllers), columns and tables, and is still "identical" when everything the reference
# has is unchanged.
#   runs/*.csv   the reference's runs, byte for byte without the compute_time_s column (runs of new
#                rows are not compared);
#   summary.csv  the reference's rows (scenario, controller, span) on the reference's columns, by
#                column name, as text (newer columns, e.g. diverged_runs or torque_tv_mean, and the
#                rows of new controllers ignored);
#   tables.md    byte for byte on the reference's tables and rows: the output's lines of controllers
#                the reference does not have (table rows, reduction bullets, calibration sentences,
#                descriptions) and its tables whose header the reference lacks (e.g. the torque
#                activity table) are dropped first; the step-time columns (median, p99, deadline
#                misses) are masked and, with --ignore-descriptions, the "Controllers:" descriptions.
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
/usr/bin/python3 - "$out" "$ref" "$ignore_desc" <<'EOF' || fail=1
import csv, re, sys
out, ref, ignore_desc = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
bad = False

def rows(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        head = next(r)
        return head, {(x[0], x[1], x[2]): dict(zip(head, x)) for x in r}

rh, rr = rows(f"{ref}/summary.csv")
oh, orow = rows(f"{out}/summary.csv")
missing_cols = [c for c in rh if c not in oh]
if missing_cols:
    print("differs: summary.csv lacks the reference's columns", ",".join(missing_cols)); bad = True
for key, want in rr.items():
    got = orow.get(key)
    if got is None:
        print("differs: summary.csv lacks the row", ",".join(key)); bad = True; continue
    for c in rh:
        if c in oh and got[c] != want[c]:
            print(f"differs: summary.csv {','.join(key)} column {c}: {got[c]} (reference {want[c]})"); bad = True
            break
labels = {k[1] for k in rr}

def label_of(cells, metric_table):
    cell = cells[2 if metric_table else 1].strip() if len(cells) > 2 else ""
    return re.sub(r" \(\d+ diverged\)$", "", cell)

def tables(path, keep_headers=None):
    lines = open(path).read().split("\n")
    res, i = [], 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("| "):  # a table: header, separator, rows
            block = []
            while i < len(lines) and lines[i].startswith("|"):
                block.append(lines[i]); i += 1
            header = block[0]
            if keep_headers is not None and header not in keep_headers:
                if i < len(lines) and lines[i] == "":
                    i += 1  # and the blank line after it
                continue
            metric_table = header.startswith("| metric |")
            kept = block[:2]
            for row in block[2:]:
                cells = row.split("|")
                if keep_headers is not None and label_of(cells, metric_table) not in labels:
                    continue
                kept.append(row)
            res += kept
            continue
        m = re.match(r"^- `([^`]*)`", ln)
        c = re.match(r"^`([^`]*)`: R scaled", ln)
        if keep_headers is not None and m and m.group(1) not in labels:
            i += 1; continue
        if keep_headers is not None and c and c.group(1) not in labels:
            i += 2 if i + 1 < len(lines) and lines[i + 1] == "" else 1  # the sentence and its blank line
            continue
        res.append(ln); i += 1
    return res

def mask(lines):
    res = []
    for ln in lines:
        if ln.startswith("| ") and ln.count("|") == 9 and "IAE" not in ln:
            ln = "|".join(ln.split("|")[:6]) + "|"  # drop the step-time columns
        if ignore_desc and re.match(r"^- `", ln):
            ln = re.sub(r"`: .*", "`", ln)
        res.append(ln)
    return res

ref_lines = tables(f"{ref}/tables.md")
headers = {ln for ln in ref_lines if ln.startswith("| ")}
out_lines = tables(f"{out}/tables.md", headers)
if mask(ref_lines) != mask(out_lines):
    a, b = mask(ref_lines), mask(out_lines)
    k = next((j for j in range(min(len(a), len(b))) if a[j] != b[j]), min(len(a), len(b)))
    print(f"differs: tables.md at line {k + 1} of the reference's lines:")
    print("  reference:", a[k] if k < len(a) else "(end)")
    print("  output:   ", b[k] if k < len(b) else "(end)")
    bad = True
sys.exit(1 if bad else 0)
EOF
[[ $fail == 0 ]] && echo "identical to $ref on the reference's rows and columns (wall-clock columns aside): $(ls "$ref"/runs/*.csv | wc -l) runs, summary.csv, tables.md"
exit $fail
