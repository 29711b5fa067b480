"""campaign() and calibrate() against `losloc campaign` and `losloc calibrate` (docs/calibration.md)."""

import csv
import json
import math

import numpy as np
import pytest

import losloc

from conftest import ROOT

EXPERIMENT = ROOT / "experiments" / "hexapod-campaign.toml"
POSES = 8
# Ten parameters for 8 poses of 4 rays (64 reading coordinates): fast, and every one identified.
FIT = ["joint-offsets", "steering"]
HOLDOUT = 2
COLUMNS = ["pose", *(f"q{k}" for k in range(1, 7)), "ax_rad", "az_rad", "x_mm", "z_mm", "sigma_mm"]


@pytest.fixture(scope="module")
def camp():
    return losloc.campaign(str(EXPERIMENT), POSES)


def bits(a):
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def test_a_campaign_has_the_files_columns_and_its_truth(camp):
    assert camp.poses == POSES and camp.index == 0 and camp.design == "random"
    assert list(camp.columns) == COLUMNS
    n = len(camp)
    assert n == 4 * POSES
    for name, values in camp.columns.items():
        assert values.shape == (n,), name
        assert np.array_equal(getattr(camp, name), values), name
    assert camp.pose.dtype == np.uint64 and camp.x_mm.dtype == np.float64
    assert np.array_equal(np.unique(camp.pose), np.arange(POSES))
    truth = camp.truth
    assert truth["experiment"] == "hexapod-campaign" and truth["trial"] == 0
    assert len(truth["machine"]["joint_offset_um"]) == 6
    assert set(truth) == {"machine", "actuation", "sensing", "experiment", "trial"}


def test_the_file_reads_back_to_the_same_bits_and_is_the_clis(camp, cli, tmp_path):
    path = tmp_path / "c.csv"
    camp.write(path)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert list(rows[0]) == COLUMNS
    for name, values in camp.columns.items():
        back = [float(r[name]) for r in rows]
        if name == "pose":
            assert np.array_equal(np.array(back, dtype=np.uint64), values)
        else:
            assert np.array_equal(bits(back), bits(values)), name
    truth = json.loads((tmp_path / "c.truth.json").read_text())
    assert truth == camp.truth
    # The same bytes as `losloc campaign` writes to the same path.
    mine = path.read_bytes(), (tmp_path / "c.truth.json").read_bytes()
    path.unlink()
    (tmp_path / "c.truth.json").unlink()
    cli("campaign", EXPERIMENT, "--poses", POSES, "-o", path)
    assert (path.read_bytes(), (tmp_path / "c.truth.json").read_bytes()) == mine


def test_path_campaign_and_dict_give_the_clis_report(camp, cli, tmp_path):
    path = tmp_path / "c.csv"
    camp.write(path)
    from_path = losloc.calibrate(EXPERIMENT, str(path), fit=FIT, holdout=HOLDOUT)
    from_campaign = losloc.calibrate(EXPERIMENT, camp, fit=FIT, holdout=HOLDOUT)
    from_dict = losloc.calibrate(EXPERIMENT, camp.columns, fit=",".join(FIT), holdout=HOLDOUT)
    text = from_path.to_json()
    assert from_campaign.to_json() == text and from_dict.to_json() == text
    out = tmp_path / "calibration.json"
    fit = ",".join(FIT)
    done = cli("calibrate", EXPERIMENT, str(path), "--fit", fit, "--holdout", HOLDOUT, "--toml",
               "-o", out)
    assert out.read_text() == text
    assert done.stdout == from_path.toml()
    assert from_campaign.toml() != from_path.toml()  # the first comment names the readings
    assert from_campaign.toml().splitlines()[1:] == from_path.toml().splitlines()[1:]
    report = json.loads(text)
    assert from_path.to_dict() == report
    r = from_path
    assert (r.rank, r.rank_threshold, r.iterations, r.termination, r.dof) == (
        report["rank"], report["rank_threshold"], report["iterations"], report["termination"],
        report["dof"])
    assert (r.chi_square, r.p_value) == (report["chi_square"], report["p_value"])
    assert r.groups == FIT and r.parameter_count == 10 and r.rank == 10
    assert r.unidentifiable == report["unidentifiable"] == []
    assert r.correlations == report["correlations"] and r.holdout == report["holdout"]
    assert r.holdout["poses"] == HOLDOUT
    assert np.array_equal(r.relative_singular_values, report["relative_singular_values"])
    fields = ["name", "group", "unit", "start", "value", "identified", "std_error", "prior_sigma"]
    assert [{k: getattr(p, k) for k in fields} for p in r.parameters] == report["parameters"]


