#!/bin/bash
# A/B timing of two grainbox binaries on one scene under this host's noise: the host's speed
# swings by ±15 % (more for memory-bound samples) within minutes, so a change of 5–10 % cannot be
# told from one run of each. This script pairs the runs and reports the ratio of each pair and
# their median:
#   MODE=side       A and B at the same time, one on each core (each with 1 thread), so both
#                   see the same host conditions (and compete for memory bandwidth alike); the
#                   runs are not in step, so the faster build's slower partner finishes alone,
#                   which pulls the ratios towards 1 (conservative);
#   MODE=alternate  A then B (then B then A in the next round) on one core.
# The rate is the marginal one, N (S2 - S1) / (cpu2 - cpu1) from two runs of S1 and S2 steps
# (summary.json `cpu_seconds`, the stepping loop), so start-up is left out.
#
# usage: benches/ab_pair.sh BIN_A BIN_B SCENE S1 S2   env: MODE (side), ROUNDS (5)
# example (270k disks, the tiling of benches/scaling.sh):
#   python3 benches/tile_packing.py ../shared/peers/packing_2676.csv \
#     ../shared/peers/packing_2676_meta.json 10 10 /tmp/t hertz --order sorted --tiling mirror
#   bash benches/ab_pair.sh old/grainbox target/release/grainbox \
#     /tmp/t/tiled_10x10_sorted_hertz.ron 20 220
set -euo pipefail
[ $# -eq 5 ] || { sed -n 2,19p "$0"; exit 2; }
A=$1; B=$2; SCENE=$3; S1=$4; S2=$5; MODE=${MODE:-side}; ROUNDS=${ROUNDS:-5}
OUT=$(mktemp -d /tmp/ab_pair.XXXXXX)
rate() { # BIN TAG -> marginal particle-steps per CPU second
  local d="$OUT/$2"
  for n in "$S1" "$S2"; do
    "$1" run "$SCENE" --quiet --out "$d/$n" --set protocol.steps="$n" --set schedule.threads=1 \
      >/dev/null 2>"$d.err" || { echo "run failed: $1 (see $d.err)" >&2; exit 1; }
  done
  python3 - "$d/$S1/summary.json" "$d/$S2/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
print(a["particles"] * (b["steps"] - a["steps"]) / (b["cpu_seconds"] - a["cpu_seconds"]))
PY
}
ratios=()
printf "%-6s %12s %12s %8s\n" round A B "B/A"
for r in $(seq "$ROUNDS"); do
  if [ "$MODE" = side ]; then
    rate "$A" "a$r" > "$OUT/a$r.rate" & pid=$!
    rb=$(rate "$B" "b$r"); wait "$pid"; ra=$(cat "$OUT/a$r.rate")
  elif [ $((r % 2)) = 1 ]; then
    ra=$(rate "$A" "a$r"); rb=$(rate "$B" "b$r")
  else
    rb=$(rate "$B" "b$r"); ra=$(rate "$A" "a$r")
  fi
  q=$(python3 -c "print(f'{$rb / $ra:.3f}')")
  ratios+=("$q")
  printf "%-6s %12.4e %12.4e %8s\n" "$r" "$ra" "$rb" "$q"
  rm -rf "$OUT/a$r" "$OUT/b$r"
done
python3 -c "
import statistics; r = [float(x) for x in '${ratios[*]}'.split()]
print(f'median B/A {statistics.median(r):.3f}; B faster in {sum(x > 1 for x in r)} of {len(r)} rounds')"
rm -rf "$OUT"
