#!/bin/bash
# A one-node Slurm test cluster with all state in one folder (docs/sites.md, PLATFORM.md):
#   scripts/slurm_test_cluster.sh start <dir>   munged + slurmctld + slurmd; waits for the node
#   scripts/slurm_test_cluster.sh stop <dir>    stops them by the PIDs in <dir>
# Needs root and the Debian packages slurm-wlm and munge. Then: export SLURM_CONF=<dir>/slurm.conf
set -euo pipefail
cmd=${1:?start|stop}
T=${2:?state folder}
mkdir -p "$T"
T=$(cd "$T" && pwd)
case "$cmd" in
start)
  for b in munged slurmctld slurmd sbatch sinfo; do
    command -v "$b" >/dev/null || { echo "slurm_test_cluster: $b not found (apt-get install slurm-wlm munge)" >&2; exit 2; }
  done
  [ "$(id -u)" = 0 ] || { echo "slurm_test_cluster: needs root" >&2; exit 2; }
  host=$(hostname -s)
  mkdir -p "$T/state" "$T/spool" "$T/munge" /run/munge /var/lib/munge /var/log/munge
  if [ ! -f "$T/munge.key" ]; then dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none; chmod 400 "$T/munge.key"; fi
  # Our own munged socket unless one already answers.
  if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    munged --key-file="$T/munge.key" --socket=/run/munge/munge.socket.2 --pid-file="$T/munged.pid" \
      --log-file="$T/munged.log" --seed-file="$T/munge/seed" -f
    sleep 1
  fi
  cpus=$(nproc)
  mem=$(awk '/MemTotal/ {printf "%d", $2/1024*0.8}' /proc/meminfo)
  cat > "$T/slurm.conf" <<CONF
ClusterName=owttest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$T/slurm.conf"
  slurmctld -f "$SLURM_CONF"
  slurmd -f "$SLURM_CONF"
  for _ in $(seq 1 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then echo "slurm_test_cluster: up ($SLURM_CONF)"; exit 0; fi
    sleep 1
  done
  echo "slurm_test_cluster: node did not become idle; see $T/slurmctld.log $T/slurmd.log" >&2
  exit 1
  ;;
stop)
  for p in slurmd slurmctld munged; do
    if [ -f "$T/$p.pid" ]; then kill "$(cat "$T/$p.pid")" 2>/dev/null || true; fi
  done
  sleep 1
  ;;
*) echo "usage: $0 start|stop <dir>" >&2; exit 2 ;;
esac
