"""losloc.design: the layout designer of `losloc design`, as a dict with numpy arrays."""

import numpy as np
import pytest

import losloc

SMALL = """
name = "design-small"
seed = 5
[sensing]
psd_noise_um = 0.003
[poses]
source = "random"
start_half_width_mm = 4.0
start_half_width_deg = 3.0
desired_half_width_mm = 3.0
desired_half_width_deg = 2.0
"""


def test_design_returns_the_layout_and_its_bounds_as_arrays():
    d = losloc.design(SMALL, poses=6, starts=2, max_iterations=500, threads=1)
    assert d["targets_mm"].shape == (4, 2)
    assert d["desired_poses"].shape == (6, 6)
    assert d["bound_std_after"].shape == (6, 6)
    assert d["bound_std_before"].shape == (6, 6)
    assert d["seed"] == 5 and d["criterion"] == "a"
    assert d["criterion_value"]["after"] <= d["criterion_value"]["before"]
    np.testing.assert_array_equal(
        d["experiment_targets_mm"], [[-4, -4], [4, -4], [4, 4], [-4, 4]]
    )
    half = d["margin"]["usable_half_size_mm"]
    assert np.all(np.abs(d["targets_mm"]) <= half)
    again = losloc.design(SMALL, poses=6, starts=2, max_iterations=500, threads=2)
    np.testing.assert_array_equal(d["targets_mm"], again["targets_mm"])


def test_bad_input_names_the_keyword():
    with pytest.raises(ValueError, match="criterion='f'"):
        losloc.design(SMALL, criterion="f")
    with pytest.raises(ValueError, match="rays=3"):
        losloc.design(SMALL, rays=3)
    with pytest.raises(ValueError, match="poses=0"):
        losloc.design(SMALL, poses=0)
    with pytest.raises(ValueError, match="sensing.psd_noise_um = 0"):
        losloc.design('name = "exact"\n')
