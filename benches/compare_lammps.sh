#!/bin/bash
# grainbox vs LAMMPS on the peers' workload (../shared/peers/README.md): the dense 2676-disk
# packing, top wall down at 5 mm/s, friction 0.2, 20 000 steps, for
#   model A = Hertz-Mindlin            (scenes/bench_packing_2676_hertz.ron,   dt 5e-6)
#   model B = linear + rolling resist. (scenes/bench_packing_2676_rolling.ron, dt 1.25e-5)
# on 1 core (both pinned with taskset -c $CORE) and 2 cores (LAMMPS: 2 MPI ranks; grainbox:
# --set schedule.threads=2). The two codes are ALTERNATED run by run, so each ratio is taken
# under the same machine conditions; REPS repetitions, medians reported.
#
# Timed: LAMMPS "Loop time" (no read_data/setup); grainbox summary.json `wall_seconds`
# (Simulation::run, the stepping loop only). particle-steps/s = N * steps / time, N = 2676.
# Physics check: final top-wall stress. grainbox: last history.csv row, `top_sn` (wall force /
# (0.35 m * 0.05 m)); LAMMPS: syy of the BENCH_DONE line (pair virial / (W*H) / L), parsed as
# ../shared/peers/lammps/parse_log.py does. Also sxx (ours: mean of left_sn/right_sn) and Z.
# Like for like: the virial is a volume average, so it is compared with our mean of the top and
# bottom walls, (top_sn+bottom_sn)/2; the top wall alone leads the average while the packing is
# being compressed. Statically, wall stress = virial * H/(H - 2 r_wall) ~ virial + 2 %.
#
# usage: benches/compare_lammps.sh            (from anywhere; ~6 min per REPS on this VM)
# env:   REPS (3)  NSTEPS (20000)  MODELS ("A B")  CORES ("1 2")  CORE (1: the pinned core)
#        PEERS (../shared/peers)  OUT (results folder, default a new temp dir)
#        NO_BUILD=1 (use target/release/grainbox as it is)  GRAINBOX (binary to use)
#        TABLE_ONLY=1 OUT=<dir of an earlier run>: only print the table again
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd); cd "$ROOT"
PEERS=${PEERS:-$ROOT/../shared/peers}; PEERS=$(cd "$PEERS" && pwd)
REPS=${REPS:-3}; NSTEPS=${NSTEPS:-20000}; MODELS=${MODELS:-"A B"}; CORES=${CORES:-"1 2"}; CORE=${CORE:-1}
OUT=${OUT:-$(mktemp -d /tmp/compare_lammps.XXXXXX)}; mkdir -p "$OUT"
RUNS=$OUT/runs.csv
CSV=$PEERS/packing_2676.csv; META=$PEERS/packing_2676_meta.json
if [ "${TABLE_ONLY:-0}" != 1 ]; then
[ -f "$CSV" ] || { echo "missing $CSV (run $PEERS/lammps/run_prep.sh)"; exit 1; }

if ! command -v lmp >/dev/null; then
  echo "installing LAMMPS (apt-get) ..."
  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y lammps
fi
if [ "${NO_BUILD:-0}" != 1 ]; then cargo build --release --quiet; fi
# A private copy, so that a concurrent rebuild of target/ cannot change the binary mid-run.
GB=$OUT/grainbox; cp "${GRAINBOX:-$ROOT/target/release/grainbox}" "$GB"

# shared helpers (cpustat: busy jiffies) for the contention column
source "$PEERS/common.sh"
YTOP=$(python3 -c "import json;print(repr(json.load(open('$META'))['walls_m']['top_y']))")
python3 "$PEERS/lammps/csv2data.py" "$CSV" "$OUT/bench.data" "$YTOP" >/dev/null

echo "code,model,cores,rep,N,steps,seconds,particle_steps_per_s,syy_kPa,sxx_kPa,Z,other_cpu_s,load1" > "$RUNS"

