//! The machine and the LOS system as built (`docs/as-built.md`): the facts the specification
//! states, and the Table 1 motion on each mechanism with every as-built term set, checked per
//! measurement against the equations written out here, independently of the library.
// Index loops over fixed-size arrays read like the equations (as in the library, src/lib.rs).
#![allow(clippy::needless_range_loop)]

use losloc::actuation::Actuation;
use losloc::as_built::{AsBuilt, LosErrors};
use losloc::geometry::{Isometry, Pose, Rot3, Vec3};
use losloc::hexapod::Hexapod;
use losloc::localization::{
    IterationRecord, Localizer, Measurement, Observer, Outcome, TrialInput, TrialResult,
};
use losloc::mechanism::Kinematics;
use losloc::mechanisms::Mechanism;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const START: Pose = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0);
const DESIRED: Pose = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);

/// Every measurement's record and readings.
#[derive(Default)]
struct Log {
    records: Vec<IterationRecord>,
    readings: Vec<Vec<[f64; 2]>>,
}

impl Observer for Log {
    fn iteration(&mut self, r: &IterationRecord) {
        self.records.push(*r);
    }
    fn measurement(&mut self, m: &Measurement<'_>) {
        self.readings.push(m.readings.to_vec());
    }
}

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn run(loc: &Localizer, start: &Pose, desired: &Pose, seed: u64) -> (TrialResult, Log) {
    let input = TrialInput::new(&loc.mechanism, start, desired).unwrap();
    let mut log = Log::default();
    let r = loc.trial(&input, &mut rng(seed), &mut rng(seed + 1), &mut log);
    (r, log)
}

fn paper_with(los: LosErrors) -> Localizer {
    let mut loc = Localizer::paper();
    loc.as_built.los = los;
    loc
}

#[test]
fn with_every_value_at_its_default_a_trial_is_todays_bit_for_bit() {
    let nominal = Localizer::paper();
    let mut explicit = Localizer::paper();
    explicit.as_built = AsBuilt {
        eta: Some([0.02; 6]),
        ..AsBuilt::NOMINAL
    };
    let (a, la) = run(&nominal, &START, &DESIRED, 5);
    let (b, lb) = run(&explicit, &START, &DESIRED, 5);
    assert_eq!(a, b);
    assert_eq!(la.records, lb.records);
    // Without as-built errors and noise-free readings, the truth is the estimate.
    for r in &la.records {
        for k in 0..6 {
            assert!((r.true_pose.0[k] - r.estimated_pose.0[k]).abs() < 1e-9);
        }
    }
    let t = a.final_true_offset.unwrap();
    let f = a.final_offset.unwrap();
    assert!(t.iter().zip(&f).all(|(x, y)| (x - y).abs() < 1e-9));
}

#[test]
fn a_source_offset_shifts_the_whole_picture() {
    let s = [0.012, -0.03, 0.007];
    let loc = paper_with(LosErrors {
        source_offset_mm: s,
        ..LosErrors::NONE
    });
    let (r, log) = run(&loc, &START, &DESIRED, 3);
    let (n, _) = run(&Localizer::paper(), &START, &DESIRED, 3);
    assert_eq!(r.outcome, n.outcome, "converges as without it");
    assert!(matches!(r.outcome, Outcome::Converged { .. }));
    assert!(log.records.len() >= 2);
    for rec in &log.records {
        for k in 0..3 {
            let d = rec.true_pose.0[k] - rec.estimated_pose.0[k];
            assert!((d - s[k]).abs() < 1e-9, "axis {k}: {d} vs {}", s[k]);
        }
        for k in 3..6 {
            assert!((rec.true_pose.0[k] - rec.estimated_pose.0[k]).abs() < 1e-9);
        }
    }
}

