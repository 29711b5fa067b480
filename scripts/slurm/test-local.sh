#!/usr/bin/env bash
# The Slurm scripts on a real single-node Slurm, on this machine: installs slurm-wlm and munge
# with apt-get when they are missing, writes a minimal slurm.conf under a temporary folder (this
# node's CPUs and memory from `slurmd -C`; proctrack/linuxproc, task/none, no accounting), starts
# munged, slurmctld and slurmd itself (no systemd), waits for the node to be idle, then checks:
#
#   (a) submit.sh with 5 shards of a 50,000-trial experiment: merged.json is identical (timing
#       aside) to a single run;
#   (b) an array without SHARDS (--array=3-6), merged by hand: identical too;
#   (c) a task cancelled mid-way (scancel, i.e. SIGTERM): the merge job never runs, no shard file
#       and no temporary file is left, and `losloc merge` names the missing range.
#
# One line per check; exit 0 only when every check passed. Every daemon it started is stopped by
# its PID whatever happens (trap). It never skips: without root or a reachable apt registry it
# fails. Needs target/release/losloc (cargo build --release) or LOSLOC.
#
#   scripts/slurm/test-local.sh        # CPUS_PER_TASK=1 by default (CI machines have 2 cores)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
LOSLOC=$(realpath "${LOSLOC:-$root/target/release/losloc}")
CPUS_PER_TASK=${CPUS_PER_TASK:-1}
started_at=$SECONDS
fail() {
    echo "test-local: FAILED: $*" >&2
    exit 1
}
say() { echo "test-local: $*"; }
[[ -x "$LOSLOC" ]] || fail "$LOSLOC is not built (cargo build --release, or set LOSLOC)"

# --- Slurm and munge ------------------------------------------------------------------------
need=()
for cmd in munged slurmctld slurmd sbatch; do
    command -v "$cmd" >/dev/null || need+=("$cmd")
