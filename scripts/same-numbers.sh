#!/usr/bin/env bash
# Checks that two losloc binaries give the same numbers: runs both on the shipped experiments
# (the default at 1 and 2 threads, the Table 1 case, both hexapod experiments, paper-b1, the three
# sweeps, ci-small) and on three sensing runs (a noisy `ml` batch at 1 and 2 threads, and two
# studies comparing every estimator: pointing noise and a ring of targets; quantization and
# averaged readings), and compares each pair of summaries (outside "engine" and the
# "experiment_hash" that names its version) and of trial-row
# CSVs byte for byte. A refactor must pass this: it changes no number. Exit 0 when every pair is
# identical, 1 otherwise.
#
# Across a schema change (--old-schema-2: OLD_BIN writes schema 2, losloc 0.1), the old summaries
# are rewritten in schema 3's terms by scripts/schema2to3.py (counts by name, the hexapod's own
# joint names, the mechanism's kind echoed) and compared by value, every statistic and the whole
# state, with the fields that name the engine (engine, schema_version, experiment_hash) left out;
# trial rows still byte for byte.
#
# Across schema 3 to 4 (--old-schema-3: OLD_BIN writes schema 3, losloc 0.2), the new summaries
# have blocks the old ones lack: where the platform really ends (`true_offset`, and in the state
# `true_offset`, `true_offset_ended`, `true_within_tolerance_*`) and the outcome
# `machine_invalid`, which must count 0. Those are checked and removed, and the rest compared by
# value with the fields that name the engine left out; trial rows byte for byte.
#
#   scripts/same-numbers.sh [--old-schema-2 | --old-schema-3] OLD_BIN NEW_BIN
set -uo pipefail
by_value=0
if [ "${1:-}" = --old-schema-2 ]; then
    by_value=1
    shift
elif [ "${1:-}" = --old-schema-3 ]; then
    by_value=3
    shift