#[test]
fn a_mounting_error_comes_out_inverted() {
    let (t, rv) = ([0.02, -0.01, 0.015], [40e-6, -25e-6, 60e-6]);
    let loc = paper_with(LosErrors {
        psd_offset_mm: t,
        psd_rotation_rad: rv,
        ..LosErrors::NONE
    });
    let mount = Isometry::new(
        Rot3::from_rotation_vector(Vec3::new(rv[0], rv[1], rv[2])),
        Vec3::new(t[0], t[1], t[2]),
    );
    let (r, log) = run(&loc, &START, &DESIRED, 4);
    assert!(
        matches!(r.outcome, Outcome::Converged { .. }),
        "{:?}",
        r.outcome
    );
    // Each estimate is the mounted PSD's frame: true * mount (the PSD frame is the platform's).
    for rec in &log.records {
        let seen = Pose::from_isometry(&rec.true_pose.to_isometry().compose(&mount));
        for k in 0..6 {
            assert!(
                (seen.0[k] - rec.estimated_pose.0[k]).abs() < 1e-9,
                "axis {k}"
            );
        }
    }
    // So the platform ends at desired * mount^-1, within the loop's tolerance of it.
    let expected = Pose::from_isometry(&DESIRED.to_isometry().compose(&mount.inverse()));
    let last = log.records.last().unwrap().true_pose;
    let off = last.offset_from(&expected);
    assert!(loc.config.within_tolerance(&off), "{off:?}");
    // ... which is well outside the tolerance of the desired pose.
    assert!(!loc.config.within_tolerance(&last.offset_from(&DESIRED)));
}

#[test]
fn the_method_is_very_sensitive_to_the_psds_scale() {
    let scaled = |sx: f64| {
        let mut loc = paper_with(LosErrors {
            psd_scale_error: [sx, 0.0],
            ..LosErrors::NONE
        });
        // A PSD noise of 0.1 nm: the estimator's agreement tests widen as under any real noise.
        loc.sensing.noise.psd_sigma_mm = 1e-7;
        loc
    };
    let loc = scaled(1e-5);
    let (r, _) = run(&loc, &START, &DESIRED, 6);
    assert!(
        matches!(r.outcome, Outcome::Converged { .. }),
        "{:?}",
        r.outcome
    );
    let est = r.final_offset.unwrap();
    assert!(
        loc.config.within_tolerance(&est),
        "converged on its estimate"
    );
    let t = r.final_true_offset.unwrap();
    // The truth is off by many tolerances: gamma by about 0.009 deg, 27 times the tolerance.
    assert!(
        t[3].abs() > 20.0 * loc.config.tolerance_deg,
        "gamma {}",
        t[3]
    );
    assert_eq!(r.true_within_tolerance, Some(false));
    let (big, _) = run(&scaled(1e-3), &START, &DESIRED, 6);
    assert!(
        !matches!(big.outcome, Outcome::Converged { .. }),
        "{:?}",
        big.outcome
    );
    // With exact readings the paper's estimator refuses readings no rigid PSD gives: its two
    // cosine-law systems disagree by 2.3 um, beyond their 1 nm agreement.
    let mut exact = scaled(1e-5);
    exact.sensing.noise.psd_sigma_mm = 0.0;
    let (e, _) = run(&exact, &START, &DESIRED, 6);
    assert!(
        matches!(e.outcome, Outcome::EstimationFailed { iteration: 1, .. }),
        "{:?}",
        e.outcome
    );
}

#[test]
fn a_backlash_larger_than_the_corrections_stalls_the_loop() {
    let mut loc = Localizer::paper();
    loc.actuation = Actuation {
        eta: 0.02,
        sigma_mm: 0.0,
    };
    loc.config.run_all = true;
    loc.config.max_iterations = 5;
    loc.as_built.backlash_mm = 0.05;
    let (r, log) = run(&loc, &START, &DESIRED, 1);
    assert!(r.converged_at.is_none(), "{:?}", r.outcome);
    let o: Vec<[f64; 6]> = log.records.iter().map(|r| r.offset).collect();
    // From measurement 3 on every correction (a few um) is smaller than the 50 um play: the
    // outputs stand still and the offsets repeat, outside the tolerance.
    assert_ne!(o[1], o[2]);
    assert_eq!(o[2], o[3]);
    assert_eq!(o[3], o[4]);
    assert!(!loc.config.within_tolerance(&o[4]));
    // Without the play the same trial converges at measurement 3.
    loc.as_built.backlash_mm = 0.0;
    let (free, _) = run(&loc, &START, &DESIRED, 1);
    assert_eq!(free.converged_at, Some(3));
}

// ---- The Table 1 motion with every term set, against the equations written out here. ----

/// The play operator of `docs/as-built.md`, written again: output follows motor.
fn play(y: &mut [Option<f64>; 6], before: &[f64; 6], m: &[f64; 6], b: f64) {
    for i in 0..6 {
        let dm = m[i] - before[i];
        let yi = match y[i] {
            None if dm == 0.0 => continue,
            None => before[i] - dm.signum() * b / 2.0,
            Some(v) => v,
        };
        y[i] = Some(yi.max(m[i] - b / 2.0).min(m[i] + b / 2.0));
    }
}

