#!/usr/bin/env bash
# Times two losloc binaries on the same command, interleaved, and prints each run's wall time, the
# best and the median of each, and new/old ratios. The machines here are shared and noisy, so a
# speed figure means something only as a ratio to a reference measured in the same run.
#
#   scripts/compare-runs.sh OLD_BIN NEW_BIN RUNS -- ARGS...
#   e.g. scripts/compare-runs.sh /tmp/losloc-base target/release/losloc 6 -- \
#          run --trials 100000 --threads 1 -q --no-timing -o /tmp/cmp.json
#
# Each binary's output file (the ARGS' `-o`) is overwritten by every run; the script checks that
# both binaries' last outputs are identical outside "engine" and "timing" when they are JSON
# summaries (set COMPARE_OUTPUTS=0 to skip, e.g. when the numbers are meant to differ).
set -euo pipefail
if [ $# -lt 5 ] || [ "$4" != "--" ]; then
    echo "usage: $0 OLD_BIN NEW_BIN RUNS -- ARGS..." >&2
    exit 2
fi
old=$1 new=$2 runs=$3
shift 4
case $runs in '' | *[!0-9]*) echo "$0: RUNS must be a positive integer, got '$runs'" >&2; exit 2 ;; esac
for b in "$old" "$new"; do
    [ -x "$b" ] || { echo "$0: not an executable: $b" >&2; exit 2; }
done
# The output path after -o / --output, if any, so each binary's last output can be compared.
outpath=""
prev=""
for a in "$@"; do
    if [ "$prev" = "-o" ] || [ "$prev" = "--output" ]; then outpath=$a; fi
    prev=$a
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for i in $(seq 1 "$runs"); do
    for which in old new; do
        bin=$old
        [ "$which" = new ] && bin=$new
        start=$(date +%s%N)
        "$bin" "$@" > /dev/null
        end=$(date +%s%N)
        echo "$(( (end - start) / 1000 ))e-6" >> "$tmp/$which"
        if [ -n "$outpath" ] && [ -f "$outpath" ]; then cp "$outpath" "$tmp/$which.out"; fi
    done
done
python3 - "$tmp" "$(uptime)" <<'EOF'
import json, statistics, sys
d, load = sys.argv[1], sys.argv[2]
t = {w: [float(x) for x in open(f"{d}/{w}")] for w in ("old", "new")}
for w in ("old", "new"):
    print(f"{w}: " + " ".join(f"{x:.3f}" for x in t[w]) + " s")
bo, bn = min(t["old"]), min(t["new"])
mo, mn = statistics.median(t["old"]), statistics.median(t["new"])
print(f"best   old {bo:.3f} s  new {bn:.3f} s  new/old {bn / bo:.3f}  (speed-up {bo / bn:.2f}x)")
print(f"median old {mo:.3f} s  new {mn:.3f} s  new/old {mn / mo:.3f}  (speed-up {mo / mn:.2f}x)")
print(f"load: {load.split('load average:')[-1].strip()}")
EOF
if [ -n "$outpath" ] && [ "${COMPARE_OUTPUTS:-1}" = 1 ] && [ -f "$tmp/old.out" ]; then
    python3 - "$tmp/old.out" "$tmp/new.out" <<'EOF'
import json, sys
try:
    a, b = (json.load(open(p)) for p in sys.argv[1:3])
except ValueError:
    sys.exit(0)  # not JSON: nothing to compare
for s in (a, b):
    for k in ("engine", "timing"):
        s.pop(k, None)
if a != b:
    print("outputs DIFFER outside engine/timing", file=sys.stderr)
    sys.exit(1)
print("outputs identical outside engine/timing")
EOF
fi
