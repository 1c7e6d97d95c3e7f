#!/usr/bin/env bash
# Cluster test against a real Slurm (no mock), called by `make test` (what
# .ci/run runs) after the cargo tests. Brings up a single-node Slurm on this host
# (tests/slurm/cluster.sh) and stops the daemons it started on every exit
# path. Then:
#   1. a trivial job array runs every index;
#   2. `mislab slurm experiments/quick.json --shards 3 --submit`: the array
#      and the dependent merge complete, and the merged store is
#      bit-identical to a single-machine `mislab run` (tests/slurm/same_store.py);
#   3. a failure: the same array with index 1 failing on purpose; `mislab
#      merge` refuses, names shard 1 and prints the sbatch line that reruns
#      it; that line completes the set and the merge is bit-identical again.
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

cargo build --release --quiet
MISLAB=$ROOT/target/release/mislab
SPEC=$ROOT/experiments/quick.json
LIMIT=600 # seconds, for every wait below

# 2. quick.json in 3 shards through Slurm. Its own folder, so that its
# reference cache (results/references under the submit folder) starts empty
# and the reference batches are rendered by the array too.
mkdir -p "$WORK/sharded" "$WORK/single"
cd "$WORK/sharded"
"$MISLAB" slurm "$SPEC" --shards 3 --out "$WORK/sharded/quick" --submit | tee "$WORK/submit.txt"
array_id=$(sed -nE 's/^array job ([0-9]+).*/\1/p' "$WORK/submit.txt")
merge_id=$(sed -nE 's/.*merge job ([0-9]+).*/\1/p' "$WORK/submit.txt")
[ -n "$array_id" ] && [ -n "$merge_id" ] || { echo "FAIL: no job ids printed" >&2; exit 1; }
grep -q -- "--array=0-2" quick.slurm/array.sbatch
slurm_wait "$array_id" $LIMIT
slurm_wait "$merge_id" $LIMIT
slurm_states "$array_id"
slurm_states "$merge_id"
if ! slurm_states "$merge_id" | grep -q COMPLETED; then
    echo "FAIL: the merge job did not complete:" >&2
    cat quick.slurm/logs/* >&2
    exit 1
fi
# the single machine, in its own folder (renders its own reference)
cd "$WORK/single"
"$MISLAB" run "$SPEC" --out "$WORK/single/quick" --quiet --no-plots
python3 "$ROOT/tests/slurm/same_store.py" "$WORK/single/quick" "$WORK/sharded/quick"
[ -f "$WORK/sharded/quick/report.html" ] || { echo "FAIL: the merge drew no report" >&2; exit 1; }
echo "ok: quick.json in 3 Slurm array tasks + merge (jobs $array_id, $merge_id) is bit-identical to one machine"

# 3. one index failing on purpose, then the rerun line merge printed
cd "$WORK/sharded"
"$MISLAB" slurm "$SPEC" --shards 3 --out "$WORK/sharded/failing" >/dev/null
sed 's/^set -euo pipefail$/set -euo pipefail\n[ "$SLURM_ARRAY_TASK_ID" = 1 ] \&\& { echo "failing on purpose" >\&2; exit 3; }/' \
    failing.slurm/array.sbatch >"$WORK/failing-once.sbatch"
grep -q "failing on purpose" "$WORK/failing-once.sbatch"
id=$(sbatch --parsable "$WORK/failing-once.sbatch")
slurm_wait "$id" $LIMIT
slurm_states "$id"
slurm_states "$id" | grep -E '^1 FAILED' >/dev/null || { echo "FAIL: index 1 did not fail" >&2; exit 1; }
if "$MISLAB" merge "$WORK/sharded/failing" --no-plots 2>"$WORK/merge-err.txt"; then
    echo "FAIL: merge accepted an incomplete set" >&2; exit 1
fi
cat "$WORK/merge-err.txt"
grep -q "shard 1: missing" "$WORK/merge-err.txt" || { echo "FAIL: merge did not name shard 1" >&2; exit 1; }
rerun=$(grep -E '^ *sbatch --array=' "$WORK/merge-err.txt" | sed 's/^ *//')
[ "$rerun" = "sbatch --array=1 $WORK/sharded/failing.slurm/array.sbatch" ] \
    || { echo "FAIL: unexpected rerun line '$rerun'" >&2; exit 1; }
id=$(${rerun/sbatch/sbatch --parsable})
slurm_wait "$id" $LIMIT
slurm_states "$id" | grep -q COMPLETED || { echo "FAIL: the rerun of index 1 failed" >&2; exit 1; }
"$MISLAB" merge "$WORK/sharded/failing" --no-plots --quiet
python3 "$ROOT/tests/slurm/same_store.py" "$WORK/single/quick" "$WORK/sharded/failing"
echo "ok: a failed index is named by merge, its printed rerun line completes the set, bit-identical"
echo "tests/slurm/run.sh: all cluster tests passed"
