#!/bin/bash
# The 1 → 2 thread speed-up on the peers' benchmark packing
# (scenes/bench_packing_2676_{hertz,rolling}.ron): runs on 1 thread (pinned to one core with
# taskset) and on 2 threads, alternated (1, 2, then 2, 1 in the next round, …), REPS rounds per
# model. Each run's rate is particles·steps / `wall_seconds` of summary.json (the stepping loop,
# no start-up); the speed-up of a round is its 2-thread rate over its 1-thread rate, and the
# table gives the medians over the rounds. The load average is printed before and after: on a
# shared host the 2-thread runs suffer most from other jobs (both threads must be on a core at
# once), so a loaded hour understates the speed-up.
#
# Also checks that 1 and 2 threads give the same bits: history.csv of every run of a model
# must have the same SHA-256.
#
# usage: bash benches/thread_scaling.sh   env: REPS (3), MODELS ("hertz rolling"), STEPS (20000),
#        CORE (1, the core of the 1-thread runs), GRAINBOX (binary; default target/release/grainbox)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REPS=${REPS:-3}; MODELS=${MODELS:-"hertz rolling"}; STEPS=${STEPS:-20000}; CORE=${CORE:-1}
GB=${GRAINBOX:-$ROOT/target/release/grainbox}
OUT=$(mktemp -d /tmp/thread_scaling.XXXXXX)
echo "binary $GB, $REPS rounds, $STEPS steps; load: $(uptime | sed 's/.*load average/load average/')"
run() { # model threads rep
  local dir=$OUT/$1_t$2_r$3 launcher=()
  [ "$2" = 1 ] && launcher=(taskset -c "$CORE")
  (cd "$ROOT" && "${launcher[@]}" "$GB" run "scenes/bench_packing_2676_$1.ron" --quiet \
    --set "schedule.threads=$2" --max-steps "$STEPS" --out "$dir" > "$dir.log" 2>&1)
  python3 -c "import json,sys; s=json.load(open('$dir/summary.json')); print('$1,$2,$3', s['particles']*s['steps']/s['wall_seconds'], s['wall_seconds'], s['cpu_seconds'], sep=',')" >> "$OUT/rates.csv"
}
for rep in $(seq 1 "$REPS"); do
  for model in $MODELS; do
    if [ $((rep % 2)) = 1 ]; then run "$model" 1 "$rep"; run "$model" 2 "$rep"
    else run "$model" 2 "$rep"; run "$model" 1 "$rep"; fi
  done
done
echo "load after: $(uptime | sed 's/.*load average/load average/')"
python3 - "$OUT/rates.csv" <<'PY'
import csv, statistics, sys
rows = list(csv.reader(open(sys.argv[1])))
print("| model | 1 thread p-steps/s | 2 threads p-steps/s | speed-up (median of rounds) | per round |")
print("|---|---|---|---|---|")
for model in sorted({r[0] for r in rows}):
    rate = {(int(r[1]), int(r[2])): float(r[3]) for r in rows if r[0] == model}
    reps = sorted({k[1] for k in rate})
    ratios = [rate[(2, k)] / rate[(1, k)] for k in reps]
    one = statistics.median(rate[(1, k)] for k in reps)
    two = statistics.median(rate[(2, k)] for k in reps)
    print(f"| {model} | {one:.3g} | {two:.3g} | {statistics.median(ratios):.2f} | "
          + ", ".join(f"{x:.2f}" for x in ratios) + " |")
PY
for model in $MODELS; do
  n=$(sha256sum "$OUT/${model}"_t*/history.csv | awk '{print $1}' | sort -u | wc -l)
  [ "$n" = 1 ] && echo "$model: history.csv identical on 1 and 2 threads" || { echo "$model: history.csv DIFFERS"; exit 1; }
done
echo "runs in $OUT"
