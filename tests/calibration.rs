//! Calibration from the LOS readings (`docs/calibration.md`, issue 26): noiseless campaigns from
//! explicit as-built values recover every identifiable combination, the degeneracies the
//! geometry implies are reported as unidentifiable, and the commands refuse bad input (exit 2,
//! naming the row and the column, nothing written) and write the same bytes every time.

use std::path::Path;

use assert_cmd::Command;
use losloc::as_built::{AsBuilt, GeometryValues, LosErrors};
use losloc::calibration::campaign::{campaign, Campaign, Design};
use losloc::calibration::readings::RayReading;
use losloc::calibration::{calibrate, params, readings, Calibration, Group, Options, Start};
use losloc::experiment::sampling::PoseBox;
use losloc::experiment::spec::PoseSource;
use losloc::experiment::streams::TrialRng;
use losloc::experiment::ExperimentSpec;
use losloc::geometry::{Isometry, Rot3, Vec3};
use losloc::mechanism::Kinematics;
use losloc::mechanisms::Mechanism;

/// Every LOS term set.
const LOS: LosErrors = LosErrors {
    source_offset_mm: [0.020, -0.030, 0.010],
    steering_gain_error: [2e-4, -1e-4],
    steering_offset_rad: [15e-6, -25e-6],
    psd_offset_mm: [0.010, 0.005, -0.008],
    psd_rotation_rad: [30e-6, -20e-6, 40e-6],
    psd_scale_error: [1e-4, -2e-4],
    psd_distortion_per_mm2: 1e-5,
};

const OFFSETS_MM: [f64; 6] = [0.012, -0.007, 0.003, 0.009, -0.015, 0.004];

/// A fixed pseudo-random number in [-1, 1] (no stream: the test's values are its own).
fn wobble(k: usize) -> f64 {
    let x = ((k as f64 + 1.0) * 12.9898).sin() * 43_758.545_3;
    2.0 * (x - x.floor()) - 1.0
}

fn spec(toml: &str) -> ExperimentSpec {
    ExperimentSpec::from_toml_str(toml, "test").unwrap()
}

fn design(s: &ExperimentSpec, poses: usize) -> Design {
    let PoseSource::Random(r) = &s.poses else {
        panic!("random poses")
    };
    Design {
        home: s.home_pose(),
        pose_box: PoseBox {
            half_width_mm: r.desired_half_width_mm,
            half_width_deg: r.desired_half_width_deg,
        },
        margin_mm: r.joint_margin_mm,
        max_draws: r.max_draws,
        seed: s.seed,
        index: 0,
        poses,
        d_optimal: false,
    }
}

