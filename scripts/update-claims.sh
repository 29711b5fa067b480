#!/usr/bin/env bash
# Regenerates docs/summaries/ (the summaries of the shipped experiments whose numbers the README
# cites, checked by tests/claims.rs) and the figures docs/summaries/FIGURES lists (drawn from
# them, checked by tests/figures.rs). Run it after a change that moves a number, then review the
# diff and the README's claims (`cargo test --test claims` names each one that moved).
#
# The summaries are written with --no-timing, so that they change only with results; a single
# experiment's mergeable `state` (hundreds of KB, read by nothing here) is left out, every other
# byte kept as `losloc run` wrote it. A sweep's points hold no state: it is kept whole, as
# `losloc plot` reads it.
#
#   scripts/update-claims.sh [LOSLOC_BIN]     (default: a release build, made if needed)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
    bin=$1
else
    cargo build --release --locked --bin losloc
    bin=target/release/losloc
fi
out=docs/summaries
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
for e in default paper-table1-noise paper-b1 hexapod-default sensing-quantization design-4 \
    design-square4 pprs-calibration; do
    "$bin" run "experiments/$e.toml" --quiet --no-timing --json > "$d/$e.json"
    # Drop the top-level "state": the lines from `  "state": {` to its closing `  },`.
    awk '/^  "state": \{$/ { skip = 1; next } skip && /^  },?$/ { skip = 0; next } !skip' \
        "$d/$e.json" > "$out/$e.json"
    echo "$out/$e.json"
done
for e in sweep-eta-sigma sweep-psd-noise backlash hexapod-tolerances psd-calibration \
    hexapod-calibration; do
    "$bin" run "experiments/$e.toml" --quiet --no-timing --json > "$out/$e.json"
    echo "$out/$e.json"
done
# The maps' summaries: their grids only (each map's exact per-bin state, megabytes read by
# nothing here, left out with the summary's; tests/figures.rs draws their figures from a run).
for e in map-default map-hexapod; do
    "$bin" run "experiments/$e.toml" --quiet --no-timing --json |
        python3 -c 'import json, sys
s = json.load(sys.stdin)
del s["state"]
for m in s["maps"]:
    del m["state"]
json.dump(s, sys.stdout, indent=2)
print()' > "$out/$e.json"
    echo "$out/$e.json"
done
# The layouts the README's design table compares: `losloc design` of the paper's set-up.
mkdir -p "$out/designs"
while read -r name args; do
    # shellcheck disable=SC2086 # the arguments are words
    "$bin" design experiments/design-square4.toml $args -o "$out/designs/$name.json"
    echo "$out/designs/$name.json"
done <<'EOF'
rays4 --rays 4
rays6 --rays 6
rays8 --rays 8
square8 --rays 8 --targets square:8
ring12-6 --rays 8 --targets ring:12:6
EOF
grep -v '^#' "$out/FIGURES" | while read -r figure kind input args; do
    # shellcheck disable=SC2086 # the arguments are words
    case $kind in
    plot) "$bin" plot "$input" $args -o "$figure" ;;
    run)
        "$bin" run "$input" --quiet --no-timing -o "$d/run.json"
        "$bin" plot "$d/run.json" ${args#plot } -o "$figure"
        ;;
    design) "$bin" design "$input" $args -o "$d/design.json" --plot "$figure" ;;
    *) echo "FIGURES: unknown kind $kind" >&2; exit 1 ;;
    esac
    echo "$figure"
done
