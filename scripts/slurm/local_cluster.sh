#!/usr/bin/env bash
# A real single-host Slurm cluster (Debian 12's slurmctld, slurmd, munge) for tests and for trying
# the job-array flow: slurm.conf and a munge key generated for this host, all state under STATE_DIR,
# daemons started in the foreground and stopped by pid.
#
# usage: scripts/slurm/local_cluster.sh start|stop|status [STATE_DIR]
#   start   generate the configuration, start munged, slurmctld and slurmd, wait for the node
#   stop    cancel the cluster's jobs, stop its daemons and any job process they left (by pid)
#   status  print sinfo's view of the node (exit 1 when the cluster is not up)
# STATE_DIR defaults to ${TMPDIR:-/tmp}/rtbench-slurm. After start, point Slurm's commands at it:
#   export SLURM_CONF=STATE_DIR/slurm.conf
# Needs root (munged runs as the munge user, slurmctld and slurmd as root: SlurmUser=root).
# RTB_SLURM_GPUS=N (start): the node offers N GPUs as gres (gres.conf, one File= per GPU: the
# node's /dev/nvidiaK where they all exist, else stand-ins under STATE_DIR/gpus for a rehearsal on
# a host without them, character devices like /dev/null, which is what Slurm accepts), so that an
# array asking --gres=gpu:1 per task runs N tasks at once, each given its own GPU index
# (SLURM_JOB_GPUS, CUDA_VISIBLE_DEVICES). Unset or 0: no gres, as before.
set -euo pipefail

cmd=${1:-}
state=$(realpath -m "${2:-${TMPDIR:-/tmp}/rtbench-slurm}")
conf=$state/slurm.conf
node=rtbnode

die() { echo "local_cluster: $*" >&2; exit 1; }

alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }

# Stops one pid: TERM, then KILL after a grace period.
stop_pid() {
  local pid=$1 i
  alive "$pid" || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for i in $(seq 50); do alive "$pid" || return 0; sleep 0.1; done
  kill -KILL "$pid" 2>/dev/null || true
}

# Job processes (slurmstepd, the job scripts) outlive slurmd; they inherit SLURM_CONF from it, which
# names this cluster's configuration and no other's.
cluster_processes() {
  local p
  for p in /proc/[0-9]*; do
    [ "${p#/proc/}" = $$ ] && continue
    { tr '\0' '\n' <"$p/environ"; } 2>/dev/null | grep -qxF "SLURM_CONF=$conf" && echo "${p#/proc/}"
  done
  return 0
}

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

status() {
  [ -f "$conf" ] && [ -f "$state/pids" ] || die "no cluster running in $state (run: $0 start $state)"
  SLURM_CONF=$conf timeout 10 sinfo -N -o "%N %P %T %c %m" || die "slurmctld of $state does not answer"
}

# GPUs as gres (RTB_SLURM_GPUS): writes STATE_DIR/gres.conf and sets gres_node and gres_types
# for slurm.conf. Slurm hands out a gres by its File=, which must exist; its position in gres.conf
# is the index a task sees in SLURM_JOB_GPUS and CUDA_VISIBLE_DEVICES.
gpu_gres() {
  local n=${RTB_SLURM_GPUS:-0} k real=1
  [[ "$n" =~ ^[0-9]+$ ]] || die "RTB_SLURM_GPUS must be a GPU count, got '$n'"
  [ "$n" -gt 0 ] || return 0
  for k in $(seq 0 $((n - 1))); do [ -e "/dev/nvidia$k" ] || real=0; done
  : >"$state/gres.conf"
  if [ $real = 0 ]; then
    mkdir -p "$state/gpus"
    echo "local_cluster: no /dev/nvidia0..$((n - 1)): $n stand-in GPU devices in $state/gpus (a rehearsal)"
  fi
  for k in $(seq 0 $((n - 1))); do
    local f=/dev/nvidia$k
    # Slurm takes only character or block devices as a gres File=; the stand-in is /dev/null's twin.
    [ $real = 1 ] || { f=$state/gpus/gpu$k; mknod "$f" c 1 3 || die "mknod $f failed (a stand-in GPU)"; }
    echo "NodeName=$node Name=gpu File=$f" >>"$state/gres.conf"
  done
  gres_types=$'GresTypes=gpu\n'
  gres_node="Gres=gpu:$n "
}

