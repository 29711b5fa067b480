#!/usr/bin/env bash
# One shard of a losloc experiment per task of a Slurm job array; see README.md.
#
#   EXPERIMENT=study.toml OUT=results SHARDS=20 sbatch --array=0-19 losloc-array.sbatch
#
# Environment (export it, or pass --export=ALL,...):
#   EXPERIMENT  experiment file (TOML), required
#   OUT         folder for the shard summaries (shard-<task id>.json), required
#   SHARDS      number of shards N; task id K runs shard K/N, so the array must be 0-(N-1).
#               Set it (submit.sh does) so that a rerun of some tasks (--array=7,12) runs the
#               same shards. Unset: losloc takes K and N from the array itself
#               (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT).
#   LOSLOC      the losloc binary [default: losloc on PATH]
#SBATCH --job-name=losloc
#SBATCH --cpus-per-task=8
#SBATCH --mem=1G
#SBATCH --time=00:30:00
set -euo pipefail
: "${EXPERIMENT:?set EXPERIMENT to the experiment file}"
: "${OUT:?set OUT to the folder for the shard summaries}"
: "${SLURM_ARRAY_TASK_ID:?run this as a job array: sbatch --array=0-(N-1)}"
shard=()
if [[ -n "${SHARDS:-}" ]]; then
    shard=(--shard "$SLURM_ARRAY_TASK_ID/$SHARDS")
fi
mkdir -p "$OUT"
# The summary is written atomically: a task stopped by SIGTERM (scancel, time limit) exits 143
# and leaves no shard file and no temporary file behind; a SIGKILL at most a hidden .losloc-*.tmp.
exec "${LOSLOC:-losloc}" run "$EXPERIMENT" -q "${shard[@]}" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" -o "$OUT/shard-$SLURM_ARRAY_TASK_ID.json"