/// A noiseless campaign of the machine `truth` built to the experiment `s`, written and read
/// back as a file, calibrated from the nominal model in every group.
fn campaign_and_fit(
    s: &ExperimentSpec,
    truth: AsBuilt,
    poses: usize,
    holdout: usize,
) -> (Campaign, Calibration) {
    let mut loc = s.localizer();
    loc.as_built = truth;
    let c = campaign(&loc, &design(s, poses)).unwrap();
    let rows = readings::parse_with_lines(&readings::write(&c.rows, &[])).unwrap();
    let nominal = s.localizer();
    let start = Start {
        model: &nominal.mechanism,
        values: nominal
            .as_built
            .values::<_, TrialRng>(&nominal.mechanism, 0.0, None),
        tolerances: nominal.as_built.tolerances,
    };
    let opts = Options {
        groups: Group::ALL.to_vec(),
        holdout,
        sensor_sigma_mm: None,
    };
    let cal = calibrate(&start, &rows, &opts).unwrap();
    (c, cal)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Every identifiable combination `V_r^T D theta` of the fit equals the truth's to 1e-7 of the
/// size of the truth's departure from the start in those combinations.
fn assert_recovered(c: &Campaign, cal: &Calibration) {
    let truth = params::get_all(&cal.params, &c.truth);
    let start: Vec<f64> = cal
        .parameters
        .iter()
        .zip(&cal.params)
        .map(|(f, p)| f.start / p.per_library_unit)
        .collect();
    let moved: Vec<f64> = truth.iter().zip(&start).map(|(t, s)| t - s).collect();
    let scale = norm(&cal.split.identified_part(&moved));
    assert!(scale > 1.0, "the truth departs from the start: {scale}");
    let err: Vec<f64> = cal.theta.iter().zip(&truth).map(|(f, t)| f - t).collect();
    for (k, e) in cal.split.identified_part(&err).iter().enumerate() {
        assert!(
            e.abs() <= 1e-7 * scale,
            "combination {k}: {e:e} of {scale:e}"
        );
    }
    assert!(cal.rms_whitened < 1e-6, "{}", cal.rms_whitened);
}

/// The held-out poses' readings predicted by the fit to 1e-7 of the start's error; every
/// parameter identified alone recovered to 1e-7 of its departure from the start (or of one
/// file unit, where it did not depart).
fn assert_predicted(c: &Campaign, cal: &Calibration) {
    let h = cal.holdout.as_ref().expect("held-out poses");
    assert!(
        h.rms_after_mm <= 1e-7 * h.rms_before_mm,
        "{} of {}",
        h.rms_after_mm,
        h.rms_before_mm
    );
    let truth = params::get_all(&cal.params, &c.truth);
    for (j, p) in cal
        .parameters
        .iter()
        .enumerate()
        .filter(|(_, p)| p.identified)
    {
        let t = truth[j] * cal.params[j].per_library_unit;
        let scale = (t - p.start).abs().max(1.0);
        assert!(
            (p.value - t).abs() <= 1e-7 * scale,
            "{}: {} for {t}",
            p.name,
            p.value
        );
    }
}

/// What the PSD reads for a row, from the equations of `docs/as-built.md` written again: the
/// row's steering command through the gain and offset, the ray from the source point, met by
/// the mounted PSD at the true pose (the library's FK of the machine as built), the response.
fn reading_by_hand(c: &Campaign, model: &Mechanism, r: &RayReading) -> [f64; 2] {
    let built = c.truth.build(model).unwrap();
    let m = built.mechanism(model);
    let pose = m.forward_cold(&built.fk_joints(&r.q_mm)).unwrap().pose;
    let los = &c.truth.los;
    let [rx, ry, rz] = los.psd_rotation_rad;
    let [tx, ty, tz] = los.psd_offset_mm;
    let mount = Isometry::new(
        Rot3::from_rotation_vector(Vec3::new(rx, ry, rz)),
        Vec3::new(tx, ty, tz),
    );
    let psd = m.world_from_psd(&pose.to_isometry()).compose(&mount);
    let [sx, sy, sz] = los.source_offset_mm;
    let s = Vec3::new(sx, sy, sz);
    let (g, o) = (los.steering_gain_error, los.steering_offset_rad);
    let ax = (1.0 + g[0]) * r.steering_rad[0] + o[0];
    let az = (1.0 + g[1]) * r.steering_rad[1] + o[1];
    let v = Vec3::new(ax.tan(), 1.0, az.tan()).normalized();
    let n = psd.rot.column(1);
    let local = psd.inverse_transform_point(s + v * (n.dot(psd.trans - s) / n.dot(v)));
    let (x, z) = (local.0[0], local.0[2]);
    let k = 1.0 + los.psd_distortion_per_mm2 * (x * x + z * z);
    [
        (1.0 + los.psd_scale_error[0]) * x * k,
        (1.0 + los.psd_scale_error[1]) * z * k,
    ]
}

/// Every reading of a noiseless campaign is the equations' (the campaign and the fit share the
/// forward model, so a wrong term there would fit itself: this is what checks it).
fn assert_readings_by_hand(c: &Campaign, model: &Mechanism) {
    for (i, r) in c.rows.iter().enumerate() {
        let hand = reading_by_hand(c, model, r);
        for k in 0..2 {
            assert!(
                (hand[k] - r.xz_mm[k]).abs() < 1e-9,
                "row {i}: {hand:?} {:?}",
                r.xz_mm
            );
        }
    }
}

/// The share of the scaled change `dtheta` (library units) that lies in the unidentifiable
/// directions.
fn null_share(cal: &Calibration, dtheta: &[f64]) -> f64 {
    let s = &cal.split;
    let w: Vec<f64> = dtheta.iter().zip(&s.scales).map(|(d, c)| d * c).collect();
    let along: Vec<f64> = s
        .null_vectors()
        .map(|v| v.iter().zip(&w).map(|(a, b)| a * b).sum())
        .collect();
    norm(&along) / norm(&w)
}

fn index_of(cal: &Calibration, name: &str) -> usize {
    cal.params
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no parameter {name}"))
}

const HEXAPOD: &str = "name = \"hex\"\nseed = 11\ntrials = 4\n[mechanism]\nkind = \"6-UPS\"\n";

#[test]
fn a_noiseless_hexapod_campaign_recovers_every_identifiable_combination() {
    let s = spec(HEXAPOD);
    let model = s.mechanism();
    let mut g = model.geometry();
    for (k, v) in g.as_mut_slice().iter_mut().enumerate() {
        *v += 0.05 * wobble(k);
    }
    let truth = AsBuilt {
        geometry: Some(GeometryValues::new(g.as_slice())),
        joint_offset_mm: OFFSETS_MM,
        los: LOS,
        ..AsBuilt::NOMINAL
    };
    let (c, cal) = campaign_and_fit(&s, truth, 40, 10);
    assert_eq!(cal.parameter_count, 58);
    // Three: the source against the whole base; six: the platform's joints moved rigidly
    // against the PSD's mounting. The second family is curved (a rigid motion with rotation):
    // the fit's representative and the truth differ along it at second order, so the linear
    // combinations `V_r^T D theta` agree only to about 1e-5 here; what the readings determine
    // is checked as the held-out poses' predictions and the parameters identified alone.
    assert_eq!(cal.rank, 58 - 9, "{:?}", cal.relative_singular_values);
    assert_predicted(&c, &cal);
    assert_readings_by_hand(&c, &model);
    // The source offset against a shift of the whole base: world (x, y, z) is the base's
    // datasheet (x, z, -y) (base z = world -y, base x = world x).
    for axis in 0..3 {
        let mut d = vec![0.0; cal.params.len()];
        let mut v = [0.0; 3];
        v[axis] = 0.01;
        d[index_of(
            &cal,
            &format!("sensing.source_offset_um.{}", ["x", "y", "z"][axis]),
        )] = v[axis];
        let datasheet = [v[0], v[2], -v[1]];
        for j in 0..6 {
            for (c, name) in ["x", "y", "z"].iter().enumerate() {
                d[index_of(&cal, &format!("machine.base_joints_mm[{j}].{name}"))] = datasheet[c];
            }
        }
        let share = null_share(&cal, &d);
        assert!(share > 1.0 - 1e-6, "axis {axis}: {share}");
    }
    for p in cal
        .parameters
        .iter()
        .filter(|p| p.name.starts_with("sensing.source"))
    {
        assert!(!p.identified && p.std_error.is_none(), "{}", p.name);
    }
    // A joint offset alone is identified, and so is the steering.
    for p in cal
        .parameters
        .iter()
        .filter(|p| p.name.contains("joint_offset") || p.name.contains("steering"))
    {
        assert!(p.identified, "{}", p.name);
    }
}

#[test]
fn a_d_optimal_campaign_knows_the_machine_better_than_a_random_one() {
    let s = spec(HEXAPOD);
    let truth = AsBuilt {
        joint_offset_mm: OFFSETS_MM,
        los: LOS,
        ..AsBuilt::NOMINAL
    };
    let mut loc = s.localizer();
    loc.as_built = truth;
    let nominal = s.localizer();
    let start = Start {
        model: &nominal.mechanism,
        values: nominal
            .as_built
            .values::<_, TrialRng>(&nominal.mechanism, 0.0, None),
        tolerances: nominal.as_built.tolerances,
    };
    let opts = Options {
        groups: Group::ALL.to_vec(),
        holdout: 0,
        sensor_sigma_mm: Some(1e-5),
    };
    // The sum of the identified parameters' log standard errors (the readings are exact; the
    // errors are those of 10 nm readings).
    let spread = |d_optimal: bool| {
        let d = Design {
            d_optimal,
            ..design(&s, 16)
        };
        let c = campaign(&loc, &d).unwrap();
        assert_eq!(c, campaign(&loc, &d).unwrap(), "the same campaign twice");
        let rows = readings::parse_with_lines(&readings::write(&c.rows, &[])).unwrap();
        let cal = calibrate(&start, &rows, &opts).unwrap();
        assert_eq!(cal.rank, 58 - 9);
        cal.parameters
            .iter()
            .filter_map(|p| p.std_error)
            .map(f64::ln)
            .sum::<f64>()
    };
    let (random, optimal) = (spread(false), spread(true));
    // Measured: -47.26 against -42.90 (the product of the errors e^4.4 times smaller); the
    // design choosing the worst candidate instead gives -35.44.
    assert!(
        optimal < random - 1.0,
        "d-optimal {optimal}, random {random}"
    );
}

const PPRS: &str = "name = \"pprs\"\nseed = 5\ntrials = 4\n";

#[test]
fn a_noiseless_pprs_campaign_recovers_every_identifiable_combination() {
    let s = spec(PPRS);
    let g = [
        164.02, 163.97, 164.05, 150.03, 149.98, 149.96, 0.01, 120.02, 239.97,
    ];
    let truth = AsBuilt {
        geometry: Some(GeometryValues::new(&g)),
        joint_offset_mm: OFFSETS_MM,
        los: LOS,
        ..AsBuilt::NOMINAL
    };
    let (c, cal) = campaign_and_fit(&s, truth, 40, 10);
    assert_eq!(cal.parameter_count, 31);
    // Per chain, Rb_i against u_i's offset (Eq. A7 has Rb_i + u_i); the source in the rails'
    // plane against the joints' offsets that translate the platform there.
    assert_eq!(cal.rank, 31 - 5, "{:?}", cal.relative_singular_values);
    // Every degeneracy of the 3xPPRS is linear in the parameters: the combinations themselves.
    assert_recovered(&c, &cal);
    assert_predicted(&c, &cal);
    assert_readings_by_hand(&c, &s.mechanism());
    for chain in 0..3 {
        let mut d = vec![0.0; cal.params.len()];
        d[index_of(&cal, &format!("machine.base_radius_mm[{chain}]"))] = 0.01;
        d[index_of(&cal, &format!("machine.joint_offset_um[{}]", 3 + chain))] = -0.01;
        let share = null_share(&cal, &d);
        assert!(share > 1.0 - 1e-6, "chain {chain}: {share}");
    }
    for name in ["link_mm[0]", "link_mm[2]", "chain_angle_deg[1]"] {
        let p = &cal.parameters[index_of(&cal, &format!("machine.{name}"))];
        assert!(p.identified, "{name}");
    }
}

const PPRS_TOLERANCES: &str = "name = \"pprs-tol\"\nseed = 21\ntrials = 100\n[machine]\n\
    geometry_sigma_um = 20.0\njoint_offset_sigma_um = 10.0\n[sensing]\npsd_noise_um = 0.01\n\
    source_offset_sigma_um = 20.0\nsteering_gain_sigma = 1e-4\nsteering_offset_sigma_urad = 20.0\n\
    psd_offset_sigma_um = 20.0\npsd_rotation_sigma_urad = 50.0\npsd_scale_sigma = 1e-4\n";

/// Over 100 machines drawn from the tolerances (which are also the prior), 10 nm readings: per
/// group, the mean squared normalized error `((identified - true) / std_error)^2` of the
/// parameters identified alone is 1 within four of its standard errors (`sqrt(2 / n)`), and so is
/// the mean chi-square per degree of freedom.
#[test]
fn the_standard_errors_are_the_spread_of_the_identified_values() {
    let s = spec(PPRS_TOLERANCES);
    let loc = s.localizer();
    let start = Start {
        model: &loc.mechanism,
        values: loc
            .as_built
            .values::<_, TrialRng>(&loc.mechanism, loc.actuation.eta, None),
        tolerances: loc.as_built.tolerances,
    };
    let opts = Options {
        groups: Group::ALL.to_vec(),
        holdout: 0,
        sensor_sigma_mm: None,
    };
    let mut z2: std::collections::BTreeMap<&str, (f64, usize)> = Default::default();
    let (mut chi2, mut dof) = (0.0, 0);
    for index in 0..100 {
        let c = campaign(
            &loc,
            &Design {
                index,
                ..design(&s, 20)
            },
        )
        .unwrap();
        let rows = readings::parse_with_lines(&readings::write(&c.rows, &[])).unwrap();
        let cal = calibrate(&start, &rows, &opts).unwrap();
        let truth = params::get_all(&cal.params, &c.truth);
        for (j, p) in cal.parameters.iter().enumerate() {
            if let Some(se) = p.std_error {
                let z = (cal.theta[j] - truth[j]) * cal.params[j].per_library_unit / se;
                let e = z2.entry(p.group).or_default();
                (e.0, e.1) = (e.0 + z * z, e.1 + 1);
            }
        }
        (chi2, dof) = (chi2 + cal.chi_square, dof + cal.dof);
    }
    for (group, (sum, n)) in &z2 {
        let mean = sum / *n as f64;
        let tol = 4.0 * (2.0 / *n as f64).sqrt();
        assert!(
            (mean - 1.0).abs() <= tol,
            "{group}: {mean} over {n} (+-{tol})"
        );
    }
    assert!(z2.len() >= 5, "{z2:?}");
    let per_dof = chi2 / dof as f64;
    assert!(
        (per_dof - 1.0).abs() <= 4.0 * (2.0 / dof as f64).sqrt(),
        "{per_dof}"
    );
}

fn losloc() -> Command {
    Command::cargo_bin("losloc").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const TRUTH: &str = "name = \"t\"\nseed = 9\ntrials = 3\n[machine]\n\
    joint_offset_um = [5.0, -3.0, 2.0, 1.0, 4.0, -6.0]\n\
    [sensing]\npsd_noise_um = 0.01\nsteering_gain_error = [1e-4, -2e-4]\n";

#[test]
fn a_campaign_writes_the_same_bytes_every_time_and_its_truth_beside() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "t.toml", TRUTH);
    let run = |out: &str| {
        losloc()
            .args([
                "campaign",
                exp.to_str().unwrap(),
                "--poses",
                "6",
                "--index",
                "2",
            ])
            .arg("-o")
            .arg(dir.path().join(out))
            .assert()
            .success();
        std::fs::read(dir.path().join(out)).unwrap()
    };
    let (a, b) = (run("a.csv"), run("b.csv"));
    let body = |v: &[u8]| {
        String::from_utf8(v.to_vec())
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(body(&a), body(&b));
    let rows = readings::parse(std::str::from_utf8(&a).unwrap()).unwrap();
    assert_eq!(rows.len(), 6 * 4);
    assert!(rows.iter().all(|r| r.sigma_mm.is_some()));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a.truth.json")).unwrap()).unwrap();
    assert_eq!(truth["machine"]["joint_offset_um"][5], -6.0);
    assert_eq!(truth["sensing"]["steering_gain_error"][1], -2e-4);
    assert_eq!(truth["trial"], 2);
    // Another trial's machine is another campaign.
    let other = losloc()
        .args([
            "campaign",
            exp.to_str().unwrap(),
            "--poses",
            "6",
            "--index",
            "1",
            "-o",
        ])
        .arg(dir.path().join("c.csv"))
        .assert()
        .success();
    drop(other);
    assert_ne!(
        body(&a),
        body(&std::fs::read(dir.path().join("c.csv")).unwrap())
    );
}

#[test]
fn calibrate_fits_and_prints_a_fragment() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "t.toml", TRUTH);
    let nominal = write(
        dir.path(),
        "n.toml",
        "name = \"n\"\n[sensing]\npsd_noise_um = 0.01\n",
    );
    let csv = dir.path().join("r.csv");
    losloc()
        .args(["campaign", exp.to_str().unwrap(), "--poses", "20", "-o"])
        .arg(&csv)
        .assert()
        .success();
    let json = dir.path().join("cal.json");
    let out = losloc()
        .args([
            "calibrate",
            nominal.to_str().unwrap(),
            csv.to_str().unwrap(),
        ])
        .args([
            "--fit",
            "joint-offsets,steering",
            "--holdout",
            "4",
            "--toml",
            "-o",
        ])
        .arg(&json)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let toml = String::from_utf8(out).unwrap();
    assert!(toml.contains("[machine]\njoint_offset_um = ["), "{toml}");
    assert!(
        toml.contains("[sensing]\nsteering_gain_error = ["),
        "{toml}"
    );
    let frag: toml::Value = toml::from_str(&toml).unwrap();
    let off = frag["machine"]["joint_offset_um"].as_array().unwrap();
    // 10 nm reading noise: the offsets to well under a micrometre.
    assert!((off[0].as_float().unwrap() - 5.0).abs() < 0.5, "{toml}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["rank"], 10);
    assert_eq!(report["poses"], 16);
    assert_eq!(report["holdout"]["poses"], 4);
    let (before, after) = (
        report["holdout"]["rms_before_mm"].as_f64().unwrap(),
        report["holdout"]["rms_after_mm"].as_f64().unwrap(),
    );
    assert!(after < 0.1 * before && after < 3e-5, "{before} {after}");
    let p = report["p_value"].as_f64().unwrap();
    assert!(p > 1e-4 && p <= 1.0, "{p}");
}

