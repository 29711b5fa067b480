#!/bin/bash
# Standard errors against the spread of identified minus true, over machines 0..N-1 of an
# experiment with tolerances (the same file for the campaign and the fit: the prior is the draws'
# distribution): per group, the mean squared normalized error (identified - true) / std_error of
# the parameters identified alone, and the Kolmogorov-Smirnov distance of the residual
# chi-square p-values from uniform. docs/calibration.md ("Checked") has the numbers.
#   scripts/calibration-consistency.sh BINARY EXPERIMENT.toml MACHINES POSES
# writes c<i>.csv, c<i>.truth.json and cal<i>.json beside the experiment.
set -e
bin=$1; exp=$2; n=$3; poses=$4; dir=$(dirname $exp)
for i in $(seq 0 $((n-1))); do
  $bin campaign $exp --poses $poses --index $i -o $dir/c$i.csv
  $bin calibrate $exp $dir/c$i.csv -o $dir/cal$i.json
done
python3 - "$dir" "$n" <<'PY'
import json, sys, math
d, n = sys.argv[1], int(sys.argv[2])
groups = {}
ps = []
for i in range(n):
    cal = json.load(open(f"{d}/cal{i}.json")); truth = json.load(open(f"{d}/c{i}.truth.json"))
    ps.append(cal["p_value"])
    flat = {}
    m, s = truth["machine"], truth["sensing"]
    for k, v in m.items():
        if k == "joint_offset_um":
            for j, x in enumerate(v): flat[f"machine.joint_offset_um[{j}]"] = x
        elif k in ("base_joints_mm", "platform_joints_mm"):
            for j, pt in enumerate(v):
                for c, x in zip("xyz", pt): flat[f"machine.{k}[{j}].{c}"] = x
        elif k in ("link_mm", "base_radius_mm", "chain_angle_deg"):
            for j, x in enumerate(v): flat[f"machine.{k}[{j}]"] = x
    ax = {3: "xyz", 2: "xz"}
    for k, v in s.items():
        if isinstance(v, list):
            for j, x in enumerate(v): flat[f"sensing.{k}.{ax[len(v)][j]}"] = x
        else: flat[f"sensing.{k}"] = v
    for p in cal["parameters"]:
        if p["std_error"] and p["name"] in flat:
            z = (p["value"] - flat[p["name"]]) / p["std_error"]
            groups.setdefault(p["group"], []).append(z)
for g, zs in groups.items():
    print(f"{g:16s} n={len(zs):4d} mean z^2 = {sum(z*z for z in zs)/len(zs):.3f}")
ps.sort()
ks = max(max(abs((i+1)/n - p), abs(i/n - p)) for i, p in enumerate(ps))
print(f"p-values: n={n} KS D = {ks:.3f} (5% critical ~ {1.36/math.sqrt(n):.3f}); min {ps[0]:.3g} max {ps[-1]:.3g}")
PY
