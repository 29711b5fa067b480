#!/usr/bin/env bash
# Checks that two losloc binaries give the same trials up to rounding, trial by trial.
#
# Why: issue 24. For speed, a new version may move the numbers in their last digits, once; byte
# identity of summaries and trial rows across versions (scripts/same-numbers.sh) then no longer
# holds, and this script replaces it across versions. It asks instead that the two binaries run
# the same trials: the same poses drawn, the same outcome, convergence iteration and number of
# measurements for (almost) every trial, and the same offsets to 1e-9. The exact check within a
# version (a refactor changes no number) stays scripts/same-numbers.sh.
#
# What: for every shipped experiment experiments/*.toml (a file with a [sweep] is expanded into one
# experiment per point of the Cartesian product of its axes, by scripts/per_trial_compare.py) and
# two written here (a noisy `ml` batch and same-numbers.sh's sensing study), both binaries run
#   BIN run EXP --trials N --threads 2 -q --no-timing -o DIR/NAME.BIN.json --trials-out DIR/NAME.BIN.csv
# (N = 100000 unless --trials; without --trials for experiments whose poses are cases and for
# calibration studies, which keep their own trial count; a run that refuses --trials is rerun
# without it). Where --trials N is passed, the experiment's copy in DIR/exp/ also says
# `trials = N`, so that `BIN trial --from-experiment DIR/exp/NAME.toml --index I` replays any
# trial of the run. Per experiment, the trial-row CSVs are matched by index and must pass:
#   - every start/desired pose identical as text (else the binaries drew different poses);
#   - outcome, converged_at and measurements identical ("agree") for >= 99.9% of the trials;
#   - in agreeing trials, every final_* and first_* offset within 1e-9 mm or deg of the old
#     (absolute; an empty cell must stay empty). The largest |difference| of final_*, first_*
#     and true_* (reported only) and the share of trials within 1e-9 are in the table;
#   - `NEW_BIN check DIR/NAME.new.json --against DIR/NAME.old.json` exits 0 (a statistical
#     comparison when the engine versions differ).
# Every differing trial (with both binaries' replay commands) is listed in DIR/differing.txt,
# the table is in DIR/table.txt. DIR defaults to a fresh mktemp -d, kept and printed. Each
# experiment is compared as soon as it has run, and its trial CSVs are deleted unless --keep-csv
# (at 100000 trials they take about 65 MB per run, some 19 GB for all). An experiment whose
# NAME.result.json is already in DIR is not run again (--out DIR resumes an interrupted run).
# Exit 0 when every experiment passes, 1 otherwise, 2 on bad usage.
#
#   scripts/per-trial-compare.sh [--trials N] [--out DIR] [--keep-csv] OLD_BIN NEW_BIN
set -uo pipefail
usage() {
    echo "usage: $0 [--trials N] [--out DIR] [--keep-csv] OLD_BIN NEW_BIN" >&2
    exit 2
}
trials=100000 out= keep=0
while [ $# -gt 0 ]; do
    case $1 in
        --trials) [ $# -ge 2 ] || usage; trials=$2; shift 2 ;;
        --trials=*) trials=${1#--trials=}; shift ;;
        --out) [ $# -ge 2 ] || usage; out=$2; shift 2 ;;
        --out=*) out=${1#--out=}; shift ;;
        --keep-csv) keep=1; shift ;;
        -h|--help) sed -n '2,/^set -uo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        --) shift; break ;;
        -*) echo "$0: unknown option $1" >&2; usage ;;
        *) break ;;
    esac
done
[ $# -eq 2 ] || usage
[[ $trials =~ ^[1-9][0-9]*$ ]] || { echo "$0: --trials needs a positive integer: $trials" >&2; exit 2; }
abs() { case $1 in /*) echo "$1" ;; */*) echo "$PWD/$1" ;; *) command -v "$1" || echo "$1" ;; esac; }
old=$(abs "$1") new=$(abs "$2")
for b in "$old" "$new"; do
    [ -f "$b" ] && [ -x "$b" ] || { echo "$0: not an executable: $b" >&2; exit 2; }
