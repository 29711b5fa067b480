"""The 6-UPS hexapod from Python: Mechanism("6-UPS", ...), its IK/FK against docs/mechanisms.md's
formulas, its errors against the CLI's, and aim/read/estimate, trial() and run() with it."""

import json
import math

import numpy as np
import pytest

import losloc

from conftest import ROOT

HOME = np.array([0.0, 300.0, 0.0, 0.0, 0.0, 0.0])
TABLE1_DESIRED = np.array([9.0, 306.0, -10.0, -5.0, 7.0, -2.0])
POSES = [
    HOME,
    TABLE1_DESIRED,
    np.array([-3.0, 298.0, 2.5, 2.0, -3.0, 4.0]),
    np.array([12.0, 310.0, -14.0, 9.0, -8.0, 6.0]),
]
MISS = np.array([0.03, -0.02, 0.04, 0.01, -0.02, 0.015])


def rotation(gamma, beta, alpha):
    """R = Rz(alpha) Ry(beta) Rx(gamma), angles in degrees."""
    g, b, a = np.radians([gamma, beta, alpha])
    rx = np.array([[1, 0, 0], [0, math.cos(g), -math.sin(g)], [0, math.sin(g), math.cos(g)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    return rz @ ry @ rx


def symmetric_datasheet(rb=150.0, rp=75.0, bb=10.0, bp=10.0):
    """docs/mechanisms.md's symmetric design as datasheet points (base frame, platform frame): base
    (Rb cos theta_i, Rb sin theta_i, 0), platform (Rp cos psi_i, Rp sin psi_i, 0). (math's sin and
    cos are the C library's, as the engine's are: the points come out bit for bit the same.)"""
    theta = [-bb, bb, 120 - bb, 120 + bb, 240 - bb, 240 + bb]
    psi = [-60 + bp, 60 - bp, 60 + bp, 180 - bp, 180 + bp, 300 - bp]

    def on_circle(r, deg):
        rad = math.radians(deg)
        return [r * math.cos(rad), r * math.sin(rad), 0.0]

    base = np.array([on_circle(rb, t) for t in theta])
    platform = np.array([on_circle(rp, p) for p in psi])
    return base, platform


def leg_lengths(pose, base, platform, d=300.0, h=180.0):
    """docs/mechanisms.md's leg lengths of datasheet joints: base (a, D + H - c, b) in the world,
    platform (a, -c, b) in the platform frame."""
    b_world = np.stack([base[:, 0], d + h - base[:, 2], base[:, 1]], axis=1)
    p_frame = np.stack([platform[:, 0], -platform[:, 2], platform[:, 1]], axis=1)
    r = rotation(*pose[3:])
    tips = p_frame @ r.T + np.asarray(pose[:3])
    return np.linalg.norm(tips - b_world, axis=1)


def reference_ik(pose, base, platform, d=300.0, h=180.0):
    home = np.array([0.0, d, 0.0, 0.0, 0.0, 0.0])
    return leg_lengths(pose, base, platform, d, h) - leg_lengths(home, base, platform, d, h)


# A user's own hexapod: the symmetric design turned and stretched, the base joints off the plane.
USER_BASE, USER_PLATFORM = symmetric_datasheet(160.0, 70.0, 12.0, 8.0)
USER_BASE = USER_BASE + np.array([[0, 0, 2.0], [0, 0, -1.0], [0, 0, 0.5], [0, 0, 1.5], [0, 0, -2.0], [0, 0, 0]])


def test_the_default_hexapod_has_mechanisms_md_geometry():
    m = losloc.Mechanism("6-UPS")
    assert m.kind == "6-UPS"
    assert m.geometry == {
        "base_radius_mm": 150.0,
        "platform_radius_mm": 75.0,
        "base_half_angle_deg": 10.0,
        "platform_half_angle_deg": 10.0,
        "home_height_mm": 180.0,
        "joint_limit_mm": 30.0,
        "source_distance_mm": 300.0,
    }
    assert np.array_equal(m.home_pose, HOME)
    assert np.array_equal(m.ik(HOME), np.zeros(6))
    # docs/mechanisms.md's fact: every home leg of the default geometry is 208.06008755 mm.
    base, platform = symmetric_datasheet()
    assert np.allclose(leg_lengths(HOME, base, platform), 208.06008755, atol=5e-9)


@pytest.mark.parametrize(
    "mechanism,base,platform,d,h",
    [
        (losloc.Mechanism("6-UPS"), *symmetric_datasheet(), 300.0, 180.0),
        (
            losloc.Mechanism("6-UPS", base_radius_mm=140, platform_radius_mm=80.0,
                             base_half_angle_deg=15.0, platform_half_angle_deg=5.0,
                             home_height_mm=200.0, source_distance_mm=320.0),
            *symmetric_datasheet(140.0, 80.0, 15.0, 5.0), 320.0, 200.0,
        ),
        (
            losloc.Mechanism("6-UPS", base_joints_mm=USER_BASE, platform_joints_mm=USER_PLATFORM),
            USER_BASE, USER_PLATFORM, 300.0, 180.0,
        ),
    ],
    ids=["default", "symmetric", "joints"],
)
def test_ik_is_mechanisms_md_leg_lengths_and_fk_inverts_it(mechanism, base, platform, d, h):
    assert np.array_equal(mechanism.home_pose, [0.0, d, 0.0, 0.0, 0.0, 0.0])
    for p in POSES:
        pose = p + np.array([0.0, d - 300.0, 0, 0, 0, 0])
        q = mechanism.ik(pose)
        assert q.shape == (6,)
        assert np.allclose(q, reference_ik(pose, base, platform, d, h), rtol=0, atol=1e-10)
        assert mechanism.within_limits(q)
        assert np.max(np.abs(mechanism.fk(q) - pose)) < 1e-9
        assert np.max(np.abs(mechanism.fk(q, guess=pose + MISS) - pose)) < 1e-9


def test_joint_limits_are_the_stroke():
    m = losloc.Mechanism("6-UPS", joint_limit_mm=20.0)
    q = m.ik([0, 300, 0, 0, 0, 0])
    assert m.within_limits(q + 19.9)
    assert not m.within_limits(q + np.array([0, 0, 0, 20.1, 0, 0]))
    assert not m.within_limits([0, 0, 0, 0, 0, float("nan")])
    with pytest.raises(ValueError, match="joints: expected 6 joint values"):
        m.within_limits([0, 0, 0])


def test_a_users_joints_equal_to_the_symmetric_design_give_the_same_hexapod():
    symmetric = losloc.Mechanism("6-UPS")
    base, platform = symmetric_datasheet()
    joints = losloc.Mechanism("6-UPS", base_joints_mm=base, platform_joints_mm=platform.tolist())
    assert joints != symmetric, "different keys make different mechanisms"
    assert set(joints.geometry) == {"base_joints_mm", "platform_joints_mm", "home_height_mm",
                                    "joint_limit_mm", "source_distance_mm"}
    assert np.array_equal(joints.geometry["base_joints_mm"], base)
    for p in POSES:
        assert np.array_equal(joints.ik(p), symmetric.ik(p))
    # The same points make the same trials, bit for bit (noisy, ml: every path of the loop).
    noisy = dict(desired=TABLE1_DESIRED, seed=9, sigma_um=0.1, psd_noise_um=0.01, estimator="ml")
    report = losloc.trial(mechanism=joints, **noisy)
    assert report == losloc.trial(mechanism=symmetric, **noisy)
    assert report["iterations"][0]["offset"] != losloc.trial(**noisy)["iterations"][0]["offset"]


@pytest.mark.parametrize(
    "mechanism",
    [
        losloc.Mechanism(),
        losloc.Mechanism("3xPPRS", link_mm=170.0, joint_limit_mm=25.0),
        losloc.Mechanism("6-UPS"),
        losloc.Mechanism("6-UPS", home_height_mm=190.0, platform_half_angle_deg=12.5),
        losloc.Mechanism("6-UPS", base_joints_mm=USER_BASE, platform_joints_mm=USER_PLATFORM),
    ],
    ids=["paper", "pprs", "hexapod", "hexapod-symmetric", "hexapod-joints"],
)
def test_geometry_and_repr_rebuild_the_mechanism(mechanism):
    rebuilt = losloc.Mechanism(mechanism.kind, **mechanism.geometry)
    assert rebuilt == mechanism
    text = repr(mechanism)
    assert text.startswith(f"Mechanism(\"{mechanism.kind}\", ")
    for key in mechanism.geometry:
        assert f"{key}=" in text
    assert eval(text, {"Mechanism": losloc.Mechanism}) == mechanism
    assert mechanism != losloc.Mechanism(
        mechanism.kind, **{**mechanism.geometry, "source_distance_mm": 301.0}
    )


def test_repr_shows_the_hexapods_keys():
    assert repr(losloc.Mechanism("6-UPS")) == (
        "Mechanism(\"6-UPS\", base_radius_mm=150.0, platform_radius_mm=75.0, "
        "base_half_angle_deg=10.0, platform_half_angle_deg=10.0, home_height_mm=180.0, "
        "joint_limit_mm=30.0, source_distance_mm=300.0)"
    )


# Bad hexapods: the [mechanism] table's keys, and a fragment the error message must hold.
COINCIDENT = symmetric_datasheet()[0].copy()
COINCIDENT[4] = COINCIDENT[1]
BAD_MECHANISMS = {
    "a key of the 3xPPRS": (dict(kind="6-UPS", link_mm=164.0), "mechanism.link_mm"),
    "a key of the hexapod": (dict(kind="3xPPRS", home_height_mm=180.0), "mechanism.home_height_mm"),
    "an unknown kind": (dict(kind="6UPS"), "mechanism.kind = \"6UPS\""),
    "an unknown key": (dict(kind="6-UPS", base_radius=150.0), "mechanism.base_radius"),
    "both geometries": (
        dict(kind="6-UPS", base_radius_mm=150.0, base_joints_mm=USER_BASE,
             platform_joints_mm=USER_PLATFORM),
        "mechanism.base_radius_mm",
    ),
    "one joint list": (dict(kind="6-UPS", base_joints_mm=USER_BASE), "mechanism.platform_joints_mm"),
    "five joints": (
        dict(kind="6-UPS", base_joints_mm=USER_BASE[:5], platform_joints_mm=USER_PLATFORM),
        "mechanism.base_joints_mm",
    ),
    "seven joints": (
        dict(kind="6-UPS", base_joints_mm=USER_BASE,
             platform_joints_mm=np.vstack([USER_PLATFORM, USER_PLATFORM[:1]])),
        "mechanism.platform_joints_mm",
    ),
    "coincident joints": (
        dict(kind="6-UPS", base_joints_mm=COINCIDENT, platform_joints_mm=USER_PLATFORM),
        "mechanism.base_joints_mm[4]",
    ),
    # Every leg along the base's z: the platform can turn about it freely (a singular home).
    "a singular home": (
        dict(kind="6-UPS", base_joints_mm=USER_BASE * [1, 1, 0],
             platform_joints_mm=USER_BASE * [1, 1, 0]),
        "the home pose is at a direct-kinematic singularity",
    ),
    "a negative stroke": (dict(kind="6-UPS", joint_limit_mm=-1.0), "mechanism.joint_limit_mm"),
    "a negative radius": (dict(kind="6-UPS", platform_radius_mm=-5.0), "mechanism.platform_radius_mm"),
}


def toml_of(table):
    def value(v):
        v = np.asarray(v).tolist() if not isinstance(v, (str, float, int)) else v
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v))

    lines = ['name = "bad"', "trials = 10", "[mechanism]"]
    lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("case", sorted(BAD_MECHANISMS))
def test_a_bad_mechanism_is_the_clis_error(cli, tmp_path, case):
    table, fragment = BAD_MECHANISMS[case]
    path = tmp_path / "bad.toml"
    path.write_text(toml_of(table))
    done = cli("run", path, "-q", "-o", tmp_path / "out.json", check=False)
    assert done.returncode == 2, done.stderr
    prefix = f"Error: {path}: "
    assert done.stderr.startswith(prefix), done.stderr
    message = done.stderr[len(prefix):].rstrip("\n")
    assert fragment in message
    kwargs = dict(table)
    kind = kwargs.pop("kind")
    with pytest.raises(ValueError) as err:
        losloc.Mechanism(kind, **kwargs)
    assert str(err.value) == f"Mechanism(): {message}"
    # The same table as an experiment dict, for run(): the same message, naming <dict>.
    with pytest.raises(ValueError) as err:
        losloc.run({"name": "bad", "trials": 10, "mechanism": table})
    assert str(err.value) == f"<dict>: {message}"


@pytest.mark.parametrize("kind", ["3xPPRS", "6-UPS"])
def test_ik_beyond_reach_and_fk_of_impossible_joints_are_value_errors(kind):
    m = losloc.Mechanism(kind)
    with pytest.raises(ValueError, match=r"^joints=\[500\.0, -500\.0, .*forward kinematics failed"):
        # Joints far beyond any leg's reach: FK fails (typed), never a NaN pose.
        m.fk([500.0, -500.0, 500.0, -500.0, 500.0, -500.0])
    with pytest.raises(ValueError, match="pose: inf is not finite"):
        m.ik([0, 300, 0, 0, 0, float("inf")])


@pytest.mark.parametrize("method", ["paper", "paper-lsq"])
@pytest.mark.parametrize("targets", [None, "ring:8:5"])
def test_estimate_on_exact_readings_of_a_hexapod_returns_the_true_pose(method, targets):
    m = losloc.Mechanism("6-UPS", base_joints_mm=USER_BASE, platform_joints_mm=USER_PLATFORM)
    for desired in POSES:
        a = losloc.aim(desired, targets, mechanism=m)
        assert a.mechanism == m
        assert np.allclose(losloc.read(a, desired), a.targets, atol=1e-9)
        true_pose = desired + MISS
        pose = losloc.estimate(losloc.read(a, true_pose), a, method)
        assert np.max(np.abs(pose - true_pose)) < 1e-8, (desired, pose - true_pose)


def test_ml_on_a_hexapod_returns_the_true_pose_and_a_covariance():
    m = losloc.Mechanism("6-UPS")
    noise = {"psd_noise_um": 0.01, "pointing_noise_urad": 0.5}
    a = losloc.aim(TABLE1_DESIRED, mechanism=m)
    true_pose = TABLE1_DESIRED + MISS
    pose, cov = losloc.estimate(losloc.read(a, true_pose), a, "ml", noise)
    assert np.max(np.abs(pose - true_pose)) < 1e-8
    assert cov.shape == (6, 6) and np.all(np.linalg.eigvalsh(cov) > 0)


# The Table 1 motion on the hexapod as an experiment: `trial --from-experiment` replays its
# trial 0 on the same streams as `trial()` with the same settings.
HEX_TABLE1 = """
name = "hex-table1"
seed = {seed}
[mechanism]
kind = "6-UPS"
{geometry}
[actuation]
eta = {eta}
sigma_um = {sigma_um}
[poses]
source = "cases"
cases = [{{ label = "t1", start = {start}, desired = {desired} }}]
"""


def replay(cli, tmp_path, *, seed, eta, sigma_um, start, desired, geometry=""):
    path = tmp_path / "hex.toml"
    path.write_text(HEX_TABLE1.format(seed=seed, eta=eta, sigma_um=sigma_um, geometry=geometry,
                                      start=list(start), desired=list(desired)))
    done = cli("trial", "--from-experiment", path, "--index", "0", "--json")
    return json.loads(done.stdout)


@pytest.mark.parametrize("seed,eta,sigma_um", [(1, 0.02, 0.0333), (7, -0.01, 0.1)])
def test_a_hexapod_trial_equals_the_clis_replay(cli, tmp_path, seed, eta, sigma_um):
    start = [1.0, 301.0, 0.5, 1.0, -1.0, 0.5]
    expected = replay(cli, tmp_path, seed=seed, eta=eta, sigma_um=sigma_um, start=start,
                      desired=TABLE1_DESIRED.tolist())
    got = losloc.trial(start, TABLE1_DESIRED, mechanism="6-UPS", seed=seed, eta=eta,
                       sigma_um=sigma_um)
    assert got == expected
    assert losloc.trial(start, TABLE1_DESIRED, mechanism=losloc.Mechanism("6-UPS"), seed=seed,
                        eta=eta, sigma_um=sigma_um) == got
    assert got != losloc.trial(start, TABLE1_DESIRED, seed=seed, eta=eta, sigma_um=sigma_um), (
        "the 3xPPRS's trial differs"
    )


def test_a_users_hexapod_trial_equals_the_clis_replay(cli, tmp_path):
    m = losloc.Mechanism("6-UPS", base_joints_mm=USER_BASE, platform_joints_mm=USER_PLATFORM,
                         home_height_mm=200.0)
    geometry = "\n".join(f"{k} = {np.asarray(v).tolist()!r}" for k, v in m.geometry.items())
    expected = replay(cli, tmp_path, seed=3, eta=0.02, sigma_um=0.0333, start=HOME.tolist(),
                      desired=TABLE1_DESIRED.tolist(), geometry=geometry)
    got = losloc.trial(desired=TABLE1_DESIRED, mechanism=m, seed=3)
    assert got == expected
    assert got != losloc.trial(desired=TABLE1_DESIRED, mechanism="6-UPS", seed=3)


def test_a_hexapod_trial_equals_trial_mechanism_json(cli):
    desired = ",".join(str(v) for v in TABLE1_DESIRED)
    expected = json.loads(
        cli("trial", "--desired", desired, "--mechanism", "6-UPS", "--seed", "4", "--json").stdout
    )
    assert losloc.trial(desired=TABLE1_DESIRED, mechanism="6-UPS", seed=4) == expected


def test_the_table1_motion_on_the_hexapod_shrinks_by_minus_eta():
    # docs/mechanisms.md: noise-free, the offsets shrink by a factor of about -eta per measurement.
    report = losloc.trial(desired=TABLE1_DESIRED, mechanism="6-UPS", sigma_um=0.0, iterations=4)
    offsets = np.array([it["offset"] for it in report["iterations"]])
    assert offsets.shape == (4, 6)
    for k in (1, 2, 3):
        big = np.abs(offsets[k - 1]) > 1e-9
        assert big.any()
        ratio = offsets[k][big] / offsets[k - 1][big]
        assert np.all(np.abs(ratio + 0.02) < 0.02 * 0.01), (k, ratio)


def test_a_bad_mechanism_argument_of_trial_names_it():
    with pytest.raises(ValueError, match=r"^mechanism=\"hexapod\": must be one of \"3xPPRS\", \"6-UPS\""):
        losloc.trial(desired=TABLE1_DESIRED, mechanism="hexapod")
    with pytest.raises(ValueError, match=r"^mechanism: expected a kind"):
        losloc.trial(desired=TABLE1_DESIRED, mechanism=3)
    # Beyond the hexapod's stroke (alpha 60 deg): the desired pose is named.
    with pytest.raises(ValueError, match=r"^desired=\[0\.0, 300\.0, 0\.0, 0\.0, 0\.0, 60\.0\]"):
        losloc.trial(desired=[0, 300, 0, 0, 0, 60], mechanism="6-UPS")


HEX_RANDOM = """
name = "py-hexapod"
seed = 5
trials = 200
[mechanism]
kind = "6-UPS"
home_height_mm = 175.0
[poses]
source = "random"
start_half_width_mm = 20.0
start_half_width_deg = 15.0
"""


def test_run_of_a_hexapod_experiment_equals_the_cli(cli, tmp_path):
    path = tmp_path / "hex.toml"
    path.write_text(HEX_RANDOM)
    out = tmp_path / "cli.json"
    cli("run", path, "-q", "-o", out)
    expected = json.loads(out.read_text())
    expected.pop("timing")
    got = losloc.run(path, threads=2)
    got.pop("timing")
    assert got == expected
    mechanism = got["experiment"]["mechanism"]
    assert list(mechanism)[0] == "kind" and mechanism["kind"] == "6-UPS"
    assert mechanism["home_height_mm"] == 175.0
    assert losloc.resolve(path)["mechanism"] == mechanism
    assert got["trials"] == 200
    # The same experiment given as a dict (the hexapod's keys as Python values).
    as_dict = {"name": "py-hexapod", "seed": 5, "trials": 200,
               "mechanism": {"kind": "6-UPS", "home_height_mm": 175},
               "poses": {"source": "random", "start_half_width_mm": 20.0,
                         "start_half_width_deg": 15.0}}
    got = losloc.run(as_dict, threads=1)
    got.pop("timing")
    assert got == expected


def test_trials_of_a_hexapod_experiment_are_its_rows(tmp_path):
    path = tmp_path / "hex.toml"
    path.write_text(HEX_RANDOM)
    cols = losloc.trials(path, trials=50)
    assert len(cols["index"]) == 50
    summary = losloc.run(path, trials=50)
    converged = int(np.sum(cols["outcome"] == "converged"))
    assert converged == summary["outcomes"]["converged"]