# other_cpu_s: CPU-seconds other processes used during a run (as peers/common.sh)
other_cpu() { awk -v b0="$1" -v b1="$2" -v own="$3" 'BEGIN{o=(b1-b0)/100.0-own; printf "%.2f", (o>0?o:0)}'; }

run_lammps() { # model cores rep
  local model=$1 np=$2 rep=$3 log=$OUT/log.lammps.$1.np$2.r$3 launcher
  if [ "$np" = 1 ]; then launcher=(taskset -c "$CORE" lmp)
  else launcher=(mpirun --allow-run-as-root -np "$np" --bind-to core lmp); fi
  local load; load=$(cut -d' ' -f1 /proc/loadavg); local s0; s0=($(cpustat))
  /usr/bin/time -o "$log.time" -f "%e %U %S" "${launcher[@]}" -in "$PEERS/lammps/in.bench" \
    -var data "$OUT/bench.data" -var ytop "$YTOP" -var model "$model" -var nsteps "$NSTEPS" \
    -var vtop 0.005 -log "$log" -screen none
  local s1; s1=($(cpustat))
  python3 - "$log" "$model" "$np" "$rep" "${s0[4]}" "${s1[4]}" "$load" >> "$RUNS" <<'PY'
import re, sys
log, model, np_, rep, b0, b1, load = sys.argv[1:]
t = open(log).read()
m = re.search(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", t)
loop, steps, n = float(m.group(1)), int(m.group(3)), int(m.group(4))
bd = dict(kv.split("=") for kv in re.search(r"^BENCH_DONE (.*)$", t, re.M).group(1).split())
_, usr, sy = open(log + ".time").read().split()[-3:]
other = max(0.0, (int(b1) - int(b0)) / 100.0 - float(usr) - float(sy))
print(f"lammps,{model},{np_},{rep},{n},{steps},{loop:.3f},{n*steps/loop:.4g},"
      f"{float(bd['syy_kPa']):.2f},{float(bd['sxx_kPa']):.2f},{float(bd['Z']):.3f},{other:.2f},{load}")
PY
  tail -1 "$RUNS"
}

run_grainbox() { # model cores rep
  local model=$1 np=$2 rep=$3 law; [ "$model" = A ] && law=hertz || law=rolling
  local dir=$OUT/gb.$law.t$np.r$rep launcher
  if [ "$np" = 1 ]; then launcher=(taskset -c "$CORE" "$GB"); else launcher=("$GB"); fi
  local load; load=$(cut -d' ' -f1 /proc/loadavg); local s0; s0=($(cpustat))
  /usr/bin/time -o "$dir.time" -f "%e %U %S" "${launcher[@]}" run "scenes/bench_packing_2676_$law.ron" --quiet \
    --out "$dir" --set "schedule.threads=$np" --set "protocol.steps=$NSTEPS" > "$dir.stdout" 2> "$dir.stderr"
  local s1; s1=($(cpustat))
  python3 - "$dir" "$model" "$np" "$rep" "${s0[4]}" "${s1[4]}" "$load" >> "$RUNS" <<'PY'
import csv, json, sys
d, model, np_, rep, b0, b1, load = sys.argv[1:]
s = json.load(open(f"{d}/summary.json"))
n, steps, secs = s["particles"], s["steps"], s["wall_seconds"]
rows = list(csv.DictReader(open(f"{d}/history.csv")))
last = rows[-1]
syy = float(last["top_sn"]) / 1e3
sxx = 0.5 * (float(last["left_sn"]) + float(last["right_sn"])) / 1e3
_, usr, sy = open(d + ".time").read().split()[-3:]
other = max(0.0, (int(b1) - int(b0)) / 100.0 - float(usr) - float(sy))
print(f"grainbox,{model},{np_},{rep},{n},{steps},{secs:.3f},{n*steps/secs:.4g},"
      f"{syy:.2f},{sxx:.2f},{float(last['coordination']):.3f},{other:.2f},{load}")
PY
  tail -1 "$RUNS"
}

echo "results in $OUT (binary: $(sha1sum "$GB" | cut -c1-12), src: $(git rev-parse --short HEAD)$(git diff --quiet -- src || echo +dirty))"
for rep in $(seq 1 "$REPS"); do
  for model in $MODELS; do
    for np in $CORES; do
      run_lammps "$model" "$np" "$rep"
      run_grainbox "$model" "$np" "$rep"
    done
  done
done
fi

python3 - "$RUNS" "$OUT" <<'PY' | tee "$OUT/table.md"
import csv, os, statistics as st, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:  # our (top+bottom)/2 from the run's history; LAMMPS: its virial
    r["syy_mean_kPa"] = r["syy_kPa"]
    if r["code"] == "grainbox":
        h = os.path.join(sys.argv[2], f"gb.{'hertz' if r['model'] == 'A' else 'rolling'}.t{r['cores']}.r{r['rep']}", "history.csv")
        if os.path.exists(h):
            last = list(csv.DictReader(open(h)))[-1]
            r["syy_mean_kPa"] = str(0.5 * (float(last["top_sn"]) + float(last["bottom_sn"])) / 1e3)
med = lambda xs: st.median(xs) if xs else float("nan")
def pick(code, model, cores, key):
    return med([float(r[key]) for r in rows if r["code"] == code and r["model"] == model and r["cores"] == cores])
name = {"A": "A Hertz-Mindlin", "B": "B linear+rolling"}
print("| model | cores | LAMMPS s | grainbox s | LAMMPS p-steps/s | grainbox p-steps/s | grainbox/LAMMPS | "
      "syy LAMMPS (virial) kPa | grainbox top_sn kPa | diff | grainbox (top+bottom)/2 kPa | diff | sxx LAMMPS / grainbox kPa | Z LAMMPS / grainbox |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for model in sorted({r["model"] for r in rows}):
    for cores in sorted({r["cores"] for r in rows}):
        # ratio: median of the per-rep ratios (each rep alternates the two codes)
        reps = sorted({r["rep"] for r in rows})
        ratios = []
        for rep in reps:
            a = [float(r["particle_steps_per_s"]) for r in rows if r["code"] == "grainbox" and r["model"] == model and r["cores"] == cores and r["rep"] == rep]
            b = [float(r["particle_steps_per_s"]) for r in rows if r["code"] == "lammps" and r["model"] == model and r["cores"] == cores and r["rep"] == rep]
            if a and b:
                ratios.append(a[0] / b[0])
        ls, gs = pick("lammps", model, cores, "syy_kPa"), pick("grainbox", model, cores, "syy_kPa")
        gm = pick("grainbox", model, cores, "syy_mean_kPa")
        print(f"| {name[model]} | {cores} | {pick('lammps', model, cores, 'seconds'):.2f} | {pick('grainbox', model, cores, 'seconds'):.2f} | "
              f"{pick('lammps', model, cores, 'particle_steps_per_s'):.3g} | {pick('grainbox', model, cores, 'particle_steps_per_s'):.3g} | "
              f"{med(ratios):.2f} | {ls:.1f} | {gs:.1f} | {100*(gs-ls)/ls:+.1f}% | {gm:.1f} | {100*(gm-ls)/ls:+.1f}% | "
              f"{pick('lammps', model, cores, 'sxx_kPa'):.1f} / {pick('grainbox', model, cores, 'sxx_kPa'):.1f} | "
              f"{pick('lammps', model, cores, 'Z'):.2f} / {pick('grainbox', model, cores, 'Z'):.2f} |")
print(f"\nmedians of {len(reps)} alternated repetitions; ratio = median of per-repetition grainbox/LAMMPS ratios")
PY
echo "runs: $RUNS"
