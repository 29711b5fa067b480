#!/usr/bin/env bash
# Soak the property tests: fresh random seeds and many cases, for hunting rare failures.
# Ordinary runs (`cargo test`, CI) draw a fixed seed and give the same verdict on every run.
#
#   scripts/soak-properties.sh            # 10,000 cases per property, a new seed per run
#   PROPTEST_CASES=100000 scripts/soak-properties.sh
#   PROPTEST_RNG_SEED=123 scripts/soak-properties.sh   # replay one seed
#
# A failure is shrunk and written to proptest-regressions/<test file>.txt: commit it with the fix,
# so that every later run (CI's included) replays it first.
set -euo pipefail
cd "$(dirname "$0")/.."
export LOSLOC_PROPTEST_SOAK=1
exec cargo test --release --test properties "$@"
