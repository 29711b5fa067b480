#!/usr/bin/env python3
"""Rewrites a losloc summary of schema 2 (losloc 0.1) in the terms of schema 3 (losloc 0.2), by
value, so that `scripts/same-numbers.sh --old-schema-2` can compare an old binary's summaries
with a new one's: outcome and detail counts from positional slots to names (a hexapod's joint
details from the 3xPPRS's names joint_limit_s1..u3 to its own l1..l6), the echoed mechanism's
`kind` added where schema 2 left it out, and the fields that name the engine (`engine`,
`schema_version`, `experiment_hash`) dropped from both sides by the caller.

    scripts/schema2to3.py IN.json OUT.json
"""
import json
import sys

OUTCOMES = ["converged", "iteration_limit", "joint_limit_exceeded", "fk_failed", "psd_miss",
            "estimation_failed", "correction_unreachable"]
# schema 2's detail slots: the first layout (21), then extra_details (2)
DETAILS = ["fk_not_converged", "fk_singular", "fk_wrong_assembly", "estimation_not_converged",
           "estimation_no_admissible_root", "estimation_singular_system",
           "estimation_systems_disagree", "estimation_ambiguous", "estimation_singular_eq9",
           "estimation_inconsistent", "estimation_non_finite", "joint_limit_s1", "joint_limit_s2",
           "joint_limit_s3", "joint_limit_u1", "joint_limit_u2", "joint_limit_u3",
           "psd_miss_ray1", "psd_miss_ray2", "psd_miss_ray3", "psd_miss_ray4",
           "estimation_no_start", "psd_miss_ray5_or_later"]
PPRS_JOINTS = ["s1", "s2", "s3", "u1", "u2", "u3"]
HEXAPOD_JOINTS = ["l1", "l2", "l3", "l4", "l5", "l6"]


def rename(name, kind):
    if kind == "6-UPS" and name.startswith("joint_limit_"):
        return "joint_limit_" + HEXAPOD_JOINTS[PPRS_JOINTS.index(name[len("joint_limit_"):])]
    return name


def echo(experiment):
    """The echoed experiment with its mechanism's kind (schema 2 left the 3xPPRS's out)."""
    mech = experiment.get("mechanism", {})
    if "kind" not in mech:
        experiment["mechanism"] = {"kind": "3xPPRS", **mech}
    return experiment["mechanism"]["kind"]


def summary(s):
    kind = echo(s["experiment"])
    s["outcome_details"] = {rename(k, kind): v for k, v in s["outcome_details"].items()}
    st = s["state"]
    st["outcomes"] = dict(sorted(zip(OUTCOMES, st["outcomes"])))
    counts = st.pop("details") + st.pop("extra_details", [0, 0])
    st["details"] = dict(sorted((rename(n, kind), c) for n, c in zip(DETAILS, counts) if c))
    return s


def walk(v):
    if isinstance(v, dict):
        if "schema_version" in v and "state" in v:
            return summary(v)
        if "schema_version" in v and "experiment" in v:
            echo(v["experiment"])  # a sweep's base experiment; its points are summaries
        return {k: walk(x) for k, x in v.items()}
    if isinstance(v, list):
        return [walk(x) for x in v]
    return v


if __name__ == "__main__":
    src, dst = sys.argv[1:3]
    with open(src) as f:
        data = json.load(f)
    with open(dst, "w") as f:
        json.dump(walk(data), f)
