"""Bad input raises ValueError with the CLI's message: the key path (or argument) and the value."""

import numpy as np
import pytest

import losloc

BAD = {
    "a negative link": ("name = \"bad\"\n[mechanism]\nlink_mm = -1.0\n", "mechanism.link_mm"),
    "an unknown key": ("name = \"bad\"\n[loop]\ntolerance_nm = 1.0\n", "tolerance_nm"),
    "a wrong type": ("name = \"bad\"\n[actuation]\neta = \"big\"\n", "actuation.eta"),
    "a bad name": ("name = \"has space\"\n", "name"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_experiment_file_gives_the_cli_message(cli, tmp_path, case):
    text, key = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    done = cli("run", path, "-q", "-o", tmp_path / "out.json", check=False)
    assert done.returncode == 2
    assert done.stderr.startswith("Error: ")
    message = done.stderr[len("Error: "):].rstrip("\n")
    assert key in message
    with pytest.raises(ValueError) as err:
        losloc.run(path)
    assert str(err.value) == message
    assert not (tmp_path / "out.json").exists()


def test_a_bad_dict_names_the_key_and_value():
    with pytest.raises(ValueError, match=r"mechanism\.link_mm.*-2"):
        losloc.run({"name": "bad", "mechanism": {"link_mm": -2.0}})
    with pytest.raises(ValueError, match=r"poses\.start_half_width_mm"):
        losloc.run({"name": "bad", "poses": {"start_half_width_mm": "wide"}})
    with pytest.raises(ValueError, match=r"^mechanism: set is not a TOML value"):
        losloc.run({"name": "bad", "mechanism": {1, 2}})


DICT_TYPES = [
    # (the dict, the message: the dict's key path and the Python value given, no TOML line)
    ({"name": "bad", "actuation": {"eta": "abc"}},
     "<dict>: actuation.eta: expected a number or a list of six numbers (one per joint), "
     "got 'abc'"),
    ({"name": "bad", "actuation": {"eta": [0.02, "x", 0.02, 0.02, 0.02, 0.02]}},
     "<dict>: actuation.eta[1]: expected a number, got 'x'"),
    ({"name": "bad", "trials": -5}, "<dict>: trials: expected a non-negative integer, got -5"),
    ({"name": "bad", "trials": 2.5}, "<dict>: trials: expected a non-negative integer, got 2.5"),
    ({"name": "bad", "sensing": {"targets_mm": [[-4, -4], [4, -4], [4, "up"], [-4, 4]]}},
     "<dict>: sensing.targets_mm[2][1]: expected a number, got 'up'"),
    ({"name": "bad", "loop": {"run_all": "yes"}}, "<dict>: loop.run_all: expected a boolean, got 'yes'"),
    ({"name": "bad", "actuation": 3}, "<dict>: actuation: expected a table, got 3"),
]


@pytest.mark.parametrize("experiment,message", DICT_TYPES)
def test_a_dict_of_a_wrong_type_names_its_key_path_and_value(experiment, message):
    with pytest.raises(ValueError) as err:
        losloc.run(experiment)
    assert str(err.value) == message
    assert "line" not in str(err.value)


def test_the_same_wrong_type_in_a_file_names_the_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n[actuation]\neta = "abc"\n')
    with pytest.raises(ValueError, match=r"actuation\.eta: .*\(at line 3, column 7"):
        losloc.run(path)


def test_a_mechanism_key_of_a_wrong_type_names_it():
    with pytest.raises(ValueError) as err:
        losloc.Mechanism("6-UPS", home_height_mm="tall")
    assert str(err.value) == "Mechanism(): mechanism.home_height_mm: expected a number, got 'tall'"


def test_overrides_are_named():
    with pytest.raises(ValueError, match=r"^trials=0"):
        losloc.run(trials=0)
    with pytest.raises(ValueError, match=r"threads=0"):
        losloc.run(trials=10, threads=0)
    with pytest.raises(ValueError, match=r"shard '3/2'"):
        losloc.run(trials=10, shard="3/2")
    with pytest.raises(ValueError, match=r"has a \[sweep\]"):
        losloc.trials("name = 's'\n[sweep]\neta = [0.0, 0.01]\n")


def test_a_missing_file_is_a_file_not_found_error_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.toml") as err:
        losloc.run(tmp_path / "nowhere.toml")
    assert err.value.filename == str(tmp_path / "nowhere.toml")


def test_unknown_mechanism_kinds_name_the_value():
    with pytest.raises(ValueError, match=r"^Mechanism\(\): mechanism\.kind = \"6-UPX\": must be one of"):
        losloc.Mechanism("6-UPX")
    with pytest.raises(ValueError, match=r"^mechanism=\"6-UPX\": must be one of \"3xPPRS\", \"6-UPS\""):
        losloc.trial(desired=[0, 300, 0, 0, 0, 0], mechanism="6-UPX")
    with pytest.raises(ValueError, match=r"mechanism\.joint_limit_mm"):
        losloc.Mechanism(joint_limit_mm=-1.0)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        (dict(eta=-2.0), "eta=-2"),
        (dict(sigma_um=-1.0), "sigma_um=-1"),
        (dict(tolerance_mm=0.0), "tolerance_mm=0"),
        (dict(max_iterations=0), "max_iterations=0"),
        (dict(estimator="best"), "estimator=\"best\""),
        (dict(start_mode="anywhere"), "start_mode=\"anywhere\""),
        (dict(targets="hexagon:3"), "targets"),
        (dict(psd_noise_um=-0.5), "psd_noise_um=-0.5"),
        (dict(targets="square:40"), "targets=square:40"),
    ],
)
def test_bad_trial_arguments_name_the_argument(kwargs, name):
    with pytest.raises(ValueError) as err:
        losloc.trial(desired=[9, 306, -10, -5, 7, -2], **kwargs)
    assert name in str(err.value)


def test_bad_model_input_names_the_argument():
    a = losloc.aim([0, 300, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"^desired_pose: expected 6 numbers .*, got shape \(3,\)$"):
        losloc.aim([0, 300, 0])
    with pytest.raises(ValueError, match=r"^readings: expected \(x, z\) points .*, got shape \(4, 3\)$"):
        losloc.estimate(np.zeros((4, 3)), a)
    with pytest.raises(ValueError, match="readings: 3 readings for 4 rays"):
        losloc.estimate([[0, 0], [1, 1], [2, 2]], a)
    with pytest.raises(ValueError, match="method=\"lsq\""):
        losloc.estimate(a.targets, a, "lsq")
    with pytest.raises(ValueError, match="method=\"ml\": needs a sensor model"):
        losloc.estimate(a.targets, a, "ml")
    with pytest.raises(ValueError, match="noise: unknown key \"psd_sigma\""):
        losloc.estimate(a.targets, a, "ml", {"psd_sigma": 1.0})
    with pytest.raises(ValueError, match=r"sensing\.psd_noise_um"):
        losloc.estimate(a.targets, a, "ml", {"psd_noise_um": -1.0})
    with pytest.raises(losloc.EstimationError):
        losloc.estimate([[9, 9], [-9, 9], [9, -9], [0, 0]], a)