done
if (( ${#need[@]} > 0 )); then
    (( EUID == 0 )) || fail "${need[*]} missing and not root: cannot apt-get install slurm-wlm munge"
    command -v apt-get >/dev/null || fail "${need[*]} missing and no apt-get"
    say "installing slurm-wlm and munge (missing: ${need[*]})"
    # Keep the packages' maintainer scripts from starting daemons of their own.
    policy=/usr/sbin/policy-rc.d
    made_policy=0
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && made_policy=1
    fi
    apt_log=$(mktemp)
    if ! apt-get update -q >"$apt_log" 2>&1 || grep -qE '^(W|E): Failed to fetch' "$apt_log"; then
        cat "$apt_log" >&2
        (( made_policy )) && rm -f "$policy"
        fail "apt-get update cannot reach a registry"
    fi
    if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
        slurm-wlm munge >>"$apt_log" 2>&1; then
        tail -n 30 "$apt_log" >&2
        (( made_policy )) && rm -f "$policy"
        fail "apt-get install slurm-wlm munge failed"
    fi
    (( made_policy )) && rm -f "$policy"
    rm -f "$apt_log"
    for cmd in munged slurmctld slurmd sbatch; do
        command -v "$cmd" >/dev/null || fail "$cmd still missing after apt-get install"
    done
fi
say "slurm-wlm and munge ready after $((SECONDS - started_at)) s"

# --- a private cluster under a temporary folder ---------------------------------------------
T=$(mktemp -d /tmp/losloc-slurm.XXXXXX)
chmod 700 "$T"
pids=()
cleanup() {
    local status=$?
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        kill -9 "$pid" 2>/dev/null || true
    done
    if (( status != 0 )); then
        for log in "$T"/slurmctld.log "$T"/slurmd.log "$T"/munged.log; do
            [[ -f $log ]] && { echo "--- tail of $log" >&2; tail -n 15 "$log" >&2; }
        done
    fi
    rm -rf "$T"
    exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

mkdir -p "$T/munge" "$T/state" "$T/spool"
chmod 700 "$T/munge"
head -c 1024 /dev/urandom >"$T/munge/munge.key"
chmod 400 "$T/munge/munge.key"
munged -F --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.socket" \
    --pid-file="$T/munge/munged.pid" --seed-file="$T/munge/munged.seed" \
    --log-file="$T/munged.log" >>"$T/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -S "$T/munge/munge.socket" ]] && break; sleep 0.1; done
[[ -S "$T/munge/munge.socket" ]] || fail "munged did not start"

host=$(hostname -s)
# This node as slurmd sees it: NodeName=... CPUs=... RealMemory=...
node=$(slurmd -C | head -n 1)
[[ $node == NodeName=* ]] || fail "slurmd -C printed: $node"
node_cpus=$(sed -n 's/.* CPUs=\([0-9]*\).*/\1/p' <<<"$node")
export SLURM_CONF="$T/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=losloc-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
KillWait=10
MaxArraySize=1001
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >>"$T/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$T/slurmd.log" 2>&1 &
pids+=($!)
state=
for _ in $(seq 300); do
    state=$(sinfo -h -n "$host" -o %t 2>/dev/null || true)
    [[ $state == idle ]] && break
    sleep 0.2
done
[[ $state == idle ]] || fail "node $host is '$state', not idle, after 60 s"
say "single-node $(sinfo --version) up: $node, idle after $((SECONDS - started_at)) s"

# --- the experiment and its single run -------------------------------------------------------
study=$T/study.toml
sed 's/^trials = .*/trials = 50000/' "$root/experiments/default.toml" >"$study"
grep -q '^trials = 50000$' "$study" || fail "could not set trials in $study"
"$LOSLOC" run "$study" -q -o "$T/single.json"

# Waits until no job of the given ids is pending or running; at most $2 seconds.
wait_gone() {
    local ids=$1 limit=$2 t0=$SECONDS
    while [[ -n "$(squeue -h -j "$ids" -o %i 2>/dev/null)" ]]; do
        (( SECONDS - t0 < limit )) || fail "jobs $ids still queued after $limit s: $(squeue -j "$ids" 2>&1)"
        sleep 0.5
    done
}
# `losloc check` of two summaries of the same trials: identical outside timing, or not.
same_as_single() {
    "$LOSLOC" check "$1" --against "$T/single.json" >"$T/check.out" 2>&1 ||
        { cat "$T/check.out" >&2; return 1; }
    grep -q '^identical: every field but timing matches' "$T/check.out" || { cat "$T/check.out" >&2; return 1; }
}

# --- submit.sh refuses what Slurm would never run, before it creates anything ------------------
# Runs submit.sh, which must exit 2 with stderr containing $1 and create nothing under $T/r.
refuses() {
    local want=$1 code
    shift
    set +e
    LOSLOC="$LOSLOC" "$here/submit.sh" "$@" >"$T/refuse.out" 2>&1
    code=$?
    set -e
    [[ $code == 2 ]] || fail "submit.sh $*: exit $code, expected 2: $(cat "$T/refuse.out")"
    grep -qF -- "$want" "$T/refuse.out" || fail "submit.sh $*: no '$want' in: $(cat "$T/refuse.out")"
    [[ ! -e "$T/r" ]] || fail "submit.sh $*: created $T/r"
}
sed 's/^trials = .*/trials = 0/' "$root/experiments/default.toml" >"$T/bad.toml"
refuses "trials = 0" "$T/bad.toml" "$T/r" 2 1
refuses "SHARDS 0: must be at least 1" "$study" "$T/r" 0 1
refuses "SHARDS 1002: this cluster's MaxArraySize is 1001" "$study" "$T/r" 1002 1
refuses "CPUS_PER_TASK $((node_cpus + 1)): the largest node has $node_cpus CPUs" "$study" "$T/r" 2 $((node_cpus + 1))
say "submit.sh refuses a bad experiment, SHARDS=0, SHARDS=1002 (MaxArraySize 1001) and $((node_cpus + 1)) CPUs per task (node: $node_cpus), creating nothing ok"

# --- (a) submit.sh, 5 shards ------------------------------------------------------------------
t0=$SECONDS
out=$(LOSLOC="$LOSLOC" "$here/submit.sh" "$study" "$T/a" 5 "$CPUS_PER_TASK")
ids=$(sed -n 's/^submitted array job \([0-9]*\) .* merge job \([0-9]*\)$/\1,\2/p' <<<"$out")
[[ -n $ids ]] || fail "(a) submit.sh printed no job ids: $out"
wait_gone "$ids" 120
[[ -f "$T/a/merged.json" ]] || fail "(a) no merged.json; merge log: $(cat "$T/a/logs/merge.out" 2>&1)"
same_as_single "$T/a/merged.json" || fail "(a) merged.json differs from the single run"
grep -q '"slurm_array_job_id": "'"${ids%,*}"'"' "$T/a/shard-2.json" ||
    fail "(a) shard-2.json does not record the array job id ${ids%,*}"
say "(a) submit.sh, 5 shards x $CPUS_PER_TASK CPU of 50,000 trials: merged.json identical to the single run ($((SECONDS - t0)) s) ok"

# --- (b) an array without SHARDS, merged by hand -----------------------------------------------
t0=$SECONDS
mkdir -p "$T/b/logs"
array=$(env -u SHARDS EXPERIMENT="$study" OUT="$T/b" LOSLOC="$LOSLOC" sbatch --parsable \
    --array=3-6 --cpus-per-task="$CPUS_PER_TASK" --output="$T/b/logs/shard-%a.out" \
    --export=ALL "$here/losloc-array.sbatch")
array=${array%%;*}
wait_gone "$array" 120
for k in 3 4 5 6; do
    [[ -f "$T/b/shard-$k.json" ]] || fail "(b) no shard-$k.json: $(cat "$T/b/logs/shard-$k.out" 2>&1)"
done
grep -q '"shard_source": "slurm"' "$T/b/shard-4.json" || fail "(b) shard-4.json: shard_source is not slurm"
"$LOSLOC" merge "$T/b"/shard-*.json -o "$T/b/merged.json"
same_as_single "$T/b/merged.json" || fail "(b) the hand merge differs from the single run"
say "(b) --array=3-6 without SHARDS, merged by hand: identical to the single run ($((SECONDS - t0)) s) ok"

# --- (c) a task cancelled mid-way --------------------------------------------------------------
t0=$SECONDS
long=$T/long.toml
# Three shards of about 3 x 10^5 trials each: seconds per task, long enough to cancel one.
sed 's/^trials = .*/trials = 1000000/' "$root/experiments/default.toml" >"$long"
out=$(LOSLOC="$LOSLOC" "$here/submit.sh" "$long" "$T/c" 3 "$CPUS_PER_TASK")
array=$(sed -n 's/^submitted array job \([0-9]*\) .*/\1/p' <<<"$out")
merge=$(sed -n 's/.* merge job \([0-9]*\)$/\1/p' <<<"$out")
[[ -n $array && -n $merge ]] || fail "(c) submit.sh printed no job ids: $out"
# The sign that task 1 is mid-way: it runs, and every running task's summary has its temporary
# file (losloc creates it after installing its signal handlers, before the first trial).
shopt -s nullglob
for _ in $(seq 600); do
    st=$(squeue -h -j "${array}_1" -o %t 2>/dev/null || true)
    running=$(squeue -h -j "$array" -t R -o %i 2>/dev/null | wc -l)
    tmps=("$T"/c/.losloc-*.tmp)
    [[ $st == R ]] && (( ${#tmps[@]} >= running )) && break
    [[ -f "$T/c/shard-1.json" ]] && fail "(c) task 1 finished before it could be cancelled"
    sleep 0.1
done
[[ $st == R ]] || fail "(c) task 1 never ran (state '$st')"
scancel "${array}_1"
wait_gone "$array" 120
# The scheduler marks the dependency as failed at its next pass.
for _ in $(seq 300); do
    reason=$(squeue -h -j "$merge" -o "%T %r" 2>/dev/null || true)
    [[ $reason == "PENDING Dependency" ]] || break
    sleep 0.2
done
[[ $reason == "PENDING DependencyNeverSatisfied" ]] || fail "(c) merge job $merge: '$reason', expected PENDING DependencyNeverSatisfied"
[[ ! -e "$T/c/merged.json" ]] || fail "(c) the merge ran"
[[ ! -e "$T/c/shard-1.json" ]] || fail "(c) the cancelled task left shard-1.json"
[[ -f "$T/c/shard-0.json" && -f "$T/c/shard-2.json" ]] || fail "(c) shards 0 and 2 missing"
tmps=("$T"/c/.losloc-*)
if (( ${#tmps[@]} > 0 )); then fail "(c) temporary files left: $(ls -a "$T/c")"; fi
set +e
"$LOSLOC" merge "$T/c"/shard-*.json -o "$T/c/merged.json" 2>"$T/c/merge.err"
code=$?
set -e
scancel "$merge"
[[ $code == 2 ]] || fail "(c) merge exited $code, expected 2: $(cat "$T/c/merge.err")"
grep -q "no summary covers trials .* (shard 1/3)" "$T/c/merge.err" ||
    fail "(c) merge does not name the missing range: $(cat "$T/c/merge.err")"
[[ ! -e "$T/c/merged.json" ]] || fail "(c) merge wrote merged.json"
task_log=$(cat "$T/c/logs/shard-1.out")
grep -q "interrupted (SIGTERM)" <<<"$task_log" || fail "(c) the task's log does not show SIGTERM: $task_log"
say "(c) scancel of task 1/3 mid-way: merge job pending (DependencyNeverSatisfied), no shard-1.json, no temporary file, merge names $(grep -o 'trials [0-9]*\.\.[0-9]* ([0-9]* trials) (shard 1/3)' "$T/c/merge.err") ($((SECONDS - t0)) s) ok"
say "all checks passed in $((SECONDS - started_at)) s"
