#!/usr/bin/env bash
# A real single-node Slurm (slurmctld + slurmd + munge from Debian) started by hand, with
# no systemd and nothing written under /etc: for the farm tests and for trying
# `sylva farm` on one machine.
#
#   eval "$(scripts/slurm-local.sh start DIR)"   # prints `export SLURM_CONF=...`
#   scripts/slurm-local.sh stop DIR              # stops the daemons by PID, keeps DIR
#
# Installs the packages when missing (exit 3 when that is impossible). Ports 16817/16818
# so that it cannot clash with a real installation.
set -euo pipefail
cmd=${1:-}; W=${2:-}
[ -n "$cmd" ] && [ -n "$W" ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }

stop() {
  for f in slurmd.pid slurmctld.pid munged.pid; do
    [ -f "$W/$f" ] && kill "$(cat "$W/$f")" 2>/dev/null || true
  done
  for _ in $(seq 50); do
    alive=0
    for f in slurmd.pid slurmctld.pid munged.pid; do
      [ -f "$W/$f" ] && kill -0 "$(cat "$W/$f")" 2>/dev/null && alive=1
    done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  rm -f "$W"/*.pid
}

if [ "$cmd" = stop ]; then stop; exit 0; fi
[ "$cmd" = start ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq \
      --no-install-recommends slurmctld slurmd slurm-client munge; } >&2 \
    || { echo "slurm-local: cannot install Slurm" >&2; exit 3; }
fi

mkdir -p "$W"/{state,spool,log}
chmod 755 "$W"   # munged: the socket directory must be o+x and not world-writable
W=$(cd "$W" && pwd)
[ -f "$W/munge.key" ] || mungekey --create --keyfile="$W/munge.key" >/dev/null
munged --key-file="$W/munge.key" --socket="$W/munge.sock" --pid-file="$W/munged.pid" \
       --log-file="$W/log/munged.log" --seed-file="$W/munged.seed" >"$W/log/munged.out" 2>&1
for _ in $(seq 50); do [ -S "$W/munge.sock" ] && break; sleep 0.1; done
cat > "$W/slurm.conf" <<CONF
ClusterName=sylva-local
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$W/munge.sock
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SchedulerParameters=sched_interval=1
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=4000 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$W/slurm.conf"
slurmctld >"$W/log/slurmctld.out" 2>&1
slurmd -N localhost >"$W/log/slurmd.out" 2>&1
for _ in $(seq 100); do sinfo -h -o %T 2>/dev/null | grep -q '^idle' && break; sleep 0.2; done
if ! sinfo -h -o %T 2>/dev/null | grep -q '^idle'; then
  tail -20 "$W"/log/* >&2; stop; exit 3
fi
echo "export SLURM_CONF=$W/slurm.conf"
