#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests and trials (root
# only): munged + slurmctld + slurmd of Debian's slurm-wlm / munge, with
# every config, key, state, spool, log and socket file under WORKDIR,
# non-default ports on 127.0.0.1, ProctrackType=proctrack/linuxproc and
# TaskPlugin=task/none (no cgroups, no systemd). It runs COMMAND with
# SLURM_CONF set, then stops every daemon it started by process id (also
# when COMMAND or the start fails, or on INT/TERM) and returns COMMAND's
# exit status.
#
#   experiments/slurm/local_cluster.sh WORKDIR COMMAND [ARGS...]
#   e.g. local_cluster.sh /tmp/c sbatch --wait --array=0-3 experiments/slurm/infer_array.sh cat/ out/
set -uo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 WORKDIR COMMAND [ARGS...]" >&2
  exit 2
fi
W=$(mkdir -p "$1" && cd "$1" && pwd)
shift
for b in munged slurmctld slurmd sbatch sinfo; do
  command -v "$b" >/dev/null || { echo "local_cluster: $b not found (install slurm-wlm and munge)" >&2; exit 3; }
done
[ "$(id -u)" -eq 0 ] || { echo "local_cluster: needs root (slurmd runs jobs as their users)" >&2; exit 3; }

pids=()
stop_all() {
  # Jobs first (their steps belong to slurmd), then the daemons, newest first.
  if [ -n "${SLURM_CONF:-}" ] && [ ${#pids[@]} -ge 2 ]; then
    scancel --quiet --full "--partition=local" 2>/dev/null || true
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null || true; done
  for _ in $(seq 1 50); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive -eq 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  pids=()
}
trap 'stop_all' EXIT
trap 'exit 130' INT TERM

# Waits for a daemon's pid file; records the pid.
started() {
  local name=$1 file=$2
  for _ in $(seq 1 100); do
    if [ -s "$file" ] && kill -0 "$(cat "$file")" 2>/dev/null; then
      pids+=("$(cat "$file")")
      return 0
    fi
    sleep 0.1
  done
  echo "local_cluster: $name did not start; its log:" >&2
  tail -n 20 "$W/log/$name.log" >&2 2>/dev/null
  return 1
}

free_port() {  # a TCP port nobody listens on, above 20000
  local p
  while :; do
    p=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
}

mkdir -p "$W"/{etc,state,spool,log,run,munge}
chmod 700 "$W/munge"
head -c 1024 /dev/urandom >"$W/munge/munge.key"
chmod 400 "$W/munge/munge.key"
munged --force --socket="$W/munge/munge.socket" --key-file="$W/munge/munge.key" \
  --pid-file="$W/run/munged.pid" --log-file="$W/log/munged.log" --seed-file="$W/munge/munged.seed" \
  || { echo "local_cluster: munged failed" >&2; tail -n 5 "$W/log/munged.log" >&2; exit 4; }
started munged "$W/run/munged.pid" || exit 4

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(( $(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 * 9 / 10 ))
ctld_port=$(free_port)
slurmd_port=$(free_port)
cat >"$W/etc/slurm.conf" <<CONF
ClusterName=terraseg-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$W/munge/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/run/slurmctld.pid
SlurmdPidFile=$W/run/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
MinJobAge=30
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$W/etc/slurm.conf"
slurmctld -f "$SLURM_CONF" -i || { echo "local_cluster: slurmctld failed" >&2; tail -n 20 "$W/log/slurmctld.log" >&2; exit 4; }
started slurmctld "$W/run/slurmctld.pid" || exit 4
slurmd -f "$SLURM_CONF" || { echo "local_cluster: slurmd failed" >&2; tail -n 20 "$W/log/slurmd.log" >&2; exit 4; }
started slurmd "$W/run/slurmd.pid" || exit 4
for _ in $(seq 1 150); do
  state=$(sinfo -h -N -o '%t' 2>/dev/null | head -n 1)
  [ "$state" = "idle" ] && break
  sleep 0.2
done
if [ "$state" != "idle" ]; then
  echo "local_cluster: node not idle (state '$state'); slurmd log:" >&2
  tail -n 20 "$W/log/slurmd.log" >&2
  exit 4
fi
echo "local_cluster: up (node $host, $cpus CPUs, ports $ctld_port/$slurmd_port)" >&2
"$@"
rc=$?
exit $rc
