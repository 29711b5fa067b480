#!/usr/bin/env bash
# Submits a losloc experiment as a Slurm job array of SHARDS tasks, then its merge, which runs
# only when every task succeeded (--dependency=afterok). See README.md.
#
#   scripts/slurm/submit.sh EXPERIMENT OUT [SHARDS [CPUS_PER_TASK]]
#
# Extra sbatch options (partition, account, time) go in SBATCH_ARGS, e.g.
#   SBATCH_ARGS="--partition=short --time=00:10:00" scripts/slurm/submit.sh study.toml results 20 8
# LOSLOC names the binary [default: target/release/losloc of this checkout, else losloc on PATH].
set -euo pipefail
if (( $# < 2 || $# > 4 )); then
    echo "usage: $0 EXPERIMENT OUT [SHARDS [CPUS_PER_TASK]]" >&2
    exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
EXPERIMENT=$(realpath "$1")
mkdir -p "$2/logs"
OUT=$(realpath "$2")
SHARDS=${3:-20}
cpus=${4:-8}
if [[ -z "${LOSLOC:-}" ]]; then
    if [[ -x "$root/target/release/losloc" ]]; then LOSLOC="$root/target/release/losloc"; else LOSLOC=losloc; fi
fi
export EXPERIMENT OUT SHARDS LOSLOC
# Fail here, not in every task, on a bad experiment file or binary: shard 0 of 2^62 is empty
# (fewer chunks than shards), so this checks the experiment and runs no trial.
"$LOSLOC" run "$EXPERIMENT" -q --shard "0/$((1 << 62))" >/dev/null
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array="0-$((SHARDS - 1))" --cpus-per-task="$cpus" \
    --output="$OUT/logs/shard-%a.out" --export=ALL "$here/losloc-array.sbatch")
array=${array%%;*} # --parsable prints "jobid[;cluster]"
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency="afterok:$array" \
    --output="$OUT/logs/merge.out" --export=ALL "$here/losloc-merge.sbatch")
merge=${merge%%;*}
echo "submitted array job $array ($SHARDS tasks x $cpus CPUs) and merge job $merge"
echo "shards: $OUT/shard-<K>.json; merged summary: $OUT/merged.json"
