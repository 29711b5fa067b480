//! Property tests of the core model over random admissible poses.

mod common;

use common::{admissible_pose, pose_in_box, proptest_config};
use losloc::estimation::{
    estimate, estimate_all, Eq9Mode, EstimatorCache, EstimatorConfig, Method,
};
use losloc::geometry::Rot3;
use losloc::kinematics::Mechanism;
use losloc::localization::Localizer;
use losloc::sensing::{Readings, Sensing, SensorNoise, Targets};
use losloc::{streams, Pose};
use proptest::prelude::*;

proptest! {
    #![proptest_config(proptest_config("proptest-regressions/properties.txt", 256))]

    #[test]
    fn ik_then_fk_returns_the_pose(p in admissible_pose()) {
        let m = Mechanism::paper();
        let ik = m.inverse(&p).unwrap();
        let (back, _) = m.forward_pose(&ik.joints, &m.home_phi()).unwrap();
        let d = back.offset_from(&p);
        prop_assert!(d.iter().all(|v| v.abs() < 1e-9), "{:?}", d);
        // Warm start from the IK angles converges at once to the same pose.
        let (warm, sol) = m.forward_pose(&ik.joints, &ik.phi).unwrap();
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
        let m = Mechanism::paper();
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
        let m = Mechanism::paper();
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
            &mut EstimatorCache::default(),
        );
        for (k, e) in all.iter().enumerate() {
            let e = e.as_ref().map_err(|e| TestCaseError::fail(format!("{:?}: {e:?}", Method::ALL[k])))?;
            let d = e.pose.offset_from(&actual);
            prop_assert!(d.iter().all(|v| v.abs() < 1e-8), "{:?} {pattern}: {:?}", Method::ALL[k], d);
        }
    }

    #[test]
    fn estimator_never_panics_or_returns_non_finite_on_arbitrary_readings(
        desired in admissible_pose(),
        readings in prop::array::uniform4(prop::array::uniform2(-1e3f64..1e3)),
        scale in prop::sample::select(vec![1e-9, 1e-3, 1.0, 1e3]),
        exhaustive in any::<bool>(),
    ) {
        let m = Mechanism::paper();
        let aim = Sensing::default().aim(&m.world_from_psd(&desired.to_isometry()));
        let r = Readings::from_slice(&readings.map(|[x, z]| [x * scale, z * scale])).unwrap();
        let cfg = EstimatorConfig { exhaustive, ..EstimatorConfig::default() };
        if let Ok(e) = estimate(&aim, &r, &m.platform_from_psd, &cfg) {
            prop_assert!(e.pose.is_finite(), "{:?}", e);
            prop_assert!(e.lengths_mm.iter().all(|d| d.is_finite() && *d > 0.0));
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
        let m = Mechanism::paper();
        let ik = m.inverse(&p).unwrap();
        let phi = [ik.phi[0] + dphi[0], ik.phi[1] + dphi[1], ik.phi[2] + dphi[2]];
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
        let _ = m.inverse(&start);
        let mut rng = streams::noise_rng(seed, 0);
        if let Ok(r) = loc.run(&start, &desired, &mut rng, &mut ()) {
            if let Some(o) = r.final_offset {
                prop_assert!(o.iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn non_finite_poses_are_errors() {
    let m = Mechanism::paper();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let p = Pose::new(0.0, 300.0, bad, 0.0, 0.0, 0.0);
        assert!(m.inverse(&p).is_err());
        let loc = Localizer::paper();
        let mut rng = streams::noise_rng(1, 0);
        assert!(loc.run(&m.home_pose(), &p, &mut rng, &mut ()).is_err());
        assert!(loc.run(&p, &m.home_pose(), &mut rng, &mut ()).is_err());
    }
}
