"""trial() against `losloc trial --json`."""

import json

import pytest

import losloc

TABLE1_DESIRED = [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]

CASES = [
    # (keyword arguments of trial(), the CLI's flags)
    (dict(desired=TABLE1_DESIRED), []),
    (
        dict(start=[1.0, 301.0, 0.5, 1.0, -1.0, 0.5], desired=TABLE1_DESIRED, seed=5,
             eta=-0.01, sigma_um=0.1, iterations=6, start_mode="from-home"),
        ["--start", "1,301,0.5,1,-1,0.5", "--seed", "5", "--eta", "-0.01", "--sigma-um", "0.1",
         "--iterations", "6", "--start-mode", "from-home"],
    ),
    (
        dict(desired=TABLE1_DESIRED, estimator="ml", psd_noise_um=0.01, pointing_noise_urad=0.5,
             readings_per_ray=4, targets="ring:8:5", max_iterations=7, tolerance_mm=0.001,
             tolerance_deg=0.002),
        ["--estimator", "ml", "--psd-noise-um", "0.01", "--pointing-noise-urad", "0.5",
         "--readings-per-ray", "4", "--targets", "ring:8:5", "--max-iterations", "7",
         "--tolerance-mm", "0.001", "--tolerance-deg", "0.002"],
    ),
    (
        dict(desired=TABLE1_DESIRED, estimator="paper-lsq", psd_resolution_um=0.5,
             targets=[[-4, -4], [4, -4], [4, 4], [-4, 4], [0, 3]]),
        ["--estimator", "paper-lsq", "--psd-resolution-um", "0.5",
         "--targets", "list:-4,-4;4,-4;4,4;-4,4;0,3"],
    ),
]


@pytest.mark.parametrize("kwargs,flags", CASES)
def test_trial_equals_the_cli_json(cli, kwargs, flags):
    desired = ",".join(str(v) for v in kwargs["desired"])
    expected = json.loads(cli("trial", "--desired", desired, "--json", *flags).stdout)
    got = losloc.trial(**kwargs)
    assert got == expected
    assert got["iterations"], "a trial reports its measurements"


def test_table1_converges_at_the_third_measurement():
    report = losloc.trial(desired=TABLE1_DESIRED)
    assert report["outcome"] == "converged"
    assert report["converged_at"] == 3


def test_an_unreachable_desired_pose_is_a_value_error_naming_it(cli):
    far = [0.0, 300.0, 200.0, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"desired=\[0\.0, 300\.0, 200\.0"):
        losloc.trial(desired=far)
    assert cli("trial", "--desired", "0,300,200,0,0,0", check=False).returncode == 2