start() {
  [ "$(id -u)" = 0 ] || die "needs root (munged as the munge user, slurmctld and slurmd as root)"
  local b
  for b in munged slurmctld slurmd sinfo sbatch; do
    command -v "$b" >/dev/null || die "$b not found (scripts/setup.sh installs munge, slurmctld, slurmd, slurm-client)"
  done
  id munge >/dev/null 2>&1 || die "no munge user (install the munge package)"
  if [ -f "$state/pids" ]; then
    while read -r _ pid; do alive "$pid" && die "a cluster is already running in $state (stop it first)"; done <"$state/pids"
  fi
  rm -rf "$state"
  mkdir -p "$state"/{munge,ctld,spool,log}
  chmod 755 "$state"  # the munge user reaches its folder through it
  chown munge:munge "$state/munge"
  chmod 755 "$state/munge"  # munged wants its socket's folder reachable by every client
  setpriv --reuid=munge --regid=munge --clear-groups test -x "$state/munge" ||
    die "$state: the munge user cannot reach it (a parent folder is not searchable by others: chmod o+x it)"
  dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
  chown munge:munge "$state/munge/munge.key"
  chmod 400 "$state/munge/munge.key"

  local host cpus ctld_port slurmd_port gres_node="" gres_types=""
  gpu_gres
  host=$(hostname -s)
  cpus=$(nproc)
  ctld_port=$(free_port)
  slurmd_port=$(free_port)
  [ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$(free_port)
  cat >"$conf" <<EOF
# Generated by scripts/slurm/local_cluster.sh for $host; state in $state.
ClusterName=rtblocal
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$state/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=600
${gres_types}NodeName=$node NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus ${gres_node}State=UNKNOWN
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF

  # Daemons in the foreground, backgrounded here: their pids are ours to stop.
  setpriv --reuid=munge --regid=munge --init-groups \
    munged -F --key-file="$state/munge/munge.key" --socket="$state/munge/munge.socket" \
    --pid-file="$state/munge/munged.pid" --log-file="$state/munge/munged.log" \
    --seed-file="$state/munge/munged.seed" </dev/null >>"$state/log/munged.out" 2>&1 &
  echo "munged $!" >"$state/pids"
  local i
  for i in $(seq 100); do [ -S "$state/munge/munge.socket" ] && break; sleep 0.1; done
  [ -S "$state/munge/munge.socket" ] || { stop; die "munged did not start (see $state/log/munged.out)"; }

  SLURM_CONF=$conf slurmctld -D -f "$conf" </dev/null >>"$state/log/slurmctld.out" 2>&1 &
  echo "slurmctld $!" >>"$state/pids"
  SLURM_CONF=$conf slurmd -D -f "$conf" -N "$node" </dev/null >>"$state/log/slurmd.out" 2>&1 &
  echo "slurmd $!" >>"$state/pids"

  local st=""
  for i in $(seq 120); do
    st=$(SLURM_CONF=$conf timeout 5 sinfo -h -N -o %T 2>/dev/null || true)
    case "$st" in idle*|mixed*|allocated*) break ;; esac
    sleep 0.5
  done
  case "$st" in
    idle*|mixed*|allocated*) ;;
    *) stop; die "node $node did not come up (state '${st:-none}'; logs in $state/log)" ;;
  esac
  echo "local_cluster: up in $state (node $node, $cpus CPUs, slurmctld port $ctld_port)"
  echo "export SLURM_CONF=$conf"
}

stop() {
  [ -d "$state" ] || die "no cluster in $state"
  # Cancel the jobs while the controller still answers, so that their steps end by themselves.
  if [ -f "$conf" ] && [ -f "$state/pids" ] && alive "$(awk '$1=="slurmctld"{print $2}' "$state/pids")"; then
    SLURM_CONF=$conf timeout 10 scancel --full --quiet -u "$(id -un)" 2>/dev/null || true
    local i
    for i in $(seq 50); do
      [ -z "$(SLURM_CONF=$conf timeout 5 squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  if [ -f "$state/pids" ]; then
    local name pid
    for name in slurmd slurmctld munged; do
      pid=$(awk -v n=$name '$1==n{print $2}' "$state/pids")
      stop_pid "$pid"
    done
  fi
  local p
  for p in $(cluster_processes); do stop_pid "$p"; done
  rm -f "$state/pids"
  echo "local_cluster: stopped ($state)"
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  *) echo "usage: $0 start|stop|status [STATE_DIR]" >&2; exit 2 ;;
esac
