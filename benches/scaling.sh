#!/bin/bash
# Particle-steps/s at 2.7k, 27k and 270k disks (issue 7 goal 3: within 15 % of the 2.7k figure)
# and memory per particle. The peers' 2676-disk packing is tiled 1x1, 5x2 and 10x10
# (benches/tile_packing.py; every other copy mirrored, so each wall contact of the packing becomes
# a contact with its mirror image and the tiling stays at rest like the 2.7k sample; TILING=shift
# places plain copies, whose seams relax: a contact-churn stress test, not a scale test), in file
# order (copies one after another, random inside) and in cell order. Each size runs twice (A and B steps); the rate is the marginal one,
# N (B - A) / (cpu_B - cpu_A), so start-up (reading, first Verlet list, spawning contacts) is
# left out. cpu_seconds (summary.json) is the stepping loop's CPU time, which stays meaningful
# on a shared machine; peak RSS from /usr/bin/time.
#
# usage: benches/scaling.sh            env: LAW (hertz|rolling), THREADS (1), TILING (mirror|shift), OUT (temp dir)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd); cd "$ROOT"
PEERS=${PEERS:-$ROOT/../shared/peers}; LAW=${LAW:-hertz}; THREADS=${THREADS:-1}; TILING=${TILING:-mirror}
OUT=${OUT:-$(mktemp -d /tmp/scaling.XXXXXX)}; mkdir -p "$OUT"
cargo build --release --quiet
GB=$OUT/grainbox; cp target/release/grainbox "$GB"
printf "%-8s %-7s %9s %12s %10s %12s\n" tiles order N "p-steps/s" "vs 2.7k" "B/particle"
base=""
for tiles in "1 1" "5 2" "10 10"; do
  set -- $tiles
  case $1 in 1) A=1000; B=5000;; 5) A=200; B=1200;; *) A=20; B=120;; esac
  for order in sorted file; do
    scene=$(python3 benches/tile_packing.py "$PEERS/packing_2676.csv" "$PEERS/packing_2676_meta.json" \
      "$1" "$2" "$OUT" "$LAW" --order "$order" --tiling "$TILING" | cut -d' ' -f1)
    for n in $A $B; do
      /usr/bin/time -o "$OUT/time_$1x$2_${order}_$n" -f "%M" "$GB" run "$scene" --quiet \
        --out "$OUT/run_$1x$2_${order}_$n" --set protocol.steps=$n --set schedule.threads=$THREADS >/dev/null 2>&1
    done
    python3 - "$OUT" "$1x$2" "$order" "$A" "$B" "${base:-}" <<'PY' > "$OUT/line"
import json, sys
out, t, order, a, b, base = sys.argv[1:7]
sa = json.load(open(f"{out}/run_{t}_{order}_{a}/summary.json"))
sb = json.load(open(f"{out}/run_{t}_{order}_{b}/summary.json"))
n = sa["particles"]
rate = n * (sb["steps"] - sa["steps"]) / (sb["cpu_seconds"] - sa["cpu_seconds"])
rss = int(open(f"{out}/time_{t}_{order}_{b}").read().split()[-1]) * 1024
rel = f"{rate / float(base):.2f}" if base else "1.00"
print(f"{t:<8} {order:<7} {n:>9} {rate:>12.3e} {rel:>10} {rss / n:>12.0f} {rate}")
PY
    line=$(cat "$OUT/line"); echo "${line% *}"
    if [ -z "$base" ] && [ "$order" = sorted ]; then base=${line##* }; fi
  done
done
echo "(results in $OUT)"
