#!/usr/bin/env bash
# Stops the daemons .ci/slurm-up.sh started, by the PIDs in $GRANBUB_SLURM_DIR/env.
set -uo pipefail
D="${GRANBUB_SLURM_DIR:-/tmp/granbub-slurm}"
[ -f "$D/env" ] || { echo "slurm-down: no $D/env" >&2; exit 0; }
# shellcheck disable=SC1090
. "$D/env"
for pid in ${SLURMD_PID:-} ${SLURMCTLD_PID:-} ${MUNGED_PID:-}; do
    [ -n "$pid" ] && kill "$pid" 2>/dev/null && echo "stopped $pid"
done
rm -f "$D/env"
