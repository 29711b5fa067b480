"""Numbers in as numpy array-likes (np.asarray semantics), out as fresh float64 arrays; shape
errors name the argument and the shape received."""

import numpy as np
import pytest

import losloc

DESIRED = [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]
TRUE_POSE = np.array(DESIRED) + np.array([0.03, -0.02, 0.04, 0.01, -0.02, 0.015])


# A hexapod's datasheet joints (base, platform), (6, 3) each: docs/mechanisms.md's symmetric design.
DATASHEET = [np.array([[r * np.cos(np.radians(a)), r * np.sin(np.radians(a)), 0.0] for a in angles])
             for r, angles in ((150.0, (-10, 10, 110, 130, 230, 250)),
                               (75.0, (-50, 50, 70, 170, 190, 290)))]


class ArrayLike:
    """Not a sequence: only numpy's __array__ protocol."""

    def __init__(self, values):
        self.values = values

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.values, dtype=dtype)


@pytest.mark.parametrize("as_input", [
    list,
    tuple,
    np.array,
    lambda v: np.array(v, dtype=np.float32).astype(np.float64),  # float64 from float32 values
    lambda v: np.array(v)[::-1][::-1],  # a strided view
    lambda v: np.array([v])[0],  # a row of a 2-d array
    ArrayLike,
])
def test_poses_are_array_likes(as_input):
    m = losloc.Mechanism()
    expected = m.ik(np.array(DESIRED))
    assert np.array_equal(m.ik(as_input(DESIRED)), expected)


def test_other_dtypes_cast_as_np_asarray_does():
    m = losloc.Mechanism()
    ints = [0, 300, 0, 0, 0, 0]
    assert np.array_equal(m.ik(np.array(ints, dtype=np.int32)), m.ik([0.0, 300.0, 0, 0, 0, 0]))
    f32 = np.array(DESIRED, dtype=np.float32)
    assert np.array_equal(m.ik(f32), m.ik(f32.astype(np.float64)))


@pytest.mark.parametrize("call,message", [
    (lambda m: m.ik([1, 2, 3]), r"^pose: expected 6 numbers .*shape \(6,\), got shape \(3,\)$"),
    (lambda m: m.ik(np.zeros((2, 3))), r"^pose: expected 6 numbers .*got shape \(2, 3\)$"),
    (lambda m: m.ik(5.0), r"^pose: expected 6 numbers .*got shape \(\)$"),
    (lambda m: m.ik("0,300,0,0,0,0"), r"^pose: expected 6 numbers .*got a string$"),
    (lambda m: m.ik([0, 300, 0, 0, 0, "x"]), r"^pose: expected 6 numbers .*shape \(6,\): could not convert"),
    (lambda m: m.ik([0, 300, 0, 0, 0, np.nan]), r"^pose: NaN is not finite$"),
    (lambda m: m.fk(np.zeros(5)), r"^joints: expected 6 joint values s1, s2, s3, u1, u2, u3 \(mm\), shape \(6,\), got shape \(5,\)$"),
    (lambda m: losloc.Mechanism("6-UPS").within_limits(np.zeros((6, 1))),
     r"^joints: expected 6 joint values l1, l2, l3, l4, l5, l6 \(mm\), shape \(6,\), got shape \(6, 1\)$"),
    (lambda m: losloc.aim(DESIRED, np.zeros((4, 3))), r"^targets: expected \(x, z\) points in mm, shape \(N, 2\), got shape \(4, 3\)$"),
    (lambda m: losloc.aim(DESIRED, [[1, 2], [3]]), r"^targets: expected \(x, z\) points in mm, shape \(N, 2\): setting an array element"),
    (lambda m: losloc.trial(desired=np.zeros(7)), r"^desired: expected 6 numbers .*got shape \(7,\)$"),
])
def test_shape_errors_name_the_argument_and_the_shape(call, message):
    with pytest.raises(ValueError, match=message):
        call(losloc.Mechanism())


def test_readings_and_targets_take_array_likes():
    a = losloc.aim(DESIRED, np.array([[-4, -4], [4, -4], [4, 4], [-4, 4]], dtype=np.int64))
    assert np.array_equal(a.targets, losloc.aim(DESIRED).targets)
    readings = losloc.read(a, TRUE_POSE)
    for given in (readings, readings.tolist(), tuple(map(tuple, readings)), readings.T.copy().T):
        assert np.array_equal(losloc.estimate(given, a), losloc.estimate(readings, a))


def test_outputs_are_fresh_float64_arrays():
    m = losloc.Mechanism("6-UPS")
    a = losloc.aim(DESIRED)
    pose, cov = losloc.estimate(losloc.read(a, TRUE_POSE), a, "ml", {"psd_noise_um": 0.01})
    outputs = {
        "ik": (m.ik(DESIRED), (6,)), "fk": (m.fk(m.ik(DESIRED)), (6,)), "home": (m.home_pose, (6,)),
        "directions": (a.directions, (4, 3)), "lengths": (a.lengths_mm, (4,)),
        "targets": (a.targets, (4, 2)), "read": (losloc.read(a, TRUE_POSE), (4, 2)),
        "pose": (pose, (6,)), "covariance": (cov, (6, 6)),
        "base_joints": (losloc.Mechanism("6-UPS", base_joints_mm=DATASHEET[0],
                                         platform_joints_mm=DATASHEET[1]).geometry["base_joints_mm"], (6, 3)),
    }
    for name, (value, shape) in outputs.items():
        assert isinstance(value, np.ndarray), name
        assert value.dtype == np.float64 and value.shape == shape, name
        assert value.flags.c_contiguous and value.flags.writeable, name
    # Each call gives a new array: writing into one changes nothing the next call returns.
    t = a.targets
    t[:] = 0.0
    assert np.array_equal(a.targets, losloc.aim(DESIRED).targets)
    assert not np.array_equal(a.targets, t)


def test_numpy_values_in_a_dict_experiment_are_read_by_their_dtype():
    plain = losloc.resolve({"name": "np", "trials": 20, "actuation": {"eta": 0.01},
                            "sensing": {"targets_mm": [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]]},
                            "loop": {"run_all": False}})
    numpy = losloc.resolve({"name": "np", "trials": np.int64(20), "actuation": {"eta": np.float64(0.01)},
                            "sensing": {"targets_mm": np.array([[-4, -4], [4, -4], [4, 4], [-4, 4]], dtype=float)},
                            "loop": {"run_all": np.bool_(False)}})
    assert numpy == plain
    with pytest.raises(ValueError, match=r"^sensing\.targets_mm: an array of dtype <U1 is not a TOML value"):
        losloc.resolve({"name": "np", "sensing": {"targets_mm": np.array([["a", "b"]])}})
    with pytest.raises(ValueError, match=r"^trials = 18446744073709551615: out of the range of a TOML integer"):
        losloc.resolve({"name": "np", "trials": np.uint64(2**64 - 1)})
