#!/usr/bin/env bash
# Merges the shard summaries of a losloc job array into one summary; see README.md.
#
#   OUT=results sbatch --dependency=afterok:<array job id> losloc-merge.sbatch
#
# Environment:
#   OUT     folder holding shard-*.json, required
#   MERGED  the merged summary [default: $OUT/merged.json]
#   LOSLOC  the losloc binary [default: losloc on PATH]
# losloc merge refuses (exit 2, nothing written) a missing shard, an overlap, a shard twice or a
# summary of another experiment, naming the file; its message names the missing shards.
#SBATCH --job-name=losloc-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:15:00
set -euo pipefail
: "${OUT:?set OUT to the folder holding shard-*.json}"
shopt -s nullglob
shards=("$OUT"/shard-*.json)
if (( ${#shards[@]} == 0 )); then
    echo "Error: no $OUT/shard-*.json" >&2
    exit 2
fi
exec "${LOSLOC:-losloc}" merge "${shards[@]}" -o "${MERGED:-$OUT/merged.json}"
