#!/usr/bin/env bash
# Cluster test against a real Slurm (no mock), called by .ci/run after
# `make test`. Brings up a single-node Slurm on this host
# (tests/slurm/cluster.sh), runs a trivial job array, and stops the daemons
# it started on every exit path.
#
# Without apt-get (and without Slurm installed) it prints one line saying
# the test was skipped and exits 0; everywhere else it really runs.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ROOT=$PWD
source tests/slurm/cluster.sh

WORK=$(mktemp -d "${TMPDIR:-/tmp}/mislab-slurm.XXXXXX")
SLURM_DIR_LOG=$WORK
trap 'slurm_down' EXIT
if ! slurm_install; then
    echo "tests/slurm/run.sh: cluster test skipped: Slurm is not installed and apt-get is not available to install it"
    exit 0
fi
slurm_up "$WORK/cluster"
echo "slurm up in $WORK/cluster: $(sinfo -h -N -o '%N %T %c cpus')"

# 1. a trivial job array: every index runs once
cat >"$WORK/trivial.sbatch" <<'S'
#!/bin/bash
#SBATCH --array=0-2
#SBATCH --job-name=trivial
echo "task $SLURM_ARRAY_TASK_ID" >"$TRIVIAL_DIR/task-$SLURM_ARRAY_TASK_ID.txt"
S
id=$(TRIVIAL_DIR=$WORK sbatch --parsable --export=ALL --output="$WORK/trivial-%a.out" "$WORK/trivial.sbatch")
slurm_wait "$id" 120
for k in 0 1 2; do
    grep -qx "task $k" "$WORK/task-$k.txt" || { echo "FAIL: array task $k did not run" >&2; exit 1; }
done
echo "ok: trivial job array $id ran 3 tasks"
echo "tests/slurm/run.sh: all cluster tests passed"
