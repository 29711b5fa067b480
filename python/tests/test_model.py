"""Mechanism, aim, read and estimate: the model pieces a lab drives its hardware with."""

import numpy as np
import pytest

import losloc

TABLE1_DESIRED = np.array([9.0, 306.0, -10.0, -5.0, 7.0, -2.0])
POSES = [
    np.array([0.0, 300.0, 0.0, 0.0, 0.0, 0.0]),
    TABLE1_DESIRED,
    np.array([-3.0, 298.0, 2.5, 2.0, -3.0, 4.0]),
    np.array([5.0, 303.0, 4.0, -6.0, 1.0, -3.0]),
]
# The true pose a move lands on: the desired pose off by tens of micrometres and millidegrees.
MISS = np.array([0.03, -0.02, 0.04, 0.01, -0.02, 0.015])


def test_home_has_zero_joints_and_fk_inverts_ik():
    m = losloc.Mechanism("3xPPRS")
    assert np.allclose(m.ik(m.home_pose), 0.0, atol=1e-9)
    for p in POSES:
        q = m.ik(p)
        assert q.shape == (6,) and m.within_limits(q)
        assert np.max(np.abs(m.fk(q, guess=p) - p)) < 1e-9
        assert np.max(np.abs(m.fk(q) - p)) < 1e-9


def test_a_mechanism_of_another_geometry_differs():
    paper = losloc.Mechanism()
    longer = losloc.Mechanism("3xPPRS", link_mm=170.0)
    assert longer.geometry["link_mm"] == 170.0
    assert paper.geometry["link_mm"] == 164.0
    assert not np.allclose(paper.ik(TABLE1_DESIRED), longer.ik(TABLE1_DESIRED))
    q = longer.ik(TABLE1_DESIRED)
    assert np.max(np.abs(longer.fk(q) - TABLE1_DESIRED)) < 1e-9


def test_readings_at_the_desired_pose_are_the_targets():
    for p in POSES:
        a = losloc.aim(p)
        assert len(a) == 4
        assert np.allclose(np.linalg.norm(a.directions, axis=1), 1.0)
        assert np.allclose(losloc.read(a, p), a.targets, atol=1e-9)


@pytest.mark.parametrize("method", ["paper", "paper-lsq"])
@pytest.mark.parametrize("targets", [None, "ring:8:5"])
def test_estimate_on_exact_readings_returns_the_true_pose(method, targets):
    for desired in POSES:
        a = losloc.aim(desired, targets)
        true_pose = desired + MISS
        pose = losloc.estimate(losloc.read(a, true_pose), a, method)
        assert pose.shape == (6,)
        assert np.max(np.abs(pose - true_pose)) < 1e-8, (desired, pose - true_pose)


def test_ml_returns_the_true_pose_and_the_cramer_rao_covariance():
    noise = {"psd_noise_um": 0.01, "pointing_noise_urad": 0.5}
    report = losloc.trial(desired=TABLE1_DESIRED.tolist(), estimator="ml", psd_noise_um=0.01,
                          pointing_noise_urad=0.5)
    first = report["iterations"][0]
    true_pose = np.array(first["true_pose"])
    a = losloc.aim(TABLE1_DESIRED)
    pose, cov = losloc.estimate(losloc.read(a, true_pose), a, "ml", noise)
    assert np.max(np.abs(pose - true_pose)) < 1e-8
    assert cov.shape == (6, 6)
    assert np.allclose(cov, cov.T, rtol=1e-12, atol=0)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # The trial reports the same bound at the true pose; the estimate is within 1e-8 of it.
    assert np.allclose(np.sqrt(np.diag(cov)), first["crlb_std"], rtol=1e-6, atol=0)


def test_noisy_readings_need_the_noise_they_carry():
    noise = {"psd_noise_um": 1.0}
    a = losloc.aim(TABLE1_DESIRED)
    true_pose = TABLE1_DESIRED + MISS
    rng = np.random.default_rng(3)
    readings = losloc.read(a, true_pose) + rng.normal(0.0, 1e-3, size=(4, 2))
    for method in ("paper", "paper-lsq"):
        # Told the readings are exact, the paper's estimator rejects micrometre-noisy ones ...
        with pytest.raises(losloc.EstimationError, match="no root of Eq. 6 shares"):
            losloc.estimate(readings, a, method)
        # ... and told their noise, it returns a pose (its consistency tests widen to gross-error
        # checks) whose x and z are within 10 um of the truth (these seeded readings give 2-4 um;
        # y and the angles are far less well determined by four close rays).
        pose = losloc.estimate(readings, a, method, noise)
        assert np.all(np.isfinite(pose))
        assert np.max(np.abs((pose - true_pose)[[0, 2]])) < 0.01
    pose, cov = losloc.estimate(readings, a, "ml", noise)
    assert np.all(np.abs(pose - true_pose) < 6 * np.sqrt(np.diag(cov)))
