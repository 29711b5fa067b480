"""run() and trials() against `losloc run` (its summary and its --trials-out CSV)."""

import csv
import json
import math

import numpy as np
import pytest

import losloc

from conftest import ROOT

SMALL = """
name = "py-small"
seed = 7
trials = 300

[poses]
source = "random"
"""

SWEEP = """
name = "py-sweep"
seed = 11
trials = 60

[sweep]
psd_noise_um = [0.0, 0.01]
estimator = ["paper", "ml"]
"""


def without_timing(summary: dict) -> dict:
    out = dict(summary)
    assert "timing" in out
    out.pop("timing")
    return out


def cli_summary(cli, tmp_path, experiment, *flags):
    out = tmp_path / "cli.json"
    cli("run", experiment, "-q", "-o", out, *flags)
    return json.loads(out.read_text())


@pytest.fixture
def small_file(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def same_structure(got, expected, at="summary"):
    """Equal as json.loads gives them, and alike in every type and key order (an int is not a
    float, a list not a tuple)."""
    assert type(got) is type(expected), (at, type(got), type(expected))
    if isinstance(expected, dict):
        assert list(got) == list(expected), at
        for k in expected:
            same_structure(got[k], expected[k], f"{at}.{k}")
    elif isinstance(expected, list):
        assert len(got) == len(expected), at
        for i, (g, e) in enumerate(zip(got, expected)):
            same_structure(g, e, f"{at}[{i}]")
    else:
        assert got == expected, (at, got, expected)


def test_run_equals_the_cli_summary_outside_timing(cli, tmp_path, small_file):
    expected = without_timing(cli_summary(cli, tmp_path, small_file))
    assert expected["trials"] == 300
    got = losloc.run(small_file)
    assert without_timing(got) == expected
    same_structure(without_timing(got), expected)
    assert got["timing"]["threads"] >= 1
    assert list(got["timing"]) == list(cli_summary(cli, tmp_path, small_file)["timing"])


def test_path_text_and_dict_give_the_same_summary(small_file):
    tomllib = pytest.importorskip("tomllib")
    by_path = without_timing(losloc.run(str(small_file)))
    by_text = without_timing(losloc.run(SMALL))
    by_dict = without_timing(losloc.run(tomllib.loads(SMALL)))
    assert by_text["experiment"] == by_path["experiment"]
    assert by_text == by_path
    assert by_dict == by_path


def test_overrides_threads_and_shards_match_the_cli(cli, tmp_path, small_file):
    flags = ("--trials", 1500, "--seed", 99, "--shard", "1/2", "--threads", 1)
    expected = without_timing(cli_summary(cli, tmp_path, small_file, *flags))
    assert expected["trial_range"] == {"start": 1024, "end": 1500}
    for threads in (1, 2):
        got = losloc.run(small_file, trials=1500, seed=99, shard=(1, 2), threads=threads)
        assert without_timing(got) == expected
    got = losloc.run(small_file, trials=1500, seed=99, shard="1/2")
    assert got["timing"]["facts"]["shard"] == "1/2"


def test_a_sweep_equals_the_cli_sweep(cli, tmp_path):
    p = tmp_path / "sweep.toml"
    p.write_text(SWEEP)
    expected = without_timing(cli_summary(cli, tmp_path, p))
    got = without_timing(losloc.run(p))
    assert len(got["points"]) == 4
    assert got == expected
    same_structure(got, expected)


def test_resolve_equals_the_summarys_experiment(small_file):
    summary = losloc.run(small_file)
    resolved = losloc.resolve(small_file)
    same_structure(resolved, summary["experiment"])


def test_output_holds_the_returned_summary(tmp_path, small_file):
    out = tmp_path / "out.json"
    got = losloc.run(small_file, output=out)
    assert json.loads(out.read_text()) == got


def parse_csv_column(rows, name):
    values = [r[name] for r in rows]
    if name == "outcome":
        return np.array(values, dtype=str)
    if name in ("index", "measurements"):
        return np.array([int(v) for v in values], dtype=np.uint64)
    return np.array([float(v) if v != "" else math.nan for v in values])


def test_trials_columns_equal_the_csv(cli, tmp_path, small_file):
    csv_path = tmp_path / "rows.csv"
    cli("run", small_file, "-q", "-o", tmp_path / "s.json", "--trials-out", csv_path)
    with open(csv_path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames
        rows = list(reader)
    assert len(rows) == 300
    cols = losloc.trials(small_file)
    assert list(cols) == header
    for name in header:
        expected = parse_csv_column(rows, name)
        got = cols[name]
        assert got.shape == (300,), name
        assert got.dtype.kind == expected.dtype.kind, name
        if expected.dtype.kind == "f":
            assert np.array_equal(got, expected, equal_nan=True), name
        else:
            assert np.array_equal(got, expected), name
    # Some rows converge and some do not, so both the numbers and the empty cells (NaN) of
    # converged_at and final_* are compared above.
    assert "converged" in set(cols["outcome"])
    assert np.isnan(cols["converged_at"]).any() and np.isnan(cols["final_x_mm"]).any()


def test_trials_of_a_shard_are_its_rows(small_file):
    whole = losloc.trials(small_file, trials=2100)
    part = losloc.trials(small_file, trials=2100, shard="2/3")
    assert part["index"][0] == 2048 and len(part["index"]) == 52
    for name, col in part.items():
        expected = whole[name][2048:]
        if col.dtype.kind == "f":
            assert np.array_equal(col, expected, equal_nan=True), name
        else:
            assert np.array_equal(col, expected), name


def test_the_default_experiment_is_the_embedded_one():
    resolved = losloc.resolve()
    assert resolved["name"] == "default"
    assert resolved == losloc.resolve(ROOT / "experiments" / "default.toml")


MAPPED = SMALL + """
[map]
axes = ["x", "gamma"]
bins = [4, 3]
"""


def test_a_map_comes_as_numpy_grids_equal_to_the_cli_json(cli, tmp_path):
    exp = tmp_path / "mapped.toml"
    exp.write_text(MAPPED)
    summary = losloc.run(str(exp), threads=1)
    (m,) = summary["maps"]
    assert m["axes"] == ["x_mm", "gamma_deg"]
    assert m["trials"].dtype == np.uint64 and m["trials"].shape == (4, 3)
    assert int(m["trials"].sum()) == summary["trials"] == 300
    assert m["outcomes"]["converged"].dtype == np.uint64
    rate = m["convergence_rate"]
    assert rate.dtype == np.float64 and rate.shape == (4, 3)
    assert m["final_offset"]["x_mm"]["rms"].shape == (4, 3)
    assert [e.shape for e in m["edges"]] == [(5,), (4,)]
    # The same numbers as the CLI's JSON (null there is NaN here).
    out = tmp_path / "mapped.json"
    cli("run", str(exp), "-q", "--threads", "1", "-o", str(out))
    want = json.loads(out.read_text())["maps"][0]
    assert m["trials"].tolist() == want["trials"]
    got = [[None if math.isnan(v) else v for v in row] for row in rate.tolist()]
    assert got == want["convergence_rate"]
    assert m["state"] == want["state"]
