#!/usr/bin/env python3
"""Per-target compile time from a build directory's .ninja_log: the sum of the latest entry's
duration of every object file (seconds), the number of translation units, and the total.

Usage: scripts/ninja_log_sums.py build/release [build/asan ...]
The sums are CPU-bound work as seen by ninja (each entry's wall time), so on a shared machine they
are inflated by contention; compare builds measured on the same machine state."""
import collections
import pathlib
import re
import sys


def target_of(output: str) -> str:
    m = re.search(r"(?:^|/)CMakeFiles/([^/]+)\.dir/", output)
    return m.group(1) if m else "(link/other)"


for d in sys.argv[1:]:
    latest = {}
    for line in (pathlib.Path(d) / ".ninja_log").read_text().splitlines():
        if line.startswith("#"):
            continue
        start, end, _mtime, output, _hash = line.split("\t")
        latest[output] = (int(end) - int(start)) / 1000.0  # later entries replace earlier ones
    sums = collections.defaultdict(lambda: [0.0, 0])
    for output, secs in latest.items():
        if not re.search(r"\.(o|obj)$", output):
            continue
        t = sums[target_of(output)]
        t[0] += secs
        t[1] += 1
    total = sum(v[0] for v in sums.values())
    tus = sum(v[1] for v in sums.values())
    print(f"== {d}: {total:.0f} s in {tus} TUs (compile only; links and custom commands excluded)")
    for name, (secs, n) in sorted(sums.items(), key=lambda kv: -kv[1][0]):
        print(f"  {name:28s} {secs:8.1f} s  {n:4d} TUs")
