#!/usr/bin/env bash
# Clean release builds of this checkout under release-profile variants, one after the other, each
# into an empty target directory; prints wall, user and system seconds per build and keeps each
# binary as $OUT/losloc-NAME for speed comparisons (scripts/compare-runs.sh). The registry must
# already be downloaded (`cargo fetch`), as on CI. Interleave the baseline with the variants
# (list it more than once): on a shared machine only ratios measured under the same load count.
#
#   scripts/build-profiles.sh OUT NAME[=CARGO_CONFIG[;CARGO_CONFIG...]] ...
#   e.g. scripts/build-profiles.sh /tmp/prof base 'cgu1=profile.release.codegen-units=1' \
#          'debug0=profile.release.debug=0' base
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 OUT NAME[=CARGO_CONFIG[;CARGO_CONFIG...]] ..." >&2
    exit 2
fi
out=$1
shift
mkdir -p "$out"
cd "$(dirname "$0")/.."
for variant in "$@"; do
    name=${variant%%=*}
    case $name in '' | *[!A-Za-z0-9_-]*) echo "$0: bad variant name '$name'" >&2; exit 2 ;; esac
    args=()
    if [ "$variant" != "$name" ]; then
        IFS=';' read -ra configs <<< "${variant#*=}"
        for c in "${configs[@]}"; do args+=(--config "$c"); done
    fi
    target=$(mktemp -d)
    /usr/bin/time -f "$name %e s wall %U user %S sys" -a -o "$out/times.txt" \
        env CARGO_TARGET_DIR="$target" cargo build --release --locked "${args[@]}" \
        > "$out/build-$name.log" 2>&1
    echo "  load after $name: $(cut -d' ' -f1-3 /proc/loadavg)" >> "$out/times.txt"
    cp "$target/release/losloc" "$out/losloc-$name"
    rm -rf "$target"
    tail -2 "$out/times.txt"
done
