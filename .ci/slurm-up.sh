#!/usr/bin/env bash
# Starts a one-node Slurm cluster on this machine (munged, slurmctld, slurmd as root) for the
# sweep integration test (crates/granbub-sweep/tests/slurm.rs). Needs Debian's slurm-wlm and munge.
# Writes the state under $GRANBUB_SLURM_DIR (default /tmp/granbub-slurm) and the file
# $GRANBUB_SLURM_DIR/env with `export SLURM_CONF=...` and the daemons' PIDs; stop with
# .ci/slurm-down.sh. Waits until sinfo shows the node idle.
set -euo pipefail
D="${GRANBUB_SLURM_DIR:-/tmp/granbub-slurm}"
HOST="$(hostname -s)"
if [ -f "$D/env" ]; then
    # Already up (both daemons alive): nothing to do.
    # shellcheck disable=SC1091
    . "$D/env"
    if kill -0 "${SLURMCTLD_PID:-0}" 2>/dev/null && kill -0 "${SLURMD_PID:-0}" 2>/dev/null; then
        echo "slurm already up: $D/env"
        cat "$D/env"
        exit 0
    fi
fi
mkdir -p "$D/state" "$D/spool" "$D/log"
if [ ! -f /etc/munge/munge.key ]; then
    mungekey -c -f
    chown munge:munge /etc/munge/munge.key 2>/dev/null || true
fi
MUNGE_PID=""
if ! pgrep -x munged >/dev/null; then
    mkdir -p /run/munge && chown munge:munge /run/munge
    munged --force
    MUNGE_PID="$(pgrep -n -x munged)"
fi
CONF="$D/slurm.conf"
cat > "$CONF" <<CONF
ClusterName=granbub
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/builtin
MaxArraySize=10001
NodeName=$HOST CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$CONF"
slurmctld -f "$CONF"
slurmd -f "$CONF"
for _ in $(seq 1 60); do
    [ -s "$D/slurmctld.pid" ] && [ -s "$D/slurmd.pid" ] && break
    sleep 0.5
done
{
    echo "export SLURM_CONF=$CONF"
    echo "SLURMCTLD_PID=$(cat "$D/slurmctld.pid")"
    echo "SLURMD_PID=$(cat "$D/slurmd.pid")"
    echo "MUNGED_PID=$MUNGE_PID"
} > "$D/env"
for _ in $(seq 1 60); do
    if sinfo -h -o '%t' 2>/dev/null | grep -qx 'idle'; then
        sinfo
        echo "slurm up: $D/env"
        cat "$D/env"
        exit 0
    fi
    sleep 1
done
echo "slurm-up: node not idle after 60 s" >&2
sinfo >&2 || true
tail -n 20 "$D/log/slurmctld.log" "$D/log/slurmd.log" >&2 || true
exit 1