/// What the PSD reads, from the equations: the nominal aim at the desired pose, the steering, the
/// source point, the mounted PSD at the true pose and its response.
fn readings(los: &LosErrors, targets: &[[f64; 2]], desired: &Pose, truth: &Pose) -> Vec<[f64; 2]> {
    let d = desired.to_isometry();
    let r = los.psd_rotation_rad;
    let mount = Isometry::new(
        Rot3::from_rotation_vector(Vec3::new(r[0], r[1], r[2])),
        Vec3::new(
            los.psd_offset_mm[0],
            los.psd_offset_mm[1],
            los.psd_offset_mm[2],
        ),
    );
    let psd = truth.to_isometry().compose(&mount);
    let s = Vec3::new(
        los.source_offset_mm[0],
        los.source_offset_mm[1],
        los.source_offset_mm[2],
    );
    let (g, o) = (los.steering_gain_error, los.steering_offset_rad);
    targets
        .iter()
        .map(|t| {
            let u = d.transform_point(Vec3::new(t[0], 0.0, t[1])).normalized();
            let ax = (1.0 + g[0]) * u.0[0].atan2(u.0[1]) + o[0];
            let az = (1.0 + g[1]) * u.0[2].atan2(u.0[1]) + o[1];
            let v = Vec3::new(ax.tan(), 1.0, az.tan()).normalized();
            // s + v t on the plane through psd.trans with normal psd's y axis.
            let n = psd.rot.column(1);
            let tt = n.dot(psd.trans - s) / n.dot(v);
            let local = psd.inverse_transform_point(s + v * tt);
            let (x, z) = (local.0[0], local.0[2]);
            let k = 1.0 + los.psd_distortion_per_mm2 * (x * x + z * z);
            [
                (1.0 + los.psd_scale_error[0]) * x * k,
                (1.0 + los.psd_scale_error[1]) * z * k,
            ]
        })
        .collect()
}

fn every_los_term() -> LosErrors {
    LosErrors {
        source_offset_mm: [0.004, -0.006, 0.003],
        steering_gain_error: [2e-5, -1e-5],
        steering_offset_rad: [3e-6, -2e-6],
        psd_offset_mm: [0.01, 0.005, -0.008],
        psd_rotation_rad: [20e-6, -10e-6, 15e-6],
        psd_scale_error: [1e-6, -2e-6],
        psd_distortion_per_mm2: 1e-7,
    }
}

/// Checks a trial's every measurement: the outputs from the commands (per-joint eta, the play),
/// the machine's joints at the true pose (`joints_of_truth`, its own IK written in the test) and
/// the readings from the equations.
fn check_motion(
    loc: &Localizer,
    joints_of_truth: impl Fn(&Pose) -> [f64; 6],
    offsets_mm: &[f64; 6],
) -> usize {
    let (r, log) = run(loc, &START, &DESIRED, 9);
    let model = &loc.mechanism;
    let etas = loc.as_built.eta.unwrap();
    let b = loc.as_built.backlash_mm;
    let ik = |p: &Pose| model.inverse(p).unwrap().joints;
    let desired_q = ik(&DESIRED);
    let mut motor = ik(&START);
    let mut out: [Option<f64>; 6] = [None; 6];
    let mut believed = motor;
    let targets = loc.sensing.targets.as_slice();
    for (k, rec) in log.records.iter().enumerate() {
        let before = motor;
        for i in 0..6 {
            motor[i] += (1.0 + etas[i]) * (desired_q[i] - believed[i]);
        }
        play(&mut out, &before, &motor, b);
        let output: [f64; 6] = std::array::from_fn(|i| out[i].unwrap_or(motor[i]));
        for i in 0..6 {
            assert!(
                (rec.joints_mm[i] - output[i]).abs() < 1e-9,
                "k={k} joint {i}"
            );
        }
        let q_true = joints_of_truth(&rec.true_pose);
        for i in 0..6 {
            let q = output[i] + offsets_mm[i];
            assert!(
                (q_true[i] - q).abs() < 1e-9,
                "k={k} joint {i}: {} vs {q}",
                q_true[i]
            );
        }
        let expected = readings(&loc.as_built.los, targets, &DESIRED, &rec.true_pose);
        for (j, (a, e)) in log.readings[k].iter().zip(&expected).enumerate() {
            assert!(
                (a[0] - e[0]).abs() < 1e-9 && (a[1] - e[1]).abs() < 1e-9,
                "k={k} ray {j}"
            );
        }
        believed = ik(&rec.estimated_pose);
    }
    assert!(r.iterations >= 3, "{:?}", r.outcome);
    log.records.len()
}

