#!/usr/bin/env bash
# A single-node Slurm cluster on loopback, without systemd, for grainbox's
# Slurm tests:
#
#   eval "$(ci/slurm.sh up)"     # installs Debian's packages if missing, starts
#                                # munged, slurmctld and slurmd, waits for the
#                                # node to be idle, prints `export SLURM_CONF=…`
#   ci/slurm.sh down             # cancels every job, stops the daemons by PID
#
# Everything lives under $GRAINBOX_SLURM_DIR (default /tmp/grainbox-slurm):
# slurm.conf, the munge key and socket, state, spool, logs and PID files. The
# daemons write to log files there, never to this script's output (only the
# export line goes to stdout). Slurm's ports 6817/6818 are fixed, so one
# cluster per machine.
set -euo pipefail

DIR=${GRAINBOX_SLURM_DIR:-${TMPDIR:-/tmp}/grainbox-slurm}
CONF=$DIR/slurm.conf
SOCKET=$DIR/munge/munge.socket
say() { echo "slurm.sh: $*" >&2; }

# Whether the process in PID file $1 is alive.
alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

install_packages() {
  local missing=()
  command -v munged >/dev/null || missing+=(munge)
  command -v slurmctld >/dev/null || missing+=(slurmctld)
  command -v slurmd >/dev/null || missing+=(slurmd)
  command -v sbatch >/dev/null || missing+=(slurm-client)
  [ ${#missing[@]} -eq 0 ] && return 0
  say "installing ${missing[*]}"
  local sudo=()
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  local t0=$SECONDS
  "${sudo[@]}" apt-get update -qq >"${TMPDIR:-/tmp}/grainbox-slurm-apt.log" 2>&1
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >>"${TMPDIR:-/tmp}/grainbox-slurm-apt.log" 2>&1 ||
    { say "apt-get failed, see ${TMPDIR:-/tmp}/grainbox-slurm-apt.log"; exit 1; }
  say "installed in $((SECONDS - t0)) s"
}

write_conf() {
  cat >"$CONF" <<EOF
# A single-node loopback cluster for grainbox's tests (ci/slurm.sh).
ClusterName=grainbox
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCKET
CredType=cred/munge
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.txt
MpiDefault=none
MinJobAge=3600
ReturnToService=2
JobRequeue=1
KillWait=10
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
}

# Wait up to $1 seconds for `sinfo` to show the node idle.
wait_idle() {
  local deadline=$((SECONDS + $1)) state=""
  while [ $SECONDS -lt $deadline ]; do
    state=$(SLURM_CONF=$CONF sinfo -h -N -o %t 2>/dev/null | head -n1 || true)
    [ "$state" = idle ] && return 0
    sleep 0.2
  done
  say "the node is not idle after $1 s (state: '${state:-none}'); logs in $DIR/log"
  tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 2>/dev/null || true
  return 1
}

up() {
  install_packages
  if alive "$DIR/run/slurmctld.pid" && alive "$DIR/run/slurmd.pid" && wait_idle 5; then
    say "a cluster is already up in $DIR"
    echo "export SLURM_CONF=$CONF"
    return 0
  fi
  stop_all
  local t0
  t0=$(date +%s%3N)
  rm -rf "$DIR"
  mkdir -p "$DIR"/{munge,state,spool,run,log}
  chmod 700 "$DIR" "$DIR/munge"
  # munged's own key and socket: the system's /run/munge is not used.
  dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
  chmod 600 "$DIR/munge/munge.key"
  munged -F -f -S "$SOCKET" --key-file "$DIR/munge/munge.key" \
    --pid-file "$DIR/run/munged.pid" --seed-file "$DIR/munge/munged.seed" \
    --log-file "$DIR/log/munged.log" </dev/null >>"$DIR/log/munged.out" 2>&1 &
  echo $! >"$DIR/run/munged.pid.launch"
  for _ in $(seq 50); do [ -S "$SOCKET" ] && break; sleep 0.1; done
  [ -S "$SOCKET" ] || { say "munged did not start; see $DIR/log/munged.*"; exit 1; }
  write_conf
  slurmctld -D -f "$CONF" </dev/null >>"$DIR/log/slurmctld.out" 2>&1 &
  echo $! >"$DIR/run/slurmctld.pid.launch"
  # The machine's host name is not `localhost`: name the node explicitly.
  slurmd -D -N localhost -f "$CONF" </dev/null >>"$DIR/log/slurmd.out" 2>&1 &
  echo $! >"$DIR/run/slurmd.pid.launch"
  wait_idle 60 || exit 1
  local ms=$(($(date +%s%3N) - t0))
  say "cluster up in $((ms / 1000)).$(printf %03d $((ms % 1000))) s; logs in $DIR/log"
  echo "export SLURM_CONF=$CONF"
}

# Stop the daemon whose PID is in $1 (SIGTERM, then SIGKILL after 10 s).
stop_pid() {
  [ -s "$1" ] || return 0
  local pid
  pid=$(cat "$1")
  kill -0 "$pid" 2>/dev/null || { rm -f "$1"; return 0; }
  kill -TERM "$pid" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
  rm -f "$1"
}

stop_all() {
  [ -d "$DIR/run" ] || return 0
  for d in slurmd slurmctld munged; do
    stop_pid "$DIR/run/$d.pid.launch"
    stop_pid "$DIR/run/$d.pid"
  done
}

down() {
  [ -f "$CONF" ] || { say "no cluster in $DIR"; return 0; }
  # Job processes outlive slurmd: cancel the jobs first and let them end.
  if alive "$DIR/run/slurmctld.pid.launch" && command -v scancel >/dev/null; then
    SLURM_CONF=$CONF scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 100); do
      [ -z "$(SLURM_CONF=$CONF squeue -h -o %i 2>/dev/null || true)" ] && break
      sleep 0.2
    done
  fi
  stop_all
  say "cluster in $DIR stopped"
}

case "${1:-}" in
  up) up ;;
  down) down ;;
  *) echo "usage: $0 up|down" >&2; exit 2 ;;
esac
