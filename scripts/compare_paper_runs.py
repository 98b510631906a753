#!/usr/bin/python3
"""Compares the run CSVs of two `r2r paper` outputs column by column, ignoring compute_time_s (wall time).

Usage: scripts/compare_paper_runs.py NEW_DIR REFERENCE_DIR. Reports run files whose trajectories differ
(any column but compute_time_s and status) and, separately, those where only the status column differs;
exits 1 if any trajectory differs. A sha256 of the whole files cannot match across runs (compute time)."""
import csv, sys, os, glob
a, b = sys.argv[1], sys.argv[2]
bad = 0; n = 0; status_only = []
for f in sorted(glob.glob(os.path.join(b, 'runs', '*.csv'))):
    g = os.path.join(a, 'runs', os.path.basename(f))
    if not os.path.exists(g):
        print('missing', g); bad += 1; continue
    ra = list(csv.reader(open(g))); rb = list(csv.reader(open(f)))
    h = rb[0]; drop = {h.index('compute_time_s')} if 'compute_time_s' in h else set()
    st = h.index('status') if 'status' in h else None
    strip = lambda r, d: [x for i, x in enumerate(r) if i not in d]
    n += 1
    if len(ra) != len(rb) or ra[0] != rb[0]:
        print('shape/header differs', f); bad += 1; continue
    traj = any(strip(x, drop | ({st} if st is not None else set())) != strip(y, drop | ({st} if st is not None else set())) for x, y in zip(ra, rb))
    stat = st is not None and any(x[st] != y[st] for x, y in zip(ra, rb))
    if traj: print('TRAJECTORY differs', f); bad += 1
    elif stat: status_only.append(os.path.basename(f))
print(n, 'run files compared;', bad, 'with differing trajectories;', len(status_only), 'with only the status column differing')
from collections import Counter
for f in status_only[:3]: print('  status-only:', f)
print('  status-only variants:', Counter(x.split('__')[0] + '__' + x.split('__')[1] for x in status_only))
for extra in ['summary.csv']:
    print(extra, 'identical' if open(os.path.join(a, extra)).read() == open(os.path.join(b, extra)).read() else 'DIFFERS')
sys.exit(1 if bad else 0)