def test_a_noiseless_campaign_finds_the_drawn_joint_offsets():
    # The shipped campaign's machine read without noise, every group fitted from the shipped
    # experiment (its tolerances the prior); the joint offsets are identified alone
    # (docs/calibration.md), and the readings pull them to the truth against the prior.
    noiseless = EXPERIMENT.read_text().replace("psd_noise_um = 0.001", "psd_noise_um = 0.0")
    assert noiseless != EXPERIMENT.read_text()
    camp = losloc.campaign(noiseless, 16, design="d-optimal")
    assert camp.sigma_mm is None and "sigma_mm" not in camp.columns
    truth = camp.truth["machine"]["joint_offset_um"]
    assert all(abs(t) > 1.0 for t in truth), "drawn offsets of the 100 um tolerance"

    def offsets(r):
        assert r.parameter_count == 58 and r.rank == 49 and len(r.unidentifiable) == 9
        out = [p for p in r.parameters if p.group == "joint-offsets"]
        assert [p.name for p in out] == [f"machine.joint_offset_um[{k}]" for k in range(6)]
        assert all(p.identified and p.unit == "um" and p.start == 0.0 for p in out)
        return out

    # Weighed as the experiment's 1 nm sensor: within a standard error of the truth (the prior's
    # pull; there is no noise).
    r = losloc.calibrate(EXPERIMENT, camp)
    assert r.sigma.startswith("the sensor model's 1e-6 mm")
    for p, t in zip(offsets(r), truth):
        assert abs(p.value - t) < p.std_error < 1.0, p.name
    # Weighed as readings good to 1e-9 mm (the dict's sigma_mm): the truth, to 1e-5 um.
    cols = camp.columns
    cols["sigma_mm"] = np.full(len(camp), 1e-9)
    for p, t in zip(offsets(losloc.calibrate(EXPERIMENT, cols)), truth):
        assert p.value == pytest.approx(t, abs=1e-5), p.name


def with_column(camp, name, change):
    cols = camp.columns
    cols[name] = change(cols[name].copy())
    return cols


def test_bad_columns_are_named(camp):
    def bad(readings, match):
        with pytest.raises(ValueError, match=match):
            losloc.calibrate(EXPERIMENT, readings, fit=FIT)

    cols = camp.columns
    del cols["z_mm"]
    bad(cols, r"<dict>: no column `z_mm`")
    bad({**camp.columns, "q7": camp.q1}, r"<dict>: unknown column `q7` \(known: pose, q1, ")
    bad(with_column(camp, "x_mm", lambda v: v[:-1]),
        rf"<dict>: column `x_mm` has {len(camp) - 1} values, column `pose` has {len(camp)}")

    def nan(v):
        v[3] = math.nan
        return v

    bad(with_column(camp, "z_mm", nan), r"<dict>: row 3, column `z_mm`: NaN is not a finite number")
    bad(with_column(camp, "pose", lambda v: v + 0.5), r"row 0, column `pose`: 0.5 is not an integer")
    bad(with_column(camp, "sigma_mm", lambda v: v * 0), r"row 0, column `sigma_mm`: 0 is not > 0")

    def moved(v):
        v[1] += 1e-3
        return v

    bad(with_column(camp, "q2", moved), r"<dict>: row 1, column `q2`: pose 0 has .* on row 0")

    def beyond(v):
        v[camp.pose == 0] = 1e3
        return v

    bad(with_column(camp, "q1", beyond), r"<dict>: row 0, column `q1`: ")
    bad({k: v[:0] for k, v in camp.columns.items()}, r"<dict>: no readings")
    bad({**camp.columns, "x_mm": "abc"}, r"<dict>: column `x_mm`: expected one number per reading")


def test_a_bad_file_gives_the_clis_message(camp, cli, tmp_path):
    path = tmp_path / "c.csv"
    camp.write(path)
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[5].split(",")
    fields[COLUMNS.index("z_mm")] = "NaN"
    lines[5] = ",".join(fields)
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"line 6, column `z_mm`: `NaN` is not a finite number") as e:
        losloc.calibrate(EXPERIMENT, path, fit=FIT)
    done = cli("calibrate", EXPERIMENT, path, "--fit", ",".join(FIT), check=False)
    assert done.returncode == 2 and str(e.value) in done.stderr
    with pytest.raises(FileNotFoundError):
        losloc.calibrate(EXPERIMENT, tmp_path / "missing.csv")


def test_bad_keywords_are_named(camp):
    with pytest.raises(ValueError, match=r"fit: unknown group `lens` \(known: joint-offsets, "):
        losloc.calibrate(EXPERIMENT, camp, fit=["joint-offsets", "lens"])
    with pytest.raises(ValueError, match=r"fit: no group named"):
        losloc.calibrate(EXPERIMENT, camp, fit=[])
    with pytest.raises(ValueError, match=rf"holdout={POSES}: the readings have {POSES} poses"):
        losloc.calibrate(EXPERIMENT, camp, fit=FIT, holdout=POSES)
    with pytest.raises(ValueError, match=rf"<campaign>: {8 * (POSES - 1)} reading coordinates for "
                       r"58 fitted parameters: at least 8 poses of 4 rays are needed"):
        losloc.calibrate(EXPERIMENT, camp, holdout=1)
    with pytest.raises(ValueError, match=r"readings: expected a path to a readings file"):
        losloc.calibrate(EXPERIMENT, 3)
    with pytest.raises(ValueError, match=r"index=1000: the experiment has 1000 trials \(0 to 999\)"):
        losloc.campaign(EXPERIMENT, 2, index=1000)
    with pytest.raises(ValueError, match=r"poses=0: a campaign measures 1 to 100000 poses"):
        losloc.campaign(EXPERIMENT, 0)
    with pytest.raises(ValueError, match=r'design="best": expected "random" or "d-optimal"'):
        losloc.campaign(EXPERIMENT, 2, design="best")
    sweep = EXPERIMENT.read_text() + '\n[sweep]\npsd_noise_um = [0.001, 0.002]\n'
    with pytest.raises(ValueError, match=r"has a \[sweep\] of 2 points; a calibration measures"):
        losloc.calibrate(sweep, camp)