const HEAD: &str = "pose,q1,q2,q3,q4,q5,q6,ax_rad,az_rad,x_mm,z_mm";

#[test]
fn bad_input_exits_2_naming_the_row_and_the_column_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "n.toml", "name = \"n\"\n");
    let row = "0,0,0,0,0,0,0,0.01,0.01,1,1";
    let cases = [
        (
            format!("{HEAD}\n{row}\n0,0,0,0,0,0,0,0.01,-0.01,1,NaN\n"),
            "line 3, column `z_mm`",
        ),
        (
            "pose,q1,q2,q3,q4,q5,q6,ax_rad,x_mm,z_mm\n".to_string(),
            "`az_rad`",
        ),
        (format!("{HEAD},q7\n{row},1\n"), "unknown column `q7`"),
        (
            format!("# c\n{HEAD}\n{row}\n0,0,0.5,0,0,0,0,0,0,1,1\n"),
            "line 4, column `q2`",
        ),
        (format!("{HEAD}\n{row}\n"), "poses of 1 rays are needed"),
        (
            format!("{HEAD}\n0,0,0,0,0,0,31,0.01,0.01,1,1\n"),
            "line 2, column `q6`",
        ),
    ];
    for (k, (text, says)) in cases.iter().enumerate() {
        let csv = write(dir.path(), &format!("bad{k}.csv"), text);
        let out = dir.path().join(format!("out{k}.json"));
        let err = losloc()
            .args([
                "calibrate",
                exp.to_str().unwrap(),
                csv.to_str().unwrap(),
                "-o",
            ])
            .arg(&out)
            .assert()
            .code(2)
            .get_output()
            .stderr
            .clone();
        let err = String::from_utf8(err).unwrap();
        assert!(err.contains(says), "case {k}: {err}");
        assert!(!out.exists(), "case {k}: written");
    }
    let csv = write(dir.path(), "ok.csv", &format!("{HEAD}\n{row}\n"));
    let err = losloc()
        .args(["calibrate", exp.to_str().unwrap(), csv.to_str().unwrap()])
        .args(["--fit", "joint-offsets,lens"])
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    assert!(String::from_utf8(err)
        .unwrap()
        .contains("--fit: unknown group `lens`"));
}

#[test]
fn a_sweep_is_refused_by_campaign_and_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        "s.toml",
        "name = \"s\"\n[sweep]\ngeometry_sigma_um = [0.0, 10.0]\n",
    );
    let csv = write(
        dir.path(),
        "ok.csv",
        &format!("{HEAD}\n0,0,0,0,0,0,0,0.01,0.01,1,1\n"),
    );
    let out = dir.path().join("out.csv");
    for args in [
        vec!["campaign", exp.to_str().unwrap(), "--poses", "4"],
        vec!["calibrate", exp.to_str().unwrap(), csv.to_str().unwrap()],
    ] {
        let err = losloc()
            .args(&args)
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2)
            .get_output()
            .stderr
            .clone();
        let err = String::from_utf8(err).unwrap();
        assert!(err.contains("has a [sweep] of 2 points"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: written");
    }
}
