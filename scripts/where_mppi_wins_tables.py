#!/usr/bin/env python3
"""The compact per-scenario tables of docs/where-mppi-wins.md ("The fair rerun") from the tables.md
files of `r2r study` runs (suites/where-mppi-wins-*.toml): per controller row, the IAE per span,
the time outside the band, the largest |T - T_ref|, the torque activity (total variation, largest
change per period, roller-steps at the limit) and the step time (median, deadline misses), each as
the study prints it (mean ± std over seeds). The best IAE of a scenario is in bold.

Usage: /usr/bin/python3 scripts/where_mppi_wins_tables.py TABLES.md [TABLES.md ...] > out.md
"""
import re
import sys


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def parse(path):
    out = {}  # scenario -> {controller: {column: text}}, in file order
    scen = None
    header = None
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except OSError as e:
        sys.exit(f"where_mppi_wins_tables.py: {path}: {e}")
    for line in lines:
        if line.startswith("## "):
            scen = line[3:].strip()
            out.setdefault(scen, {})
            header = None
        elif line.startswith("| controller |") and scen:
            header = cells(line)
        elif line.startswith("|---"):
            continue
        elif line.startswith("| ") and header and scen:
            c = cells(line)
            if len(c) != len(header):
                continue
            row = out[scen].setdefault(c[0], {})
            for h, v in zip(header[1:], c[1:]):
                row[h] = v
        else:
            header = None if not line.startswith("|") else header
    return out


COLS = [
    ("IAE per span [N·s]", "IAE (N s)"),
    ("outside band [s]", "time outside band (s)"),
    ("max abs dev [N]", "max abs dev (N)"),
    ("torque TV [N·m]", "torque TV per roller (N m)"),
    ("du max [N·m]", "largest change per period (N m)"),
    ("at limit", "roller-steps at the torque limit"),
    ("median [ms]", "step time median (ms)"),
    ("misses", "deadline misses"),
]


def mean_of(text):
    m = re.match(r"\s*([-+0-9.eE]+|nan)", text)
    return float(m.group(1)) if m else float("nan")


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    merged = {}
    for p in sys.argv[1:]:
        for s, rows in parse(p).items():
            merged.setdefault(s, {}).update(rows)
    for s, rows in merged.items():
        print(f"#### {s}\n")
        print("| controller | " + " | ".join(c[0] for c in COLS) + " |")
        print("|---" * (len(COLS) + 1) + "|")
        best = min((mean_of(r.get("IAE (N s)", "nan")) for r in rows.values()), default=float("nan"))
        for name, r in rows.items():
            vals = []
            for _, key in COLS:
                v = r.get(key, "—")
                if key == "IAE (N s)" and mean_of(v) == best:
                    v = f"**{v}**"
                vals.append(v)
            print(f"| {name} | " + " | ".join(vals) + " |")
        print()


if __name__ == "__main__":
    main()
