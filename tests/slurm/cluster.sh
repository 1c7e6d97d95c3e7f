# shellcheck shell=bash
# A throwaway single-node Slurm cluster for tests (sourced by tests/slurm/run.sh).
#
# slurm_up DIR: installs Debian's slurm-wlm and munge when missing, writes a
# munge key and a minimal slurm.conf under DIR (this host as the only node and
# controller, select/cons_tres, proctrack/linuxproc, task/none, no cgroups),
# starts munged, slurmctld and slurmd directly (no systemd) and waits until
# sinfo shows the node idle. It exports SLURM_CONF so that sbatch, squeue,
# sinfo and scontrol talk to this cluster. slurm_down stops exactly the
# daemons slurm_up started, by their PIDs. Callers install
# `trap slurm_down EXIT` before slurm_up.

SLURM_PIDS=()

# Returns 1 (with a message) when the cluster cannot be had because
# apt-get is missing; exits non-zero on any other failure.
slurm_install() {
    if command -v sbatch >/dev/null && command -v slurmctld >/dev/null \
        && command -v slurmd >/dev/null && command -v munged >/dev/null; then
        return 0
    fi
    if ! command -v apt-get >/dev/null; then
        return 1
    fi
    echo "installing slurm-wlm and munge with apt-get" >&2
    # a fresh machine may have no package lists yet: update once on failure
    { DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        slurm-wlm munge >"$SLURM_DIR_LOG/apt.log" 2>&1 \
      || { apt-get update >>"$SLURM_DIR_LOG/apt.log" 2>&1 \
           && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
              slurm-wlm munge >>"$SLURM_DIR_LOG/apt.log" 2>&1; }; } || {
        echo "apt-get install slurm-wlm munge failed:" >&2
        tail -20 "$SLURM_DIR_LOG/apt.log" >&2
        exit 1
    }
}

slurm_down() {
    local pid
    # reverse start order: slurmd, slurmctld, munged
    for ((k = ${#SLURM_PIDS[@]} - 1; k >= 0; k--)); do
        pid=${SLURM_PIDS[k]}
        if kill -0 "$pid" 2>/dev/null; then
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
        fi
    done
    SLURM_PIDS=()
}

# Reads the PID a daemon wrote to its pid file (waits up to 10 s).
slurm_pid_of() {
    local file=$1
    for _ in $(seq 100); do
        if [ -s "$file" ]; then cat "$file"; return 0; fi
        sleep 0.1
    done
    echo "no pid file $file" >&2
    return 1
}

slurm_up() {
    local dir=$1
    mkdir -p "$dir"/{munge,state,spool,log}
    SLURM_DIR_LOG=$dir/log
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.8) }' /proc/meminfo)

    # munge: a fresh key, its own socket
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chmod 0400 "$dir/munge/munge.key"
    chmod 0700 "$dir/munge"
    munged --force --key-file="$dir/munge/munge.key" \
        --socket="$dir/munge/munge.socket" --pid-file="$dir/munge/munged.pid" \
        --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munge.seed" \
        || { cat "$dir/log/munged.log" >&2; exit 1; }
    SLURM_PIDS+=("$(slurm_pid_of "$dir/munge/munged.pid")")

    cat >"$dir/slurm.conf" <<CONF
ClusterName=mislabtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldPort=16817
SlurmdPort=16818
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=600
KillWait=5
Waittime=0
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF=$dir/slurm.conf

    slurmctld -i -f "$SLURM_CONF" || { cat "$dir/log/slurmctld.log" >&2; exit 1; }
    SLURM_PIDS+=("$(slurm_pid_of "$dir/slurmctld.pid")")
    slurmd -f "$SLURM_CONF" || { cat "$dir/log/slurmd.log" >&2; exit 1; }
    SLURM_PIDS+=("$(slurm_pid_of "$dir/slurmd.pid")")

    local state=""
    for _ in $(seq 120); do
        state=$(sinfo -h -N -o '%T' 2>/dev/null | head -1)
        [ "$state" = idle ] && return 0
        sleep 0.5
    done
    echo "the node did not become idle within 60 s (state: '${state:-none}')" >&2
    tail -20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2
    exit 1
}

# slurm_wait JOBID SECONDS: polls until the job (every task of an array) has
# left the queue; prints its final states. Fails after SECONDS.
slurm_wait() {
    local id=$1 limit=$2 start now
    start=$(date +%s)
    while squeue -h -j "$id" 2>/dev/null | grep -q .; do
        now=$(date +%s)
        if ((now - start > limit)); then
            echo "job $id still queued or running after $limit s:" >&2
            squeue -j "$id" >&2 || true
            scontrol show job "$id" >&2 || true
            return 1
        fi
        sleep 2
    done
}

# slurm_states JOBID: "index state exit" per task of the job, from scontrol
# (the jobs stay visible for MinJobAge seconds after they end).
slurm_states() {
    scontrol -o show job "$1" | sed -E 's/.*ArrayTaskId=([^ ]+).*JobState=([^ ]+).*ExitCode=([^ ]+).*/\1 \2 \3/;t;s/.*JobState=([^ ]+).*ExitCode=([^ ]+).*/- \1 \2/'
}
