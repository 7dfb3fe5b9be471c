#!/usr/bin/env bash
# A single-node Slurm test cluster on this machine, for `ballast sweep slurm` (and the CI test
# tests/sweep_slurm.rs). Read it as the how-to; run it as root (or with password-less sudo):
#
#   ci/slurm-up.sh            # installs, configures and starts; safe to run again
#   sinfo                     # the node shows as idle
#   BALLAST_SLURM=1 cargo test --test sweep_slurm
#
# What it does:
#   1. installs Debian's slurm-wlm and munge (apt-get);
#   2. creates a munge key and starts munged (Slurm's authentication);
#   3. writes /etc/slurm/slurm.conf: this machine is the controller and the only node, with
#      CPUS (default 2) CPUs, one partition `debug`, no cgroup plugins (proctrack/linuxproc,
#      task/none: works in containers without systemd), no accounting database;
#   4. starts slurmctld and slurmd directly (no systemd) and waits until the node is idle.
set -euo pipefail

CPUS=${CPUS:-2}
HOST=$(hostname -s)
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo -n"
WAIT=${SLURM_UP_WAIT:-60}   # seconds to wait for the node to become idle

# 1. Packages.
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq slurm-wlm munge >/dev/null
fi

# 2. Munge: a key readable only by the munge user, and the daemon.
if [ ! -s /etc/munge/munge.key ]; then
    $SUDO mkdir -p /etc/munge
    $SUDO dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
$SUDO mkdir -p /run/munge /var/lib/munge /var/log/munge
$SUDO chown munge:munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
$SUDO chmod 0400 /etc/munge/munge.key
$SUDO chmod 0755 /run/munge
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    $SUDO runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 1 20); do munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.5; done
fi
munge -n </dev/null | unmunge >/dev/null || { echo "slurm-up: munged does not answer" >&2; exit 1; }

# 3. slurm.conf (rewritten only when it changes, so a running cluster is left alone).
$SUDO mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
CONF=$(cat <<CONF
# Written by ballast's ci/slurm-up.sh: a single-node test cluster.
ClusterName=ballast-test
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$HOST CPUs=$CPUS State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
)
if [ "$(cat /etc/slurm/slurm.conf 2>/dev/null)" != "$CONF" ]; then
    echo "$CONF" | $SUDO tee /etc/slurm/slurm.conf >/dev/null
    CHANGED=1
else
    CHANGED=0
fi

# 4. The daemons: started when not running (by their pid files), reconfigured on a change.
running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
if ! running /run/slurmctld.pid; then
    $SUDO slurmctld
elif [ "$CHANGED" = 1 ]; then
    $SUDO scontrol reconfigure
fi
for _ in $(seq 1 20); do scontrol ping >/dev/null 2>&1 && break; sleep 0.5; done
running /run/slurmd.pid || $SUDO slurmd

state=""
for _ in $(seq 1 "$WAIT"); do
    state=$(sinfo -h -N -n "$HOST" -o %t 2>/dev/null | head -n1)
    case "$state" in
        idle|mix|alloc) break ;;
        down*|drain*|drng*) $SUDO scontrol update nodename="$HOST" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 1
done
sinfo
case "$state" in
    idle|mix|alloc) echo "slurm-up: node $HOST is $state" ;;
    *) echo "slurm-up: node $HOST did not become idle in $WAIT s (state '$state'); see /var/log/slurm/" >&2; exit 1 ;;
esac
