#!/usr/bin/env bash
# Submits a losloc experiment as a Slurm job array of SHARDS tasks, then its merge, which runs
# only when every task succeeded (--dependency=afterok). See README.md.
#
#   scripts/slurm/submit.sh [--force] EXPERIMENT OUT [SHARDS [CPUS_PER_TASK]]
#
# SHARDS defaults to 20, CPUS_PER_TASK to 8. Before anything is created or submitted, it checks
# the experiment (with the losloc binary that the tasks will run), that SHARDS is at least 1 and
# at most the cluster's MaxArraySize (`scontrol show config`), and that CPUS_PER_TASK fits the
# largest node (`sinfo -h -o %c`): a larger request would pend forever (Reason=PartitionConfig),
# so it is refused unless --force (then only a warning).
#
# Extra sbatch options (partition, account, time) go in SBATCH_ARGS, e.g.
#   SBATCH_ARGS="--partition=short --time=00:10:00" scripts/slurm/submit.sh study.toml results 20 8
# LOSLOC names the binary [default: target/release/losloc of this checkout, else losloc on PATH].
set -euo pipefail
usage="usage: $0 [--force] EXPERIMENT OUT [SHARDS [CPUS_PER_TASK]]"
force=0
if [[ "${1:-}" == "--force" ]]; then
    force=1
    shift
fi
if (( $# < 2 || $# > 4 )); then
    echo "$usage" >&2
    exit 2
fi
die() {
    echo "Error: $*" >&2
    exit 2
}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
SHARDS=${3:-20}
cpus=${4:-8}
[[ "$SHARDS" =~ ^[0-9]+$ ]] || die "SHARDS '$SHARDS': not a whole number"
[[ "$cpus" =~ ^[0-9]+$ ]] || die "CPUS_PER_TASK '$cpus': not a whole number"
SHARDS=$((10#$SHARDS))
cpus=$((10#$cpus))
(( SHARDS >= 1 )) || die "SHARDS $SHARDS: must be at least 1"
(( cpus >= 1 )) || die "CPUS_PER_TASK $cpus: must be at least 1"
[[ -f "$1" ]] || die "EXPERIMENT '$1': no such file"
EXPERIMENT=$(realpath "$1")
if [[ -z "${LOSLOC:-}" ]]; then
    if [[ -x "$root/target/release/losloc" ]]; then LOSLOC="$root/target/release/losloc"; else LOSLOC=losloc; fi
fi
command -v "$LOSLOC" >/dev/null || die "LOSLOC '$LOSLOC': not an executable (build with cargo build --release, or set LOSLOC)"
LOSLOC=$(realpath "$(command -v "$LOSLOC")")
command -v sbatch >/dev/null || die "sbatch is not on PATH (not on a Slurm login node?)"

# Fail here, not in every task, on a bad experiment file or binary: shard 0 of 2^62 is empty
# (fewer chunks than shards), so this checks the experiment and runs no trial.
"$LOSLOC" run "$EXPERIMENT" -q --shard "0/$((1 << 62))" >/dev/null ||
    die "$EXPERIMENT: the check above failed; nothing was submitted"

# An array of SHARDS tasks has indices 0..SHARDS-1, which must be below MaxArraySize.
# (Where scontrol or sinfo cannot answer, that check is left to sbatch.)
max_array=$( (scontrol show config 2>/dev/null || true) |
    sed -n 's/^MaxArraySize[[:space:]]*=[[:space:]]*\([0-9]*\).*/\1/p' | head -n 1)
if [[ -n "$max_array" ]] && (( SHARDS > max_array )); then
    die "SHARDS $SHARDS: this cluster's MaxArraySize is $max_array (array indices 0..$((max_array - 1))); use at most $max_array shards"
fi
# The largest node's CPUs (sinfo prints e.g. "8" or "8+" per node group).
max_cpus=$( (sinfo -h -o %c 2>/dev/null || true) | tr -d '+' | sort -n | tail -n 1)
if [[ "$max_cpus" =~ ^[0-9]+$ ]] && (( cpus > max_cpus )); then
    msg="CPUS_PER_TASK $cpus: the largest node has $max_cpus CPUs (sinfo -h -o %c), so the tasks would pend forever (Reason=PartitionConfig)"
    if (( force )); then
        echo "warning: $msg; submitting anyway (--force)" >&2
    else
        die "$msg; pass a smaller CPUS_PER_TASK, or --force if SBATCH_ARGS picks nodes that sinfo does not list"
    fi
fi

mkdir -p "$2/logs"
OUT=$(realpath "$2")
export EXPERIMENT OUT SHARDS LOSLOC
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array="0-$((SHARDS - 1))" --cpus-per-task="$cpus" \
    --output="$OUT/logs/shard-%a.out" --export=ALL "$here/losloc-array.sbatch")
array=${array%%;*} # --parsable prints "jobid[;cluster]"
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency="afterok:$array" \
    --output="$OUT/logs/merge.out" --export=ALL "$here/losloc-merge.sbatch")
merge=${merge%%;*}
echo "submitted array job $array ($SHARDS tasks x $cpus CPUs) and merge job $merge"
echo "shards: $OUT/shard-<K>.json; merged summary: $OUT/merged.json; logs: $OUT/logs/"
echo "watch: squeue -j $array,$merge    details: scontrol show job $array; scontrol show job $merge"
echo "(without accounting storage sacct knows nothing: squeue and scontrol show running and pending jobs)"
