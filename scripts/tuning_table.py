#!/usr/bin/env python3
"""The results table of docs/tuning.md: every controller family with the settings `r2r tune`
derives, on the paper line, the stiff PET line of issue 20 and generated lines (r2r scenario) of
3-24 spans with E A scaled to 10 kN .. 1 MN.

    scripts/tuning_table.py [--spans 3,6,12,24] [--ea 1e4,1e5,1e6] [--seed 1] [--duration 2]
                            [--samples 30000] [--families pi,lmpc,lmpc-l1,mppi] [--noise off|on]
                            [--lines paper,pet,generated]

Uses build/release/r2r (or $R2R_BIN). For a generated line the script replaces the generator's
E, A by E A = ea x (E_i A_i / mean E A) (the generator's +-20 % spread kept) and removes its
controller sections (the paper's [cost] and [mppi] with lambda = 1), so that `r2r tune` derives
every setting, as for a new line. Prints one Markdown row per line and family: mean convergence
time over the spans [s] (the band +-0.5 N of docs/metrics.md; * = some span never settled), the
spans' mean maximum deviation [%] (docs/metrics.md: the overshoot rule on a stepped span), the
spans' mean IAE [N s] and the summary's non-ok steps.
With --noise off (the default) the run is the noiseless plant: stability and settling of the derived
settings, not the noise floor (a stiff line's noise alone can keep a tension outside +-0.5 N). Everything is determined by the files and the seed.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
R2R = os.environ.get("R2R_BIN", os.path.join(ROOT, "build/release/r2r"))


class RunError(Exception):
    pass


def sh(*args, fail=True):
    r = subprocess.run([R2R, *args], capture_output=True, text=True)
    if r.returncode != 0 and not fail:
        err = [l for l in r.stderr.splitlines() if "error" in l]
        raise RunError(err[-1].replace("r2r: error: ", "") if err else f"exit {r.returncode}")
    if r.returncode != 0:
        sys.exit(f"r2r {' '.join(args)}: exit {r.returncode}\n{r.stderr}")
    return r.stdout


def generated(tmp, spans, ea, seed, duration):
    path = os.path.join(tmp, f"gen-{spans}-{ea:g}.toml")
    sh("scenario", "-n", str(spans), "--seed", str(seed), "--duration", str(duration), "-o", path)
    text = open(path).read()
    doc = tomllib.loads(text)
    line = doc["line"]
    n = line["n"]
    e = line["E"] if isinstance(line["E"], list) else [line["E"]] * n
    a = line["A"] if isinstance(line["A"], list) else [line["A"]] * n
    prod = [x * y for x, y in zip(e, a)]
    mean = sum(prod) / n
    scaled = ", ".join(repr(p * ea / mean) for p in prod)
    text = re.sub(r"^E = .*\n", f"EA = [{scaled}]\n", text, count=1, flags=re.M)
    text = re.sub(r"^A = .*\n", "", text, count=1, flags=re.M)
    text = text.split("# ---- Controllers")[0]
    # A stiff line needs an accurate plant: RK4 with 10 sub-steps (the PET line's), not one Euler step.
    text = re.sub(r'^integrator = "euler"', 'integrator = "rk4"', text, count=1, flags=re.M)
    text = re.sub(r"^substeps = 1$", "substeps = 10", text, count=1, flags=re.M)
    text = re.sub(r'^name = ".*"', f'name = "generated-n{spans}-ea{ea:g}"', text, count=1, flags=re.M)
    open(path, "w").write(text)
    return path


def evaluate(tuned, family, samples, noise):
    args = ["run", "-s", tuned, "-c", family, "--noise", noise]
    if family == "mppi":
        args += ["--samples", str(samples), "--threads", "2"]
    text = sh(*args, fail=False)
    if "DIVERGED" in text:
        return None
    avg = next(l for l in text.splitlines() if l.strip().startswith("avg")).split()
    conv, maxdev, iae = float(avg[1]), float(avg[2]), float(avg[3])
    unsettled = "never settled" in text
    nonok = int(re.search(r"(\d+) non-ok steps", text).group(1))
    return conv, unsettled, maxdev, iae, nonok


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--spans", default="3,6,12,24")
    ap.add_argument("--ea", default="1e4,1e5,1e6")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--samples", type=int, default=30000)
    ap.add_argument("--families", default="pi,lmpc,lmpc-l1,mppi")
    ap.add_argument("--noise", default="off", choices=["on", "off"])
    ap.add_argument("--lines", default="paper,pet,generated")
    o = ap.parse_args()
    families = o.families.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        lines = []
        which = o.lines.split(",")
        if "paper" in which:
            lines.append(("paper line (tension step)", os.path.join(ROOT, "scenarios/paper-tension-step.toml")))
        if "pet" in which:
            lines.append(("PET line (issue 20)", os.path.join(ROOT, "examples/tuning/pet-line.toml")))
        for n in (map(int, o.spans.split(",")) if "generated" in which else []):
            for ea in map(float, o.ea.split(",")):
                lines.append((f"generated N = {n}, E A = {ea:g} N", generated(tmp, n, ea, o.seed, o.duration)))
        print("| line | family | convergence [s] | max deviation [%] | IAE [N s] | non-ok steps |")
        print("|---|---|---|---|---|---|")
        for label, path in lines:
            tuned = os.path.join(tmp, "tuned.toml")
            sh("tune", "-s", path, "-o", tuned)
            for fam in families:
                try:
                    r = evaluate(tuned, fam, o.samples, o.noise)
                except RunError as e:
                    print(f"| {label} | {fam} | error: {e} | | | |")
                    continue
                if r is None:
                    print(f"| {label} | {fam} | DIVERGED | | | |")
                    continue
                conv, unsettled, maxdev, iae, nonok = r
                print(f"| {label} | {fam} | {conv:.2f}{'*' if unsettled else ''} | {maxdev:.2f} | {iae:.3f} | {nonok} |")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
