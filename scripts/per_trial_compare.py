#!/usr/bin/env python3
"""The logic of scripts/per-trial-compare.sh (see its header for what is checked and why).

    per_trial_compare.py expand DIR N EXPERIMENT.toml...
        Writes one experiment file per run into DIR/exp/ (a file with a [sweep] becomes one file
        per point of the Cartesian product of its axes, the [sweep] removed and the point's values
        set as the keys they stand for) and the manifest DIR/manifest.tsv:
        NAME, experiment file written, source file, use --trials (1/0), the point's values.
        Where --trials N will be passed, the copy also says `trials = N`, so that
        `losloc trial --from-experiment COPY --index I` can replay every index of the run.
    per_trial_compare.py one DIR NAME OLD_BIN NEW_BIN
        Compares one experiment as soon as it has run and been checked, into DIR/NAME.result.json
        (exit 0 when it passes, 1 when not), so that the driver can delete passing CSVs.
    per_trial_compare.py compare DIR OLD_BIN NEW_BIN
        Compares DIR/NAME.old.csv with DIR/NAME.new.csv per trial for every manifest row (or takes
        DIR/NAME.result.json where `one` wrote it), reads
        the run and check results (DIR/NAME.{old,new}.rc, DIR/NAME.check.rc), writes
        DIR/differing.txt and DIR/table.txt, prints the table; exit 0 when all pass, else 1.

Python 3.11+ standard library only (tomllib).
"""

import csv
import itertools
import json
import math
import os
import re
import sys
import tomllib

TOL = 1e-9  # mm or deg, absolute, on final_* and first_* of agreeing trials
MIN_AGREE = (999, 1000)  # agreeing trials >= 99.9% of trials
AXES6 = ("x_mm", "y_mm", "z_mm", "gamma_deg", "beta_deg", "alpha_deg")
POSE_COLS = [f"{p}_{a}" for p in ("start", "desired") for a in AXES6]
KEY_COLS = ("outcome", "converged_at", "measurements")
FINAL = [f"final_{a}" for a in AXES6]
FIRST = [f"first_{a}" for a in AXES6]
TRUE = [f"true_{a}" for a in AXES6]

# Sweep axes (src/experiment/spec/sweep.rs), in its expansion order (the last varies fastest):
# axis -> (section, key, kind). Special kinds: "targets" (a square +-h replacing the targets),
# "calibration" (calibration.poses; 0: the [calibration] section removed), "box" (random poses).
SWEEP_AXES = [
    ("estimator", "estimator", "method", "str"),
    ("eta", "actuation", "eta", "float"),
    ("sigma_um", "actuation", "sigma_um", "float"),
    ("tolerance_mm", "loop", "tolerance_mm", "float"),
    ("tolerance_deg", "loop", "tolerance_deg", "float"),
    ("target_half_spacing_mm", "sensing", "targets_mm", "targets"),
    ("psd_noise_um", "sensing", "psd_noise_um", "float"),
    ("pointing_noise_urad", "sensing", "pointing_noise_urad", "float"),
    ("readings_per_ray", "sensing", "readings_per_ray", "int"),
    ("start_half_width_mm", "poses", "start_half_width_mm", "box"),
    ("start_half_width_deg", "poses", "start_half_width_deg", "box"),
    ("geometry_sigma_um", "machine", "geometry_sigma_um", "float"),
    ("joint_offset_sigma_um", "machine", "joint_offset_sigma_um", "float"),
    ("eta_sigma", "actuation", "eta_sigma", "float"),
    ("backlash_um", "actuation", "backlash_um", "float"),
    ("source_offset_sigma_um", "sensing", "source_offset_sigma_um", "float"),
    ("steering_gain_sigma", "sensing", "steering_gain_sigma", "float"),
    ("steering_offset_sigma_urad", "sensing", "steering_offset_sigma_urad", "float"),
    ("psd_offset_sigma_um", "sensing", "psd_offset_sigma_um", "float"),
    ("psd_rotation_sigma_urad", "sensing", "psd_rotation_sigma_urad", "float"),
    ("psd_scale_sigma", "sensing", "psd_scale_sigma", "float"),
    ("psd_distortion_per_mm2", "sensing", "psd_distortion_per_mm2", "float"),
    ("calibration_poses", "calibration", "poses", "calibration"),
]


def die(msg):
    sys.exit(f"per_trial_compare.py: {msg}")


# ---------------------------------------------------------------- TOML text editing
# The copies are edited as text (comments, `1_000_000`, inline tables kept as written) and
# re-parsed to check that every edit says what it should.

HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.-]+)\s*\]\s*(#.*)?$")


def value_end(lines, i):
    """Index one past the last line of the key/value starting at line i (brackets balanced)."""
    depth = 0
    j = i
    first = True
    while j < len(lines):
        s = lines[j]
        if first:
            s = s.split("=", 1)[1]
            first = False
        quote = None
        k = 0
        while k < len(s):
            c = s[k]
            if quote:
                if c == "\\" and quote == '"':
                    k += 1
                elif c == quote:
                    quote = None
            elif c in "\"'":
                quote = c
            elif c == "#":
                break
            elif c in "[{":
                depth += 1
            elif c in "]}":
                depth -= 1
            k += 1
        j += 1
        if depth <= 0:
            return j
    die("unbalanced brackets in a TOML value")


def sections(lines):
    """[(section or None, start, end)]: the top level, then every [header] up to the next."""
    heads = [(i, HEADER.match(l).group(1)) for i, l in enumerate(lines) if HEADER.match(l)]
    out = [(None, 0, heads[0][0] if heads else len(lines))]
    for n, (i, name) in enumerate(heads):
        out.append((name, i, heads[n + 1][0] if n + 1 < len(heads) else len(lines)))
    return out


def find_section(lines, section):
    for name, s, e in sections(lines):
        if name == section:
            return s, e
    return None


def find_key(lines, section, key):
    span = find_section(lines, section)
    if span is None:
        return None
    s, e = span
    pat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for i in range(s if section is None else s + 1, e):
        if pat.match(lines[i]):
            return i, value_end(lines, i)
    return None


def remove_section(lines, section):
    span = find_section(lines, section)
    if span is None:
        return lines
    return lines[: span[0]] + lines[span[1]:]


def remove_key(lines, section, key):
    span = find_key(lines, section, key)
    if span is None:
        return lines
    return lines[: span[0]] + lines[span[1]:]


def set_key(lines, section, key, text):
    line = f"{key} = {text}"
    span = find_key(lines, section, key)
    if span is not None:
        return lines[: span[0]] + [line] + lines[span[1]:]
    sec = find_section(lines, section)
    if sec is None:
        return lines + ["", f"[{section}]", line]
    at = sec[0] if section is None else sec[0] + 1
    if section is None:  # after the leading comments, before the first header
        at = sec[1]
        while at > 0 and not lines[at - 1].strip():
            at -= 1
    return lines[:at] + [line] + lines[at:]


def toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            die(f"non-finite sweep value {v}")
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    die(f"cannot write {v!r} as TOML")


def get(doc, section, key):
    t = doc if section is None else doc.get(section, {})
    return t.get(key) if isinstance(t, dict) else None


# ---------------------------------------------------------------- expand


def is_calibration_study(doc):
    cal = doc.get("calibration")
    # A [calibration] section without `poses` has the engine's default, which is > 0.
    return isinstance(cal, dict) and cal.get("poses", 1) > 0


def is_cases(doc):
    return get(doc, "poses", "source") == "cases"


def expand_file(path):
    """[(suffix, lines, {axis: value}, expected [(section, key, value)])] for one file."""
    text = open(path, encoding="utf-8").read()
    doc = tomllib.loads(text)
    lines = text.splitlines()
    sweep = doc.get("sweep")
    if sweep is None:
        return doc, [("", lines, {}, [])]
    known = {a[0]: a for a in SWEEP_AXES}
    for axis in sweep:
        if axis not in known:
            die(f"{path}: sweep axis `{axis}` cannot be mapped to an experiment key "
                f"(known: {', '.join(known)})")
    axes = [a for a in SWEEP_AXES if a[0] in sweep]
    if not axes:
        die(f"{path}: [sweep] lists no axis")
    base = remove_section(lines, "sweep")
    points = []
    for n, values in enumerate(itertools.product(*(sweep[a[0]] for a in axes))):
        out = list(base)
        expect = []
        for (axis, section, key, kind), v in zip(axes, values):
            if kind == "str":
                if not isinstance(v, str):
                    die(f"{path}: sweep.{axis} value {v!r} is not a name")
                out = set_key(out, section, key, toml_value(v))
                expect.append((section, key, v))
            elif kind == "targets":
                h = float(v)
                sq = [[-h, -h], [h, -h], [h, h], [-h, h]]
                out = remove_key(out, "sensing", "targets")
                out = set_key(out, section, key, toml_value(sq))
                expect.append((section, key, sq))
            elif kind == "calibration":
                p = int(v)
                if p != v:
                    die(f"{path}: sweep.{axis} value {v!r} is not an integer")
                if p == 0:
                    out = remove_section(out, "calibration")
                    expect.append(("calibration", None, None))
                else:
                    out = set_key(out, section, key, str(p))
                    expect.append((section, key, p))
            elif kind == "int":
                p = int(v)
                if p != v:
                    die(f"{path}: sweep.{axis} value {v!r} is not an integer")
                out = set_key(out, section, key, str(p))
                expect.append((section, key, p))
            else:  # float, box
                if kind == "box" and is_cases(doc):
                    die(f"{path}: sweep.{axis} needs random poses")
                out = set_key(out, section, key, toml_value(float(v)))
                expect.append((section, key, float(v)))
        points.append((f".p{n:02d}", out, {a[0]: v for a, v in zip(axes, values)}, expect))
    return doc, points


def cmd_expand(d, n, files):
    n = int(n)
    os.makedirs(os.path.join(d, "exp"), exist_ok=True)
    rows = []
    for path in files:
        stem = os.path.splitext(os.path.basename(path))[0]
        _, points = expand_file(path)
        for suffix, lines, values, expect in points:
            name = stem + suffix
            doc = tomllib.loads("\n".join(lines) + "\n")
            if "sweep" in doc:
                die(f"{path}: the [sweep] of point {name} was not removed")
            for section, key, v in expect:
                if key is None:
                    if section in doc:
                        die(f"{path}: [{section}] of point {name} was not removed")
                elif get(doc, section, key) != v:
                    die(f"{path}: point {name}: {section}.{key} is "
                        f"{get(doc, section, key)!r}, not {v!r}")
            use_trials = not is_cases(doc) and not is_calibration_study(doc)
            if use_trials:
                lines = set_key(lines, None, "trials", str(n))
                if tomllib.loads("\n".join(lines) + "\n").get("trials") != n:
                    die(f"{path}: could not set trials = {n} in {name}")
            out = os.path.join(d, "exp", name + ".toml")
            with open(out, "w", encoding="utf-8") as f:
                head = f"# {name}: written by scripts/per-trial-compare.sh from {path}"
                if values:
                    head += "\n# sweep point: " + ", ".join(f"{k} = {v}" for k, v in values.items())
                f.write(head + "\n" + "\n".join(lines) + "\n")
            pv = ", ".join(f"{k}={v}" for k, v in values.items())
            rows.append((name, out, path, "1" if use_trials else "0", pv))
    with open(os.path.join(d, "manifest.tsv"), "w", encoding="utf-8") as f:
        for r in rows:
            f.write("\t".join(r) + "\n")


# ---------------------------------------------------------------- compare


def num(s):
    return float(s)


def absdiff(a, b):
    """|a - b| of two CSV cells; None when both empty; inf when only one is, or one is NaN."""
    if a == "" and b == "":
        return None
    if a == "" or b == "":
        return math.inf
    x, y = num(a), num(b)
    if math.isnan(x) and math.isnan(y):
        return 0.0
    d = abs(x - y)
    return math.inf if math.isnan(d) else d


def read_rows(path):
    """(header, {index: the row's line}); lines are split into cells only where they differ."""
    with open(path, newline="", encoding="utf-8") as f:
        lines = f.read().splitlines()
    header = next(csv.reader(lines[:1]), [])
    return header, {l.split(",", 1)[0]: l for l in lines[1:] if l}


def cells(line):
    return next(csv.reader([line]))


def read_rc(path):
    try:
        return int(open(path).read().strip())
    except (OSError, ValueError):
        return None


def fmt(x):
    if x is None:
        return "-"
    if x == math.inf:
        return "inf"
    return f"{x:.1e}"


def compare_one(d, name, exp, src, old_bin, new_bin, diffs):
    """One experiment's result dict; appends its differing trials' lines to diffs."""
    res = {"name": name, "trials": 0, "agree": 0, "within": 0, "final": None, "first": None,
           "true": None, "errors": [], "ndiff": 0}
    for w in ("old", "new"):
        rc = read_rc(os.path.join(d, f"{name}.{w}.rc"))
        if rc != 0:
            res["errors"].append(f"{w} run failed (rc {rc}, see {name}.{w}.err)")
    crc = read_rc(os.path.join(d, f"{name}.check.rc"))
    res["check"] = {0: "agree", 1: "REGRESSION"}.get(crc, f"error({crc})")
    if crc != 0:
        res["errors"].append(f"check: {res['check']} (see {name}.check.txt)")
    if any("run failed" in e for e in res["errors"]):
        return res
    hold, old = read_rows(os.path.join(d, f"{name}.old.csv"))
    hnew, new = read_rows(os.path.join(d, f"{name}.new.csv"))
    need = ["index"] + POSE_COLS + list(KEY_COLS) + FINAL + FIRST + TRUE
    for h, w in ((hold, "old"), (hnew, "new")):
        miss = [c for c in need if c not in h]
        if miss:
            res["errors"].append(f"{w} CSV lacks columns {', '.join(miss)}")
    if res["errors"] and any("lacks" in e for e in res["errors"]):
        return res
    if set(old) != set(new):
        only_o = sorted(set(old) - set(new), key=int)
        only_n = sorted(set(new) - set(old), key=int)
        res["errors"].append(f"trial indices differ: {len(only_o)} only old "
                             f"{only_o[:5]}, {len(only_n)} only new {only_n[:5]}")
    idx = sorted(set(old) & set(new), key=int)
    res["trials"] = len(idx)
    maxes = {"final": 0.0, "first": 0.0, "true": 0.0}
    pose_bad = 0
    replay = (f"{old_bin} trial --from-experiment {exp} --index {{i}}  |  "
              f"{new_bin} trial --from-experiment {exp} --index {{i}}")
    # Column positions in each file (the two headers may order the columns differently).
    po, pn = ([h.index(c) for c in cols] for h, cols in ((hold, need), (hnew, need)))
    npose = len(POSE_COLS)
    kk = slice(1 + npose, 1 + npose + len(KEY_COLS))  # positions in `need`
    groups = [("final", 1 + npose + 3, FINAL), ("first", 1 + npose + 9, FIRST),
              ("true", 1 + npose + 15, TRUE)]
    same_header = hold == hnew

    def pick(line, pos):
        c = cells(line) if '"' in line else line.split(",")
        c += [""] * (max(pos) + 1 - len(c))
        return [c[k] for k in pos]

    for i in idx:
        ro, rn = old[i], new[i]
        if same_header and ro == rn:  # identical text: agrees, differences 0
            res["agree"] += 1
            res["within"] += 1
            continue
        o, n = pick(ro, po), pick(rn, pn)
        if o[1:1 + npose] != n[1:1 + npose]:
            pose_bad += 1
            diffs.append(f"{src}\t{exp}\tindex {i}\tDIFFERENT POSES drawn "
                         f"(old start/desired differ from new)\t{replay.format(i=i)}")
            res["ndiff"] += 1
            continue
        agree = o[kk] == n[kk]
        worst = 0.0
        if agree:
            res["agree"] += 1
            for group, at, cols in groups:
                m = maxes[group]
                for k in range(at, at + len(cols)):
                    if o[k] == n[k]:
                        continue
                    x = absdiff(o[k], n[k])
                    if x is not None:
                        m = max(m, x)
                        if group != "true":
                            worst = max(worst, x)
                maxes[group] = m
        if agree and worst <= TOL:
            res["within"] += 1
        else:
            res["ndiff"] += 1
            why = ("outcome/convergence differs" if not agree else
                   f"offset differs by {fmt(worst)}"
                   + (" (an empty cell on one side)" if worst == math.inf else ""))
            kv = lambda r: "/".join(x or "-" for x in r[kk])
            diffs.append(f"{src}\t{exp}\tindex {i}\t{why}\told {kv(o)}\tnew {kv(n)}"
                         f"\t{replay.format(i=i)}")
    if pose_bad:
        res["errors"].append(f"{pose_bad} trials drew different start/desired poses")
    if res["trials"]:
        res.update(maxes)
    return res


def manifest_rows(d):
    return [l.rstrip("\n").split("\t") + [""] * 4
            for l in open(os.path.join(d, "manifest.tsv")) if l.strip()]


def verdict(r):
    """Pass: no error, outcome and convergence identical in >= 99.9% of the trials, and every
    agreeing trial's final and first offsets within TOL (the issue's criterion, as written)."""
    t, a = r["trials"], r["agree"]
    return (not r["errors"] and t > 0 and a * MIN_AGREE[1] >= MIN_AGREE[0] * t
            and r["final"] is not None and r["final"] <= TOL and r["first"] <= TOL)


def cmd_one(d, name, old_bin, new_bin):
    """Compares one experiment (after its runs and check), writes DIR/NAME.result.json; exit 0
    when it passes, 1 when not (the driver then keeps its CSVs)."""
    row = next((r for r in manifest_rows(d) if r[0] == name), None)
    if row is None:
        die(f"{name} is not in {d}/manifest.tsv")
    diffs = []
    r = compare_one(d, name, row[1], row[2], old_bin, new_bin, diffs)
    r["diffs"] = diffs
    with open(os.path.join(d, f"{name}.result.json"), "w", encoding="utf-8") as f:
        json.dump(r, f)
    return 0 if verdict(r) else 1


def cmd_compare(d, old_bin, new_bin):
    manifest = manifest_rows(d)
    diffs = []
    results = []
    for name, exp, src, _, pv, *_ in manifest:
        before = len(diffs)
        saved = os.path.join(d, f"{name}.result.json")
        if os.path.exists(saved):  # compared as it ran (its CSVs may be gone)
            r = json.load(open(saved, encoding="utf-8"))
            diffs.extend(r.pop("diffs"))
            r["errors"] = list(r["errors"])
        else:
            r = compare_one(d, name, exp, src, old_bin, new_bin, diffs)
        r["point"] = pv
        if len(diffs) > before:
            head = f"## {name} ({src}{'; ' + pv if pv else ''}): {len(diffs) - before} differing"
            diffs.insert(before, head)
        t, a = r["trials"], r["agree"]
        ok = verdict(r)
        if t == 0 and not r["errors"]:
            r["errors"].append("no trials")
        if t and a * MIN_AGREE[1] < MIN_AGREE[0] * t:
            r["errors"].append(f"only {a}/{t} trials agree (< 99.9%)")
        if r["final"] is not None and max(r["final"], r["first"]) > TOL:
            r["errors"].append(f"offsets of agreeing trials differ by up to "
                               f"{fmt(max(r['final'], r['first']))} (> {TOL:g}); "
                               f"{r.get('within', 0)}/{t} trials agree with offsets within {TOL:g}")
        r["ok"] = ok
        results.append(r)
    with open(os.path.join(d, "differing.txt"), "w", encoding="utf-8") as f:
        f.write("# Differing trials: outcome/converged_at/measurements differ, or an offset "
                f"(final_*, first_*) of an agreeing trial moves by more than {TOL:g}.\n"
                "# source file, experiment run, index, why, old and new "
                "outcome/converged_at/measurements, replay (old | new)\n")
        for l in diffs:
            f.write(l + "\n")
    w = max([len("experiment")] + [len(r["name"]) for r in results])
    head = (f"{'experiment':<{w}} {'trials':>7} {'agree%':>8} {'within%':>8} {'final':>8} {'first':>8} "
            f"{'true':>8} {'differ':>6} {'check':>10}  verdict")
    out = [head, "-" * len(head)]
    for r in results:
        t = r["trials"]
        pct = f"{100.0 * r['agree'] / t:.3f}" if t else "-"
        wpct = f"{100.0 * r.get('within', 0) / t:.3f}" if t else "-"
        out.append(f"{r['name']:<{w}} {t:>7} {pct:>8} {wpct:>8} {fmt(r['final']):>8} {fmt(r['first']):>8} "
                   f"{fmt(r['true']):>8} {r['ndiff']:>6} {r['check']:>10}  "
                   f"{'pass' if r['ok'] else 'FAIL'}")
    bad = [r for r in results if not r["ok"]]
    out.append("")
    out.append("(agree%: outcome, converged_at and measurements identical, >= 99.9% required; "
               f"within%: agreeing with every final_* and first_* offset within {TOL:g} as well, "
               "required of every agreeing trial; "
               "final, first, true: largest |old - new| of the agreeing trials' offsets, mm or "
               "deg; true is reported, not a criterion)")
    for r in bad:
        out.append(f"FAIL {r['name']}{' (' + r['point'] + ')' if r['point'] else ''}: "
                   + "; ".join(r["errors"]))
    out.append(f"all: {len(results) - len(bad)}/{len(results)} experiments pass; differing "
               f"trials: {sum(r['ndiff'] for r in results)} (listed in {d}/differing.txt)")
    text = "\n".join(out)
    open(os.path.join(d, "table.txt"), "w", encoding="utf-8").write(text + "\n")
    print(text)
    shown = [l for l in diffs if not l.startswith("##")][:10]
    if shown:
        print("first differing trials:")
        for l in shown:
            print("  " + l)
    return 0 if not bad else 1


def main(argv):
    if len(argv) >= 4 and argv[1] == "expand":
        cmd_expand(argv[2], argv[3], argv[4:])
        return 0
    if len(argv) == 6 and argv[1] == "one":
        return cmd_one(argv[2], argv[3], argv[4], argv[5])
    if len(argv) == 5 and argv[1] == "compare":
        return cmd_compare(argv[2], argv[3], argv[4])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
