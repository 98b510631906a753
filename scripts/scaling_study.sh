#!/usr/bin/env bash
# The scaling study of docs/scaling.md: generated lines N in NS x both events x SEEDS seeds, each run
# with MPPI (quadratic and quadratic+L1), the dense and the sparse LMPC, the sparse LMPC-L1 and PI,
# via `r2r scenario` and `r2r run`. Writes OUT/runs/*.csv and OUT/study.csv (one row per run:
# controller, N, event, seed and the run summary's averages and step times).
# Usage: scripts/scaling_study.sh OUT [r2r-binary]
# Environment: NS ("6 12 24 48 100 200"), SEEDS (5), THREADS (2), CAP_MS (per-step cap: a
# controller is skipped at an N where its measured step would exceed it; default 200), and
# MPPI_K_<N> (K per N, from `r2r bench --budget-ms 10 -n N -t THREADS`; default 30000 scaled by 6/N).
set -euo pipefail
OUT=${1:?usage: scaling_study.sh OUT [r2r]}
R2R=${2:-build/release/r2r}
NS=${NS:-"6 12 24 48 100 200"}
SEEDS=${SEEDS:-5}
THREADS=${THREADS:-2}
CAP_MS=${CAP_MS:-200}
mkdir -p "$OUT/runs" "$OUT/scenarios"
echo "controller,n,event,seed,k,conv_s,maxdev_pct,iae,max_du_nm,step_median_ms,step_p99_ms,misses,status" > "$OUT/study.csv"
run() {  # name n event seed file extra-args...
  local name=$1 n=$2 ev=$3 seed=$4 f=$5; shift 5
  local log="$OUT/runs/$name-n$n-$ev-s$seed.log"
  if ! "$R2R" run -s "$f" --seed "$seed" -o "$OUT/runs/$name-n$n-$ev-s$seed.csv" "$@" > "$log" 2>&1; then
    echo "$name,$n,$ev,$seed,,,,,,,,,failed" >> "$OUT/study.csv"; return
  fi
  # Summary: the "avg" row (convergence [s], max deviation [%], IAE [N s], max |u - u_eq| [N m]) and
  # the step-time line (median, p99, deadline misses).
  local avg st
  avg=$(awk '$1=="avg"{print $2","$3","$4","$5}' "$log")
  st=$(sed -n 's/.*median \([0-9.]*\) ms, p99 \([0-9.]*\) ms, \([0-9]*\) deadline.*/\1,\2,\3/p' "$log")
  echo "$name,$n,$ev,$seed,${K:-},$avg,$st,ok" >> "$OUT/study.csv"
}
for n in $NS; do
  kvar="MPPI_K_$n"; K=${!kvar:-$(( 30000 * 6 / n > 1000 ? 30000 * 6 / n : 1000 ))}
  for ev in tension-step speed-ramp; do
    for seed in $(seq 1 "$SEEDS"); do
      f="$OUT/scenarios/n$n-$ev-s$seed.toml"
      "$R2R" scenario --spans "$n" --event "$ev" --seed "$seed" --out "$f" > /dev/null
      for spec in "lmpc-dense:lmpc:dense" "lmpc-sparse:lmpc:sparse" "lmpc-l1-sparse:lmpc-l1:sparse"; do
        IFS=: read -r name ctrl solver <<< "$spec"
        g="$OUT/scenarios/n$n-$ev-s$seed-$solver.toml"
        { cat "$f"; printf '\n[lmpc]\nsolver = "%s"\n' "$solver"; } > "$g"
        skip="SKIP_${name//-/_}_$n"
        if [ -n "${!skip:-}" ]; then echo "$name,$n,$ev,$seed,,,,,,,,,skipped(cap $CAP_MS ms)" >> "$OUT/study.csv"; continue; fi
        K= run "$name" "$n" "$ev" "$seed" "$g" -c "$ctrl"
      done
      K= run pi "$n" "$ev" "$seed" "$f" -c pi
      K=$K run mppi "$n" "$ev" "$seed" "$f" -c mppi --samples "$K" --threads "$THREADS"
      K=$K run mppi-l1 "$n" "$ev" "$seed" "$f" -c mppi --cost quadratic+l1 --samples "$K" --threads "$THREADS" --iterations 3 --target-ess 300
    done
  done
done
echo "wrote $OUT/study.csv"
