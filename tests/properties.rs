//! Property tests of the core model over random admissible poses.

mod common;

use common::{admissible_pose, pose_in_box, proptest_config};
use common::{estimate, estimate_all};
use losloc::estimation::EstimationError;
use losloc::estimation::{Eq9Mode, EstimatorConfig, EstimatorWarm, Method};
use losloc::experiment::streams;
use losloc::geometry::Rot3;
use losloc::localization::{Localizer, PoseError, TrialInput};
use losloc::mechanism::Kinematics;
use losloc::mechanisms::Mechanism;
use losloc::pprs::{IkError, Pprs};
use losloc::sensing::{Sensing, SensorNoise, Targets};
use losloc::Pose;
use proptest::prelude::*;

proptest! {
    #![proptest_config(proptest_config("proptest-regressions/properties.txt", 256))]

    #[test]
    fn ik_then_fk_returns_the_pose(p in admissible_pose()) {
        let m = Pprs::paper();
        let ik = m.inverse(&p).unwrap();
        let (back, _) = m.forward_pose(&ik.joints, &mut m.cold_start()).unwrap();
        let d = back.offset_from(&p);
        prop_assert!(d.iter().all(|v| v.abs() < 1e-9), "{:?}", d);
        // Warm start from the IK's heights converges at once to the same pose.
        let (warm, sol) = m.forward_pose(&ik.joints, &mut ik.warm.clone()).unwrap();
        prop_assert!(sol.iterations <= 2);
        prop_assert!(warm.offset_from(&p).iter().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn estimator_is_exact_on_exact_readings(
        desired in admissible_pose(),
        dx in prop::array::uniform6(-0.5f64..0.5),
        eq9_lsq in any::<bool>(),
        exhaustive in any::<bool>(),
    ) {
        let m = Pprs::paper();
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let s = Sensing::default();
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let r = s.read(&aim, &m.world_from_psd(&actual.to_isometry())).unwrap();
        let cfg = EstimatorConfig {
            eq9: if eq9_lsq { Eq9Mode::LeastSquares } else { Eq9Mode::ThreeHits },
            exhaustive,
            ..EstimatorConfig::default()
        };
        let e = estimate(&aim, &r, &m.platform_from_psd, &cfg).unwrap();
        let d = e.pose.offset_from(&actual);
        prop_assert!(d.iter().all(|v| v.abs() < 1e-8), "{:?}", d);
    }

    #[test]
    fn every_estimator_is_exact_on_exact_readings_with_any_target_pattern(
        desired in admissible_pose(),
        dx in prop::array::uniform6(-0.5f64..0.5),
        pattern in prop::sample::select(vec!["square:4", "square:8", "ring:5:7", "ring:12:6", "list:-4,-4;4,-4;4,4;-4,4;0,6;6,0"]),
    ) {
        let m = Pprs::paper();
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let s = Sensing::with_targets(Targets::parse(pattern).unwrap());
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let r = s.read(&aim, &m.world_from_psd(&actual.to_isometry())).unwrap();
        let all = estimate_all(
            &aim,
            &r,
            &m.platform_from_psd,
            &EstimatorConfig::default(),
            &SensorNoise::EXACT,
            &mut EstimatorWarm::default(),
        );
        for (k, e) in all.iter().enumerate() {
            let e = e.as_ref().map_err(|e| TestCaseError::fail(format!("{:?}: {e:?}", Method::ALL[k])))?;
            let d = e.pose.offset_from(&actual);
            prop_assert!(d.iter().all(|v| v.abs() < 1e-8), "{:?} {pattern}: {:?}", Method::ALL[k], d);
        }
    }

    #[test]
    fn euler_angles_round_trip(g in -179.0f64..179.0, b in -89.0f64..89.0, a in -179.0f64..179.0) {
        let r = Rot3::from_euler_xyz(g.to_radians(), b.to_radians(), a.to_radians());
        let (g2, b2, a2) = r.to_euler_xyz();
        prop_assert!((g2.to_degrees() - g).abs() < 1e-9);
        prop_assert!((b2.to_degrees() - b).abs() < 1e-9);
        prop_assert!((a2.to_degrees() - a).abs() < 1e-9);
        // And the matrix is orthonormal.
        let rtr = r.transpose().compose(&r);
        for i in 0..3 { for j in 0..3 {
            let identity = f64::from(u8::from(i == j));
            prop_assert!((rtr.0[i][j] - identity).abs() < 1e-14);
        }}
    }

    #[test]
    fn fk_jacobian_matches_central_differences(p in admissible_pose(), dphi in prop::array::uniform3(-0.05f64..0.05)) {
        let m = Pprs::paper();
        let ik = m.inverse(&p).unwrap();
        let ik_phi = m.angles_of(&ik.warm.heights_mm);
        let phi = [ik_phi[0] + dphi[0], ik_phi[1] + dphi[1], ik_phi[2] + dphi[2]];
        let (_, jac) = m.constraint_jacobian(&ik.joints, &phi);
        let h = 1e-6;
        for c in 0..3 {
            let mut hi = phi; hi[c] += h;
            let mut lo = phi; lo[c] -= h;
            let (fh, _) = m.constraint_jacobian(&ik.joints, &hi);
            let (fl, _) = m.constraint_jacobian(&ik.joints, &lo);
            for r in 0..3 {
                let fd = (fh[r] - fl[r]) / (2.0 * h);
                prop_assert!((fd - jac[r][c]).abs() <= 1e-6 * (1.0 + jac[r][c].abs()), "J[{}][{}] {} vs {}", r, c, jac[r][c], fd);
            }
        }
    }

    #[test]
    fn poses_anywhere_give_errors_not_panics(
        start in pose_in_box(80.0, 60.0),
        desired in pose_in_box(80.0, 60.0),
        seed in any::<u64>(),
    ) {
        let loc = Localizer::paper();
        let m = &loc.mechanism;
        let pprs = Pprs::paper();
        // What the run must say, from the kinematics checked one by one in the run's order.
        let expected = match (pprs.inverse(&start), pprs.inverse(&desired)) {
            (Err(e), _) => Some(PoseError::StartUnreachable(e.into())),
            (Ok(_), Err(e)) => Some(PoseError::DesiredUnreachable(e.into())),
            (Ok(_), Ok(ik)) => match m.check_limits(&ik.joints) {
                Err(e) => Some(PoseError::DesiredBeyondLimits(e)),
                Ok(()) => (!pprs.in_working_mode(&ik.joints, &pprs.angles_of(&ik.warm.heights_mm)))
                    .then_some(PoseError::DesiredBeyondSingularity),
            },
        };
        let (mut rng, mut sensing) = (streams::actuation_rng(seed, 0), streams::sensing_rng(seed, 0));
        let run = TrialInput::new(m, &start, &desired)
            .map(|input| loc.trial(&input, &mut rng, &mut sensing, &mut ()));
        match (run, expected) {
            (Ok(r), None) => {
                if let Some(o) = r.final_offset {
                    prop_assert!(o.iter().all(|v| v.is_finite()), "{:?}", o);
                }
            }
            (Err(e), Some(want)) => prop_assert_eq!(e, want),
            (got, want) => {
                return Err(TestCaseError::fail(format!(
                    "run gave {:?}, expected {want:?}",
                    got.err()
                )))
            }
        }
    }
}

#[test]
fn non_finite_poses_are_errors() {
    let pprs = Pprs::paper();
    let m = Mechanism::Pprs(pprs);
    let non_finite = losloc::mechanism::IkError::from(IkError::NonFinite);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let p = Pose::new(0.0, 300.0, bad, 0.0, 0.0, 0.0);
        assert_eq!(pprs.inverse(&p).err(), Some(IkError::NonFinite));
        assert_eq!(
            TrialInput::new(&m, &m.home_pose(), &p).err(),
            Some(PoseError::DesiredUnreachable(non_finite))
        );
        assert_eq!(
            TrialInput::new(&m, &p, &m.home_pose()).err(),
            Some(PoseError::StartUnreachable(non_finite))
        );
    }
}

/// Whether an estimator may fail this way on finite noisy readings: every numerical outcome may
/// happen, but never `NonFinite` (the readings are finite) and `NoStart` only for `ml`.
fn expected_failure(method: Method, e: &EstimationError) -> bool {
    match e {
        EstimationError::NonFinite => false,
        EstimationError::NoStart => method == Method::Ml,
        _ => true,
    }
}

/// Exact readings plus PSD noise from none to 10 mm (far beyond the 4 mm targets), read through
/// the sensor model and estimated by every estimator with the model's weights and thresholds:
/// each estimate is finite with positive ray lengths or fails in an expected way, and with noise
/// up to 1 nm at least 98% of the estimates succeed.
#[test]
fn estimators_on_noisy_readings_succeed_or_fail_as_expected() {
    use std::sync::atomic::{AtomicU64, Ordering};
    let (small, small_ok) = (AtomicU64::new(0), AtomicU64::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(proptest_config(
        "proptest-regressions/properties.txt",
        256,
    ));
    let cases = (
        admissible_pose(),
        prop::array::uniform6(-0.5f64..0.5),
        prop::sample::select(vec![0.0, 1e-9, 1e-6, 1e-4, 1e-2, 1.0, 10.0]),
        any::<u64>(),
        any::<bool>(),
    );
    let result = runner.run(&cases, |(desired, dx, sigma_mm, seed, exhaustive)| {
        let m = Pprs::paper();
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let s = Sensing {
            noise: SensorNoise {
                psd_sigma_mm: sigma_mm,
                ..SensorNoise::EXACT
            },
            ..Sensing::default()
        };
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let mut rng = streams::sensing_rng(seed, 0);
        let Ok(r) = s.read_noisy(&aim, &m.world_from_psd(&actual.to_isometry()), &mut rng) else {
            return Ok(()); // a miss is an outcome of the loop, not of the estimators
        };
        let cfg = EstimatorConfig {
            exhaustive,
            noise_mm: if sigma_mm > 0.0 {
                s.noise.reading_sigma_mm(aim.lengths_mm[0])
            } else {
                EstimatorConfig::default().noise_mm
            },
            ..EstimatorConfig::default()
        };
        let all = estimate_all(
            &aim,
            &r,
            &m.platform_from_psd,
            &cfg,
            &s.noise,
            &mut EstimatorWarm::default(),
        );
        for (k, e) in all.iter().enumerate() {
            let method = Method::ALL[k];
            match e {
                Ok(e) => {
                    prop_assert!(e.pose.is_finite(), "{:?}: {:?}", method, e);
                    prop_assert!(
                        e.lengths_mm.iter().all(|d| d.is_finite() && *d > 0.0),
                        "{:?}: {:?}",
                        method,
                        e
                    );
                }
                Err(e) => prop_assert!(
                    expected_failure(method, e),
                    "{:?} at sigma {} mm: {:?}",
                    method,
                    sigma_mm,
                    e
                ),
            }
            if sigma_mm <= 1e-6 {
                small.fetch_add(1, Ordering::Relaxed);
                small_ok.fetch_add(u64::from(e.is_ok()), Ordering::Relaxed);
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (n, ok) = (small.into_inner(), small_ok.into_inner());
    eprintln!("{ok} of {n} estimates succeeded with noise up to 1 nm");
    assert!(n >= 200, "only {n} estimates with noise up to 1 nm");
    assert!(
        ok as f64 >= 0.98 * n as f64,
        "{ok} of {n} estimates succeeded"
    );
}
