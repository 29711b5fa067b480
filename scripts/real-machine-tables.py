#!/usr/bin/env python3
"""Prints the README's "A real machine" tables from the summaries of its three studies.

    scripts/real-machine-tables.py backlash.json hexapod-tolerances.json psd-calibration.json

Each summary is a sweep summary of the experiment of the same name under experiments/ (run with
`losloc run experiments/NAME.toml -o NAME.json`; docs/summaries/ holds them, written by
scripts/update-claims.sh). Every cell carries the claim mark that tests/claims.rs checks. Per point: the share of trials that converged on
their estimate, the mean measurement at convergence, the share of all trials whose *true* offset
(true minus desired pose) is within the tolerance, and the 95th percentile of the true translation
and rotation offsets of the trials that ended with an estimate.
"""
import json
import os
import sys


def rows(path, name, keys):
    s = json.load(open(path))
    for p in s["points"]:
        sm = p["summary"]
        it, t = sm["iterations"], sm["true_offset"]
        e = t["ended_with_estimate"]
        sel = "[" + ",".join(f"{k}={p['values'][k]:g}" for k in keys) + "]"

        def cell(text, expr, fmt):
            # The claim mark that tests/claims.rs checks against the summary of that name in docs/summaries.
            return f"{text}<!--= {name} {sel}.{expr} {fmt} -->"

        yield p["values"], [
            cell(f"{100 * it['convergence_rate']:.1f}%", "iterations.convergence_rate", "%1"),
            cell(f"{it['mean']:.2f}", "iterations.mean", ".2"),
            cell(f"{100 * t['within_tolerance']['share_of_trials']:.1f}%",
                 "true_offset.within_tolerance.share_of_trials", "%1"),
            cell(f"{1000 * e['translation_norm_mm']['p95']:.3f}",
                 "true_offset.ended_with_estimate.translation_norm_mm.p95*1000", ".3"),
            cell(f"{e['rotation_norm_deg']['p95']:.5f}",
                 "true_offset.ended_with_estimate.rotation_norm_deg.p95", ".5"),
        ]


def table(path, keys, heads):
    name = os.path.splitext(os.path.basename(path))[0]
    cols = heads + ["converged", "mean measurement", "truly within tolerance",
                    "true translation p95 [um]", "true rotation p95 [deg]"]
    # Brackets escaped: rustdoc reads the README (src/lib.rs) and would take [um] for a link.
    cols = [c.replace("[", "\\[").replace("]", "\\]") for c in cols]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for values, cells in rows(path, name, keys):
        print("| " + " | ".join([f"{values[k]:g}" for k in keys] + cells) + " |")
    print()


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    backlash, hexapod, psd = sys.argv[1:]
    table(backlash, ["backlash_um"], ["backlash [um]"])
    table(hexapod, ["geometry_sigma_um", "joint_offset_sigma_um"],
          ["joint positions sigma [um]", "encoder zeros sigma [um]"])
    table(psd, ["psd_scale_sigma", "psd_distortion_per_mm2"],
          ["PSD scale sigma", "distortion k [1/mm^2]"])