fn as_built_table1(mechanism: Mechanism) -> Localizer {
    let mut loc = Localizer::paper().with_mechanism(mechanism);
    loc.actuation = Actuation {
        eta: 0.02,
        sigma_mm: 0.0,
    };
    loc.config.run_all = true;
    loc.config.max_iterations = 5;
    loc.as_built.joint_offset_mm = [0.003, -0.002, 0.001, 0.004, -0.001, 0.002];
    loc.as_built.eta = Some([0.02, 0.018, 0.022, 0.021, 0.019, 0.02]);
    loc.as_built.backlash_mm = 0.0005;
    loc.as_built.los = every_los_term();
    // Readings no rigid PSD gives: the estimator's agreement tests widen to 10 um.
    loc.estimator.agreement_tol_mm = 1e-2;
    loc
}

#[test]
fn the_table1_motion_on_the_3xprrs_as_built_follows_the_equations() {
    let mut loc = as_built_table1(Mechanism::paper());
    let (l, rb, th) = (
        [164.02, 163.99, 164.01],
        [150.01, 149.98, 150.0],
        [0.001, 120.002, 239.999],
    );
    let mut g = loc.mechanism.geometry();
    g.as_mut_slice()
        .copy_from_slice(&[l[0], l[1], l[2], rb[0], rb[1], rb[2], th[0], th[1], th[2]]);
    loc.as_built.geometry = Some(g);
    // The 3xPPRS's IK of `docs/model.md` (Eq. A6-A9) with chain i's own L, Rb and theta.
    let (rp, d) = (34.89f64, 300.0);
    let z0 = (164.0f64.powi(2) - (150.0f64 - rp).powi(2)).sqrt();
    let world_from_root = Isometry::new(
        Rot3::rz(90f64.to_radians()),
        Vec3::new(0.0, d + rp / 2.0, -z0),
    );
    let centroid_from_platform = Isometry::new(
        Rot3::rz(-90f64.to_radians()),
        Vec3::new(-rp / 2.0, 0.0, 0.0),
    );
    let ik = move |p: &Pose| -> [f64; 6] {
        let rc = world_from_root
            .inverse()
            .compose(&p.to_isometry())
            .compose(&centroid_from_platform.inverse());
        let mut q = [0.0; 6];
        for i in 0..3 {
            let model_theta = (120.0 * i as f64).to_radians();
            let cp = Vec3::new(rp * model_theta.cos(), rp * model_theta.sin(), 0.0);
            let p = rc.transform_point(cp);
            let loc = Rot3::rz(th[i].to_radians()).transpose().apply(p);
            let phi = (loc.0[2] / l[i]).asin();
            q[i] = loc.0[1];
            q[3 + i] = loc.0[0] - rb[i] + l[i] * phi.cos();
        }
        q
    };
    let offsets = loc.as_built.joint_offset_mm;
    assert!(check_motion(&loc, ik, &offsets) >= 3);
}

#[test]
fn the_table1_motion_on_the_hexapod_as_built_follows_the_equations() {
    let model = Hexapod::default_geometry();
    let mut loc = as_built_table1(Mechanism::Hexapod(model));
    let mut g = loc.mechanism.geometry();
    for (k, v) in g.as_mut_slice().iter_mut().enumerate() {
        *v += 0.01 * ((k as f64 * 0.7).sin());
    }
    loc.as_built.geometry = Some(g);
    // Leg lengths of the machine's joints (datasheet (a, b, c) placed at world (a, D + H - c, b)
    // and (a, -c, b)), minus the model's home legs.
    let (d, h) = (300.0, 180.0);
    let v = g.as_slice().to_vec();
    let l0 = *model.home_lengths_mm();
    let legs = move |p: &Pose| -> [f64; 6] {
        let iso = p.to_isometry();
        std::array::from_fn(|i| {
            let (b, q) = (&v[3 * i..3 * i + 3], &v[18 + 3 * i..18 + 3 * i + 3]);
            let base = Vec3::new(b[0], d + h - b[2], b[1]);
            let plat = iso.transform_point(Vec3::new(q[0], -q[2], q[1]));
            (plat - base).norm() - l0[i]
        })
    };
    let offsets = loc.as_built.joint_offset_mm;
    assert!(check_motion(&loc, legs, &offsets) >= 3);
}
