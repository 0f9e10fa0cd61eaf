#!/bin/bash
# Particle-steps/s at 2.7k, 27k and 270k disks (a well-scaling code stays within 15 % of the 2.7k figure)
# and memory per particle. The peers' 2676-disk packing is tiled 1x1, 5x2 and 10x10
# (benches/tile_packing.py; every other copy mirrored, so each wall contact of the packing becomes
# a contact with its mirror image and the tiling stays at rest like the 2.7k sample; TILING=shift
# places plain copies, whose seams relax: a contact-churn stress test, not a scale test), in cell
# order (ORDER=file: copies one after another, random inside). Each size runs twice (A and B
# steps); the rate is the marginal one, N (B - A) / (cpu_B - cpu_A), so start-up (reading, first
# Verlet list, spawning contacts) is left out. cpu_seconds (summary.json) is the stepping loop's
# CPU time; peak RSS from /usr/bin/time.
#
# The host's speed swings by ±15 % within minutes (systems_docs/performance.md), so the sizes run
# in rounds (2.7k, 27k, 270k, then again), each round's ratios are taken against its own 2.7k
# rate, and the medians over REPS rounds are printed. Each run steps for a few seconds.
#
# usage: benches/scaling.sh   env: LAW (hertz|rolling), THREADS (1), TILING (mirror|shift),
#                             ORDER (sorted|file), REPS (3), OUT (temp dir),
#                             BIN (a grainbox binary to measure instead of this checkout's build)
set -euo pipefail
# A relative BIN or OUT is taken from where the script was started.
[ -n "${BIN:-}" ] && BIN=$(realpath "$BIN")
[ -n "${OUT:-}" ] && OUT=$(realpath -m "$OUT")
ROOT=$(cd "$(dirname "$0")/.." && pwd); cd "$ROOT"
PEERS=${PEERS:-$ROOT/../shared/peers}; LAW=${LAW:-hertz}; THREADS=${THREADS:-1}; TILING=${TILING:-mirror}
ORDER=${ORDER:-sorted}; REPS=${REPS:-3}
OUT=${OUT:-$(mktemp -d /tmp/scaling.XXXXXX)}; mkdir -p "$OUT"
GB=$OUT/grainbox
if [ -n "${BIN:-}" ]; then cp "$BIN" "$GB"; else cargo build --release --quiet; cp target/release/grainbox "$GB"; fi
SIZES=("1 1 2000 20000" "5 2 200 2000" "10 10 20 220")
for size in "${SIZES[@]}"; do
  set -- $size
  python3 benches/tile_packing.py "$PEERS/packing_2676.csv" "$PEERS/packing_2676_meta.json" \
    "$1" "$2" "$OUT" "$LAW" --order "$ORDER" --tiling "$TILING" | cut -d' ' -f1 > "$OUT/scene_$1x$2"
done
for rep in $(seq "$REPS"); do
  for size in "${SIZES[@]}"; do
    set -- $size
    for n in $3 $4; do
      /usr/bin/time -o "$OUT/time_$1x$2_${rep}_$n" -f "%M" "$GB" run "$(cat "$OUT/scene_$1x$2")" --quiet \
        --out "$OUT/run_$1x$2_${rep}_$n" --set protocol.steps=$n --set schedule.threads=$THREADS >/dev/null 2>&1
    done
  done
done
python3 - "$OUT" "$REPS" "${SIZES[@]}" <<'PY'
import json, statistics, sys
out, reps, sizes = sys.argv[1], int(sys.argv[2]), [s.split() for s in sys.argv[3:]]
def rate(t, rep, a, b):
    sa = json.load(open(f"{out}/run_{t}_{rep}_{a}/summary.json"))
    sb = json.load(open(f"{out}/run_{t}_{rep}_{b}/summary.json"))
    return sa["particles"], sa["particles"] * (sb["steps"] - sa["steps"]) / (sb["cpu_seconds"] - sa["cpu_seconds"])
base = sizes[0][0] + "x" + sizes[0][1]
print(f"{'tiles':<8} {'N':>9} {'p-steps/s':>12} {'vs 2.7k':>8}  {'per round':<24} {'B/particle':>10}")
for tx, ty, a, b in sizes:
    t = f"{tx}x{ty}"
    rows = [rate(t, r, a, b) for r in range(1, reps + 1)]
    rel = [x[1] / rate(base, r, sizes[0][2], sizes[0][3])[1] for r, x in zip(range(1, reps + 1), rows)]
    rss = int(open(f"{out}/time_{t}_{reps}_{b}").read().split()[-1]) * 1024
    n = rows[0][0]
    print(f"{t:<8} {n:>9} {statistics.median(x[1] for x in rows):>12.3e} {statistics.median(rel):>8.2f}  "
          f"{' '.join(f'{x:.2f}' for x in rel):<24} {rss / n:>10.0f}")
PY
echo "(results in $OUT)"
