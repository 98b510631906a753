#!/usr/bin/env bash
# Mutation check (docs/testing.md, "Mutation check"): applies each mutant of scripts/mutants.txt to a
# scratch copy of this tree, rebuilds r2r_tests and r2r there (incremental Ninja build through
# ccache), runs the tests the entry names and reports the mutant KILLED (a test failed) or SURVIVED.
# Not part of scripts/test.sh: it rebuilds once per mutant.
#
#   scripts/mutation_check.sh                 every mutant, each with its own gtest filter
#   scripts/mutation_check.sh ID [ID...]      only these mutants
#   scripts/mutation_check.sh --full [ID...]  run all of r2r_tests (--gtest_fail_fast) per mutant
#   scripts/mutation_check.sh --list          list the mutants (id, file, filter, what)
#   scripts/mutation_check.sh --check-list    only check that every entry applies (no build)
#
# Options: --scratch DIR (default: <repo>/../mutscratch, or $R2R_MUT_SCRATCH), --mutants FILE
# (default scripts/mutants.txt), --timeout S (test time limit per mutant, default 900; a timeout
# counts as killed and is reported as such), --no-baseline (skip the run of every filter on the
# unmutated tree), --head (refresh the scratch copy from the last commit instead of the working
# tree: uncommitted edits of others stay out), --no-sync (use the scratch sources as they are),
# -j N (build jobs). Builds and tests run under `nice -n 10`.
#
# Exit status: 0 when every mutant was killed; 1 when one survived or an entry is broken (its find
# text does not occur exactly once, it does not build, its filter selects no test, or the baseline
# fails); 2 on bad usage.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export R2R_MUT_REPO="$repo"
exec python3 - "$@" <<'PY'
import os, re, shutil, subprocess, sys, time

repo = os.environ["R2R_MUT_REPO"]
args = sys.argv[1:]
opt = {"scratch": os.environ.get("R2R_MUT_SCRATCH", os.path.join(os.path.dirname(repo), "mutscratch")),
       "mutants": os.path.join(repo, "scripts", "mutants.txt"), "timeout": 900.0, "jobs": None}
mode, full, baseline, do_sync, from_head, ids = "run", False, True, True, False, []
i = 0
def need_value():
    global i
    if i + 1 >= len(args):
        print(f"mutation_check: {args[i]} needs a value", file=sys.stderr); sys.exit(2)
    i += 1
    return args[i]
while i < len(args):
    a = args[i]
    if a == "--list": mode = "list"
    elif a == "--check-list": mode = "check"
    elif a == "--full": full = True
    elif a == "--no-baseline": baseline = False
    elif a == "--no-sync": do_sync = False
    elif a == "--head": from_head = True
    elif a == "--scratch": opt["scratch"] = os.path.abspath(need_value())
    elif a == "--mutants": opt["mutants"] = os.path.abspath(need_value())
    elif a == "--timeout": opt["timeout"] = float(need_value())
    elif a == "-j": opt["jobs"] = need_value()
    elif a in ("-h", "--help"):
        with open(os.path.join(repo, "scripts", "mutation_check.sh")) as f:
            for line in f.readlines()[1:]:
                if not line.startswith("#"): break
                print(line[2:].rstrip())
        sys.exit(0)
    elif a.startswith("-"):
        print(f"mutation_check: unknown option {a} (see --help)", file=sys.stderr); sys.exit(2)
    else: ids.append(a)
    i += 1

# ---- the list -------------------------------------------------------------------------------
def unescape(s):
    out, k = [], 0
    while k < len(s):
        if s[k] == "\\" and k + 1 < len(s) and s[k + 1] in "n\\":
            out.append("\n" if s[k + 1] == "n" else "\\"); k += 2
        else:
            out.append(s[k]); k += 1
    return "".join(out)

def parse(path):
    muts, cur, errors = [], None, []
    with open(path, encoding="utf-8") as f:
        for no, raw in enumerate(f, 1):
            line = raw.rstrip("\n")
            if line.startswith("#") or not line.strip():
                continue
            m = re.fullmatch(r"\[([a-z0-9_]+)\]", line)
            if m:
                cur = {"id": m.group(1), "line": no}
                muts.append(cur)
                continue
            m = re.match(r"(file|tests|what|find|repl|check): ?(.*)$", line)
            if not m or cur is None:
                errors.append(f"{path}:{no}: not a record line: {line!r}")
                continue
            key, val = m.group(1), m.group(2)
            if key in cur:
                errors.append(f"{path}:{no}: [{cur['id']}] has a second '{key}:'")
            cur[key] = unescape(val) if key in ("find", "repl") else val
    seen = set()
    for mu in muts:
        for key in ("file", "tests", "what", "find", "repl"):
            if key not in mu: errors.append(f"{path}:{mu['line']}: [{mu['id']}] has no '{key}:'")
        if mu.get("find") == mu.get("repl"): errors.append(f"{path}:{mu['line']}: [{mu['id']}] find == repl")
        if mu["id"] in seen: errors.append(f"{path}:{mu['line']}: id {mu['id']} is repeated")
        seen.add(mu["id"])
    return muts, errors