done
S="$(cd "$(dirname "$0")" && pwd)"
E="$(cd "$S/.." && pwd)/experiments"
if [ -z "$out" ]; then
    out=$(mktemp -d "${TMPDIR:-/tmp}/per-trial-compare.XXXXXX") || exit 2
else
    mkdir -p "$out" || exit 2
fi
d=$(cd "$out" && pwd)
echo "per-trial-compare: output in $d (kept)"
start=$SECONDS

mkdir -p "$d/extra"
cat > "$d/extra/noisy-ml.toml" <<'TOML'
name = "noisy-ml"
seed = 1
[sensing]
psd_noise_um = 0.003
[estimator]
method = "ml"
TOML
# The study of scripts/same-numbers.sh.
cat > "$d/extra/study.toml" <<'TOML'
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

python3 "$S/per_trial_compare.py" expand "$d" "$trials" "$E"/*.toml "$d/extra/noisy-ml.toml" \
    "$d/extra/study.toml" || { echo "$0: could not expand the experiments" >&2; exit 1; }

# run_one NAME EXP USE_TRIALS WHICH BIN
run_one() {
    local n=$1 exp=$2 use=$3 w=$4 bin=$5 rc
    local args=(run "$exp" --threads 2 -q --no-timing -o "$d/$n.$w.json" --trials-out "$d/$n.$w.csv")
    if [ "$use" = 1 ]; then
        "$bin" "${args[@]}" --trials "$trials" 2> "$d/$n.$w.err"
        rc=$?
        if [ $rc -ne 0 ] && grep -q -- '--trials' "$d/$n.$w.err"; then
            echo "  $n: $w binary refused --trials ($(head -c 200 "$d/$n.$w.err" | tr '\n' ' ')); rerun without it"
            echo "$n $w" >> "$d/refused-trials.txt"
            "$bin" "${args[@]}" 2> "$d/$n.$w.err"
            rc=$?
        fi
    else
        "$bin" "${args[@]}" 2> "$d/$n.$w.err"
        rc=$?
    fi
    echo $rc > "$d/$n.$w.rc"
    [ $rc -eq 0 ] || echo "  $n: $w binary failed (rc $rc): $(head -c 300 "$d/$n.$w.err" | tr '\n' ' ')"
}

count=$(wc -l < "$d/manifest.tsv")
k=0
while IFS=$'\t' read -r -u 3 n exp src use pv; do
    k=$((k + 1))
    t0=$SECONDS
    if [ -s "$d/$n.result.json" ]; then
        echo "  [$k/$count] $n: compared before ($n.result.json), not run again"
        continue
    fi
    run_one "$n" "$exp" "$use" old "$old"
    run_one "$n" "$exp" "$use" new "$new"
    if [ "$(cat "$d/$n.old.rc")" = 0 ] && [ "$(cat "$d/$n.new.rc")" = 0 ]; then
        "$new" check "$d/$n.new.json" --against "$d/$n.old.json" > "$d/$n.check.txt" 2>&1
        echo $? > "$d/$n.check.rc"
    else
        echo "not run: a binary failed" > "$d/$n.check.txt"
        echo 2 > "$d/$n.check.rc"
    fi
    if python3 "$S/per_trial_compare.py" one "$d" "$n" "$old" "$new"; then
        v=pass
    else
        v=FAIL
    fi
    # The differing trials are listed in NAME.result.json (and, at the end, differing.txt) with
    # the commands that replay them; the rows themselves (65 MB a run at 10^5 trials) go.
    [ $keep = 1 ] || rm -f "$d/$n.old.csv" "$d/$n.new.csv"
    printf '  [%d/%d] %s%s: %ds, check rc %s, %s\n' "$k" "$count" "$n" "${pv:+ ($pv)}" \
        $((SECONDS - t0)) "$(cat "$d/$n.check.rc")" "$v"
done 3< "$d/manifest.tsv"

echo
python3 "$S/per_trial_compare.py" compare "$d" "$old" "$new"
rc=$?
echo "elapsed: $((SECONDS - start)) s; output in $d"
[ $rc -eq 0 ] && exit 0
exit 1
