#!/bin/bash
# Two or more builds of the shapes bench against each other on the full hexagon (or disk) sample
#: single rounds of each binary interleaved on one core, so that the host's
# drift (±15 % within minutes here, systems_docs/performance.md) hits every build alike; prints
# each build's CPU time per step, min and median over the rounds. Resolves ≈ 3–5 % on a quiet
# host; for smaller differences count instructions (callgrind, see systems_docs/shapes.md).
#
# usage: benches/ab_shapes.sh BIN_A BIN_B [BIN_C ...]
#   a BIN is a shapes bench executable: `cargo bench --bench shapes --no-run` prints its path
#   (copy it away before building the next version).
# env:   ROUNDS (12)  STEPS (600 steps per round)  ONLY (hexagons | disks)  CORE (0)
#        The first use of the full samples runs both biaxial tests into shear (≈ 70 s) and keeps
#        checkpoints in target/bench-data/ of the checkout the binary was built from.
set -euo pipefail
[ $# -ge 2 ] || { sed -n 2,14p "$0"; exit 2; }
ROUNDS=${ROUNDS:-12}; STEPS=${STEPS:-600}; ONLY=${ONLY:-hexagons}; CORE=${CORE:-0}
for b in "$@"; do [ -x "$b" ] || { echo "not an executable: $b"; exit 2; }; done
declare -A times
for _ in $(seq "$ROUNDS"); do
  for b in "$@"; do
    line=$(SHAPES_SAMPLE=full SHAPES_STEPS=$STEPS SHAPES_ROUNDS=1 SHAPES_ONLY=$ONLY \
      taskset -c "$CORE" "$b" --bench 2>&1 | grep "median" | head -1)
    v=$(sed 's/.*median \([0-9]*\) µs.*/\1/' <<<"$line")
    [[ $v =~ ^[0-9]+$ ]] || { echo "no timing from $b: $line"; exit 1; }
    times[$b]="${times[$b]:-} $v"
  done
done
for b in "$@"; do
  python3 -c "
import statistics, sys
v = [int(x) for x in sys.argv[2].split()]
print(f'{sys.argv[1]}: min {min(v)} µs, median {statistics.median(v):.0f} µs per step ({len(v)} rounds: {sorted(v)})')
" "$b" "${times[$b]}"
done