muts, errors = parse(opt["mutants"])
if errors:
    print("\n".join(errors), file=sys.stderr); sys.exit(1)
if ids:
    known = {m["id"]: m for m in muts}
    bad = [x for x in ids if x not in known]
    if bad:
        print("mutation_check: no such mutant: " + ", ".join(bad) + " (see --list)", file=sys.stderr); sys.exit(2)
    muts = [known[x] for x in ids]

if mode == "list":
    for m in muts:
        print(f"{m['id']:40s} {m['file']:32s} {m['tests']}\n{'':40s} {m['what']}")
    print(f"{len(muts)} mutants in {os.path.relpath(opt['mutants'], repo)}")
    sys.exit(0)

def apply_error(m, text):
    c = text.count(m["find"])
    return None if c == 1 else f"find text occurs {c} times in {m['file']} (must be exactly once)"

def check_all(root):
    bad = 0
    for m in muts:
        p = os.path.join(root, m["file"])
        err = f"{m['file']} does not exist" if not os.path.isfile(p) else apply_error(m, open(p, encoding="utf-8").read())
        if err:
            print(f"LIST ERROR  {m['id']}: {err}"); bad += 1
    return bad

if mode == "check":
    bad = check_all(repo)
    print(f"{len(muts) - bad}/{len(muts)} entries apply to {repo}")
    sys.exit(1 if bad else 0)

# ---- the scratch copy -----------------------------------------------------------------------
scratch = opt["scratch"]
bdir = os.path.join(scratch, "build", "release")
nice = ["nice", "-n", "10"]

def tracked_files(src_root):
    if src_root != repo:  # an export of HEAD: every file in it
        return [os.path.relpath(os.path.join(d, f), src_root) for d, _, fs in os.walk(src_root) for f in fs]
    out = subprocess.run(["git", "-C", repo, "ls-files", "-co", "--exclude-standard", "-z"], check=True,
                         capture_output=True).stdout.decode()
    return [f for f in out.split("\0") if f and os.path.isfile(os.path.join(repo, f))]

def sync(src_root):
    """Makes the scratch copy's sources equal to the repository's working tree (build/ kept). Changed
    files get a fresh mtime (a copy with the old mtime could leave a mutant's object file in place)."""
    files = tracked_files(src_root)
    want = set(files)
    changed = 0
    for f in files:
        src, dst = os.path.join(src_root, f), os.path.join(scratch, f)
        with open(src, "rb") as fa:
            a = fa.read()
        try:
            with open(dst, "rb") as fb:
                same = fb.read() == a
        except OSError:
            same = False
        if not same:
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            with open(dst, "wb") as fb:
                fb.write(a)
            shutil.copymode(src, dst)
            changed += 1
    removed = 0
    for dirpath, dirnames, filenames in os.walk(scratch):
        rel = os.path.relpath(dirpath, scratch)
        if rel == ".":
            dirnames[:] = [d for d in dirnames if d not in ("build", ".git")]
        for fn in filenames:
            r = os.path.normpath(os.path.join(rel, fn))
            if r not in want:
                os.remove(os.path.join(dirpath, fn)); removed += 1
    return changed, removed