fi
if [ $# -ne 2 ]; then
    echo "usage: $0 [--old-schema-2 | --old-schema-3] OLD_BIN NEW_BIN" >&2
    exit 2
fi
S="$(cd "$(dirname "$0")" && pwd)"
old=$1 new=$2
for b in "$old" "$new"; do
    [ -x "$b" ] || { echo "$0: not an executable: $b" >&2; exit 2; }
done
E="$(cd "$(dirname "$0")/.." && pwd)/experiments"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
cat > "$d/noisy-ml.toml" <<'TOML'
name = "noisy-ml"
seed = 1
trials = 20000
[sensing]
psd_noise_um = 0.003
[estimator]
method = "ml"
TOML
cat > "$d/study.toml" <<'TOML'
name = "study"
seed = 3
trials = 3000
[sensing]
psd_noise_um = 0.05
pointing_noise_urad = 0.2
targets = "ring:8:5"
compare = ["paper", "paper-lsq", "ml"]
bound = "per-measurement"
[estimator]
method = "ml"
TOML
cat > "$d/study2.toml" <<'TOML'
name = "study2"
seed = 4
trials = 3000
[sensing]
psd_noise_um = 0.01
psd_resolution_um = 0.02
readings_per_ray = 3
compare = ["paper", "ml"]
[estimator]
method = "paper-lsq"
TOML
ok=1
# pair NAME THREADS RUN_ARGS...: the last argument, when a file with a [sweep], gets no trial rows.
pair() {
    local n=$1 t=$2 same=1
    shift 2
    local rows=1
    if [ -f "${*: -1}" ] && grep -q '^\[sweep\]' "${*: -1}"; then rows=0; fi
    for w in old new; do
        local bin=$old
        [ $w = new ] && bin=$new
        local extra=()
        [ $rows = 1 ] && extra=(--trials-out "$d/$n.$w.csv")
        if ! "$bin" run "$@" --threads "$t" -q --no-timing -o "$d/$n.$w.json" "${extra[@]}" 2> "$d/$n.$w.err"; then
            echo "$n: $w binary failed: $(head -c 300 "$d/$n.$w.err")"
            same=0
        fi
        [ $rows = 1 ] || : > "$d/$n.$w.csv"
    done
    if [ $same = 1 ] && [ $by_value = 3 ]; then
        python3 - "$d/$n.old.json" "$d/$n.new.json" <<'PY' || same=0
import json, sys
NEW = ("true_offset", "true_offset_ended", "true_within_tolerance_converged",
       "true_within_tolerance_ended")
def strip(v, new):
    if isinstance(v, dict):
        out = {}
        for k, x in v.items():
            if k in ("engine", "schema_version", "experiment_hash"):
                continue
            if new and k in NEW:
                continue
            if new and k == "outcomes" and isinstance(x, dict) and "machine_invalid" in x:
                if x["machine_invalid"] != 0:
                    sys.exit("machine_invalid counts %s" % x["machine_invalid"])
                x = {a: b for a, b in x.items() if a != "machine_invalid"}
            out[k] = strip(x, new)
        return out
    if isinstance(v, list):
        return [strip(x, new) for x in v]
    return v
a = strip(json.load(open(sys.argv[1])), False)
b = strip(json.load(open(sys.argv[2])), True)
sys.exit(0 if a == b else 1)
PY
        cmp -s "$d/$n.old.csv" "$d/$n.new.csv" || same=0
    elif [ $same = 1 ] && [ $by_value = 1 ]; then
        python3 "$S/schema2to3.py" "$d/$n.old.json" "$d/$n.old3.json" || same=0
        python3 - "$d/$n.old3.json" "$d/$n.new.json" <<'PY' || same=0
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items()
                if k not in ("engine", "schema_version", "experiment_hash")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
sys.exit(0 if a == b else 1)
PY
        cmp -s "$d/$n.old.csv" "$d/$n.new.csv" || same=0
    elif [ $same = 1 ]; then
        python3 - "$d/$n.old.json" "$d/$n.new.json" <<'PY' || same=0
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
# The engine and the hash of the experiment with it (which names the engine's version).
def strip(s):
    s.pop("engine", None)
    s.pop("experiment_hash", None)
    for p in s.get("points", []):
        strip(p.get("summary", {}))
for s in (a, b):
    strip(s)
sys.exit(0 if a == b else 1)
PY
        drop='"engine"\|"version": \|"experiment_hash"'
        diff -q <(grep -v "$drop" "$d/$n.old.json") <(grep -v "$drop" "$d/$n.new.json") > /dev/null || same=0
        cmp -s "$d/$n.old.csv" "$d/$n.new.csv" || same=0
    fi
    echo "$n (threads $t): $([ $same = 1 ] && echo identical || echo DIFFERENT)"
    [ $same = 1 ] || ok=0
}
pair default-1t 1 --trials 20000
pair default-2t 2 --trials 20000
pair table1 1 "$E/paper-table1-noise.toml"
pair noisy-ml-1t 1 "$d/noisy-ml.toml"
pair noisy-ml-2t 2 "$d/noisy-ml.toml"
pair hexapod-default 2 "$E/hexapod-default.toml"
pair hexapod-table1 2 "$E/hexapod-table1-noise.toml"
pair paper-b1 2 "$E/paper-b1.toml"
pair sweep-psd-noise 2 "$E/sweep-psd-noise.toml"
pair sweep-psd-noise-hexapod 2 "$E/sweep-psd-noise-hexapod.toml"
pair sweep-eta-sigma 2 "$E/sweep-eta-sigma.toml"
pair ci-small 2 "$E/ci-small.toml"
pair study 2 "$d/study.toml"
pair study2 2 "$d/study2.toml"
echo "all: $([ $ok = 1 ] && echo identical || echo DIFFERENCES)"
[ $ok = 1 ]
