#!/usr/bin/env bash
# Regenerates the CI golden summary, tests/golden/ci-small.json, from experiments/ci-small.toml
# with the release build, then checks it. Run it after a change that is meant to move results
# (or after a version bump), review `git diff tests/golden`, and commit the new golden.
#
#   scripts/update-golden.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked
# No shard variables: the golden is the whole experiment even inside a Slurm or Kubernetes job.
unset SLURM_ARRAY_TASK_ID JOB_COMPLETION_INDEX
./target/release/losloc run experiments/ci-small.toml -q --no-timing -o tests/golden/ci-small.json
./target/release/losloc run experiments/ci-small.toml -q -o "${TMPDIR:-/tmp}/ci-small-rerun.json"
./target/release/losloc check "${TMPDIR:-/tmp}/ci-small-rerun.json" --against tests/golden/ci-small.json
echo "updated tests/golden/ci-small.json"