os.makedirs(scratch, exist_ok=True)
t_start = time.time()
if do_sync or not os.path.isdir(os.path.join(scratch, "src")):
    if from_head:
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            arch = subprocess.run(["git", "-C", repo, "archive", "HEAD"], check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", tmp], input=arch, check=True)
            changed, removed = sync(tmp)
        what = "HEAD"
    else:
        changed, removed = sync(repo)
        what = "the working tree"
    print(f"scratch {scratch}: {changed} files refreshed from {what} of {repo}, {removed} removed")
else:
    print(f"scratch {scratch}: used as it is (--no-sync)")
if check_all(scratch):
    print("the list does not apply: fix the entries above"); sys.exit(1)
if not os.path.isfile(os.path.join(bdir, "build.ninja")):
    subprocess.run(nice + ["cmake", "-S", scratch, "-B", bdir, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                           "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DR2R_BUILD_BENCH=OFF", "-DR2R_BUILD_PYTHON=OFF"],
                   check=True, stdout=subprocess.DEVNULL)

def build():
    cmd = nice + ["cmake", "--build", bdir, "--target", "r2r_tests", "r2r"]
    if opt["jobs"]: cmd += ["-j", opt["jobs"]]
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode == 0, r.stdout + r.stderr, time.time() - t0

tests_bin = os.path.join(bdir, "tests", "r2r_tests")

def filter_of(m):
    return "*" if full else m["tests"]

def count_tests(flt):
    r = subprocess.run([tests_bin, "--gtest_list_tests", "--gtest_filter=" + flt], capture_output=True, text=True)
    return sum(1 for l in r.stdout.splitlines() if l.startswith("  "))

def run_tests(flt, timeout):
    cmd = nice + [tests_bin, "--gtest_filter=" + flt, "--gtest_brief=1"]
    if full: cmd.append("--gtest_fail_fast")
    t0 = time.time()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=scratch)
    except subprocess.TimeoutExpired:
        return "timeout", "", time.time() - t0
    out = r.stdout + r.stderr
    failed = [l.split("]", 1)[1].strip().split(" ")[0] for l in out.splitlines() if l.startswith("[  FAILED  ]")]
    if r.returncode == 0:
        return "pass", "", time.time() - t0
    what = failed[0] if failed else (f"signal {-r.returncode}" if r.returncode < 0 else f"exit {r.returncode}")
    return "fail", what, time.time() - t0

ok, log, bt = build()
if not ok:
    print(log[-4000:]); print("the unmutated scratch tree does not build"); sys.exit(1)
print(f"unmutated build: {bt:.0f} s")
if baseline:
    filters = sorted({filter_of(m) for m in muts})
    union = ":".join(filters) if all("-" not in f for f in filters) else None
    for flt in ([union] if union else filters):
        st, what, tt = run_tests(flt, opt["timeout"])
        if st != "pass":
            print(f"BASELINE FAILS: filter {flt!r} fails on the unmutated tree ({what}); fix the tree or the filter")
            sys.exit(1)
    print(f"baseline: the {len(filters)} filters pass on the unmutated tree")

results = []
for k, m in enumerate(muts, 1):
    path = os.path.join(scratch, m["file"])
    with open(path, encoding="utf-8") as f:
        orig = f.read()
    t0 = time.time()
    status, detail = None, ""
    err = apply_error(m, orig)
    if err:
        status, detail = "LIST-ERROR", err
    else:
        with open(path, "w", encoding="utf-8") as f:
            f.write(orig.replace(m["find"], m["repl"], 1))
        try:
            ok, log, bt = build()
            if not ok:
                first = next((l for l in log.splitlines() if "error" in l), log.strip().splitlines()[-1] if log.strip() else "")
                status, detail = "LIST-ERROR", "the mutant does not build: " + first.strip()[:200]
            else:
                flt = filter_of(m)
                if count_tests(flt) == 0:
                    status, detail = "LIST-ERROR", f"the filter {flt!r} selects no test"
                else:
                    st, what, tt = run_tests(flt, opt["timeout"])
                    if st == "pass" and m.get("check"):
                        env = dict(os.environ, R2R_CLI=os.path.join(bdir, "r2r"), R2R_BUILD_DIR=bdir)
                        rc = subprocess.run(m["check"], shell=True, cwd=scratch, env=env,
                                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
                        if rc != 0: st, what = "fail", f"check: exit {rc}"
                    if st == "pass": status = "SURVIVED"
                    elif st == "timeout": status, detail = "KILLED", f"timeout after {opt['timeout']:.0f} s"
                    else: status, detail = "KILLED", what
                    detail = (detail + f" (build {bt:.0f} s, tests {tt:.1f} s)").strip()
        finally:
            with open(path, "w", encoding="utf-8") as f:
                f.write(orig)
    results.append((m, status, detail))
    print(f"[{k:2d}/{len(muts)}] {status:10s} {m['id']:36s} {detail}", flush=True)

killed = sum(1 for _, s, _ in results if s == "KILLED")
survived = [m["id"] for m, s, _ in results if s == "SURVIVED"]
broken = [m["id"] for m, s, _ in results if s == "LIST-ERROR"]
valid = killed + len(survived)
rate = 100.0 * killed / valid if valid else 0.0
print(f"\nmutation check: {killed} killed, {len(survived)} survived, {len(broken)} list errors of {len(results)} mutants; "
      f"kill rate {rate:.1f} % ({'full suite' if full else 'per-mutant filters'}), {time.time() - t_start:.0f} s")
if survived: print("survived: " + " ".join(survived))
if broken: print("list errors: " + " ".join(broken))
sys.exit(1 if survived or broken else 0)
PY
