#!/usr/bin/env bash
# Times two losloc binaries against the floor in one run, pinned to core 1 (BENCHMARKS.md, issue
# 24): the criterion floor bench, then each run three times, old and new alternately (wall
# seconds), a check that both summaries are identical outside "engine", then the floor again.
# Speed on these shared machines means something only as a ratio within one run.
#
#   scripts/speed-same-run.sh OLD_BIN NEW_BIN BENCH_BIN
#   BENCH_BIN: the core bench binary, target/release/deps/core-* (cargo bench --bench core --no-run)
set -euo pipefail
if [ $# -ne 3 ]; then
    echo "usage: $0 OLD_BIN NEW_BIN BENCH_BIN" >&2
    exit 2
fi
old=$1 new=$2 bench=$3
for b in "$old" "$new" "$bench"; do
    [ -x "$b" ] || { echo "$0: not an executable: $b" >&2; exit 2; }
done
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^repeats *=.*/repeats = 100000/' "$repo/experiments/paper-table1-noise.toml" > "$work/t1.toml"
printf 'name = "noisy-ml"\ntrials = 20000\nseed = 1\n\n[sensing]\npsd_noise_um = 0.003\n\n[estimator]\nmethod = "ml"\n' \
    > "$work/noisy-ml.toml"
floor() {
    taskset -c 1 "$bench" --bench 'trial/floor_table1_with_noise' --warm-up-time 1 \
        --measurement-time 4 2>&1 | grep -E "time:" | head -1
}
echo "floor: $(floor)"
for spec in "default|run --trials 100000" "noisy-ml|run $work/noisy-ml.toml" \
    "table1|run $work/t1.toml" "hexapod|run $repo/experiments/hexapod-default.toml --trials 20000"; do
    name=${spec%%|*}
    read -ra args <<< "${spec#*|}"
    for _ in 1 2 3; do
        for which in old new; do
            bin=$old
            [ $which = new ] && bin=$new
            t=$( { /usr/bin/time -f %e taskset -c 1 "$bin" "${args[@]}" --threads 1 -q --no-timing \
                -o "$work/$which.json"; } 2>&1 | tail -1)
            echo "$name $which $t s"
        done
    done
    python3 - "$work/old.json" "$work/new.json" "$name" <<'PY'
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
for d in (a, b):
    d.pop("engine", None)
    d.pop("experiment_hash", None)
print(sys.argv[3], "summaries", "identical" if a == b else "DIFFER")
PY
done
echo "floor: $(floor)"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
