//! The 6-UPS hexapod against `docs/mechanisms.md`: home legs and determinant, IK then FK (cold and
//! warm), the twist Jacobian against central differences of IK, a user's joints equal to the
//! default geometry, the workspace facts, the one-axis limits, every validation error's key path,
//! and no allocation in IK, FK and admissibility.

// `!(x >= y)` rejects NaN as well, as the library's checks do (its reference copies below).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{pose_in_box, proptest_config};
use losloc::experiment::sampling::{self, PoseBox};
use losloc::experiment::streams;
use losloc::geometry::{Isometry, Rot3};
use losloc::hexapod::{
    HexFkError, HexFkSolution, HexWarm, Hexapod, HexapodError, HexapodGeometry, HexapodParams,
    FK_MAX_ITERATIONS, FK_TOL_MM, ROUND_TRIP_TOL,
};
use losloc::linalg::solve_in_place;
use losloc::mechanism::{Extent, IkError, Kinematics, RoundTrip};
use losloc::Pose;
use proptest::prelude::*;

/// Which admissibility test a pose failed (the first, in `docs/mechanisms.md`'s order), or that it
/// passed all: the library's [`Kinematics::admissibility`] read as one verdict.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Verdict {
    Admissible,
    NoIk(IkError),
    BeyondLimits {
        joint: usize,
        value_mm: f64,
        limit_mm: f64,
    },
    OtherSide,
    ColdFkFailed,
    ColdFkElsewhere,
}

/// The library's admissibility of `pose` as a [`Verdict`].
fn verdict(h: &Hexapod, pose: &Pose, margin_mm: f64) -> Verdict {
    let a = match Kinematics::admissibility(h, pose, margin_mm, Extent::UntilRejected) {
        Ok(a) => a,
        Err(e) => return Verdict::NoIk(e),
    };
    if let Some(e) = a.beyond_limits {
        return Verdict::BeyondLimits {
            joint: e.joint,
            value_mm: e.value_mm,
            limit_mm: e.limit_mm,
        };
    }
    match a.round_trip {
        RoundTrip::WrongMode => Verdict::OtherSide,
        RoundTrip::FkFailed => Verdict::ColdFkFailed,
        RoundTrip::Compared(true) => Verdict::Admissible,
        RoundTrip::Compared(false) => Verdict::ColdFkElsewhere,
        other => panic!("the hexapod decides every round trip by comparing: {other:?}"),
    }
}

/// An admissible pose of the default hexapod (joint margin 0.5 mm) in home +-(20 mm, 15 deg).
fn admissible_pose() -> impl Strategy<Value = Pose> {
    let h = Hexapod::default_geometry();
    pose_in_box(20.0, 15.0).prop_filter("admissible", move |p| h.admissible(p, 0.5))
}

/// The default geometry given as a user's datasheet joints.
fn default_as_joints() -> HexapodParams {
    let (base, platform) = HexapodGeometry::DEFAULT.datasheet_joints();
    HexapodParams {
        geometry: HexapodGeometry::Joints {
            base_joints_mm: base,
            platform_joints_mm: platform,
        },
        ..HexapodParams::default()
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn home_legs_and_determinant_match_the_reference() {
    let h = Hexapod::default_geometry();
    assert_eq!(h.home_pose(), Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0));
    for (i, l) in h.home_lengths_mm().iter().enumerate() {
        assert!((l - 208.06008755).abs() < 5e-9, "leg {i}: {l}");
    }
    let det = h.home_det();
    assert!(det < 0.0 && (det / -1.47e6 - 1.0).abs() < 0.01, "{det}");
    assert_eq!(h.det_sign(&h.home_pose()), Ok(-1.0));
}

proptest! {
    #![proptest_config(proptest_config("proptest-regressions/hexapod.txt", 256))]

    #[test]
    fn ik_then_fk_returns_the_pose(
        p in admissible_pose(),
        dx in prop::array::uniform6(-1.0f64..1.0),
    ) {
        let h = Hexapod::default_geometry();
        let q = h.inverse(&p).unwrap();
        let cold = h.forward_cold(&q).unwrap();
        let d = cold.pose.offset_from(&p);
        prop_assert!(max_abs(&d) < 1e-9, "cold: {:?}", d);
        prop_assert!(cold.residual_mm <= FK_TOL_MM && cold.iterations <= 5, "{:?}", cold);
        // Warm from a pose up to (0.5 mm, 0.25 deg) away, a correction step's size.
        let near = Pose(std::array::from_fn(|i| p.0[i] + dx[i] * if i < 3 { 0.5 } else { 0.25 }));
        let warm = h.forward(&q, &near).unwrap();
        let d = warm.pose.offset_from(&p);
        prop_assert!(max_abs(&d) < 1e-9, "warm: {:?}", d);
        prop_assert!(warm.residual_mm <= FK_TOL_MM, "{:?}", warm);
        // The reported residual is the returned pose's own.
        let back = h.inverse(&warm.pose).unwrap();
        let r = max_abs(&std::array::from_fn::<f64, 6, _>(|i| back[i] - q[i]));
        prop_assert_eq!(r, warm.residual_mm);
    }

    #[test]
    fn jacobian_matches_central_differences_of_ik(p in admissible_pose()) {
        let h = Hexapod::default_geometry();
        let jac = h.jacobian(&p).unwrap();
        let iso = p.to_isometry();
        // Twist (v, w) along one axis: t + s v, or exp(s [e_k]) R (a rotation about world axis k).
        let moved = |col: usize, s: f64| -> [f64; 6] {
            let k = col % 3;
            let moved = if col < 3 {
                let mut t = iso.trans;
                t.0[k] += s;
                Isometry::new(iso.rot, t)
            } else {
                let turn = [Rot3::rx(s), Rot3::ry(s), Rot3::rz(s)][k];
                Isometry::new(turn.compose(&iso.rot), iso.trans)
            };
            h.inverse(&Pose::from_isometry(&moved)).unwrap()
        };
        for col in 0..6 {
            let s = if col < 3 { 1e-4 } else { 1e-6 };
            let (plus, minus) = (moved(col, s), moved(col, -s));
            for (row, jrow) in jac.iter().enumerate() {
                let fd = (plus[row] - minus[row]) / (2.0 * s);
                let a = jrow[col];
                prop_assert!(
                    (fd - a).abs() <= 1e-6 * (1.0 + a.abs()),
                    "row {} col {}: analytic {} central {}", row, col, a, fd
                );
            }
        }
    }

    #[test]
    fn user_joints_equal_to_the_default_are_bit_identical(
        p in admissible_pose(),
        start in admissible_pose(),
    ) {
        let d = Hexapod::default_geometry();
        let u = Hexapod::new(default_as_joints()).unwrap();
        let q = d.inverse(&p).unwrap();
        prop_assert_eq!(q, u.inverse(&p).unwrap());
        prop_assert_eq!(d.jacobian(&p), u.jacobian(&p));
        prop_assert_eq!(d.forward(&q, &start), u.forward(&q, &start));
        prop_assert_eq!(d.forward_cold(&q), u.forward_cold(&q));
        prop_assert_eq!(verdict(&d, &start, 0.5), verdict(&u, &start, 0.5));
    }
}

#[test]
fn user_joints_typed_as_decimals_give_the_default_hexapod() {
    // A user copies the default's joints as printed (shortest round-trip decimals) into a file.
    let (base, platform) = HexapodGeometry::DEFAULT.datasheet_joints();
    let text = format!(
        "{{\"base_joints_mm\": {base:?}, \"platform_joints_mm\": {platform:?}, \
         \"home_height_mm\": 180}}"
    );
    let params: HexapodParams = serde_json::from_str(&text).unwrap();
    assert_eq!(params, default_as_joints());
    let (d, u) = (Hexapod::default_geometry(), Hexapod::new(params).unwrap());
    assert_eq!(
        (d.base_joints(), d.platform_joints()),
        (u.base_joints(), u.platform_joints())
    );
    assert_eq!(
        (d.home_lengths_mm(), d.home_det()),
        (u.home_lengths_mm(), u.home_det())
    );
    // A geometry that differs is not the same hexapod (the check above can fail).
    let mut other = params;
    if let HexapodGeometry::Joints {
        platform_joints_mm, ..
    } = &mut other.geometry
    {
        platform_joints_mm[0][0] += 1e-9;
    }
    assert_ne!(
        Hexapod::new(other).unwrap().home_lengths_mm(),
        d.home_lengths_mm()
    );
}

/// Counts of [accepted, beyond limits, other rejections] over `n` seeded draws in `bx`, with the
/// most Newton steps any accepted draw's cold FK took.
fn workspace(bx: PoseBox, seed: u64, n: u32) -> ([u32; 3], usize) {
    let h = Hexapod::default_geometry();
    let home = h.home_pose();
    let mut rng = streams::pose_rng(seed, 0);
    let (mut counts, mut steps) = ([0u32; 3], 0);
    for _ in 0..n {
        let p = sampling::draw(&mut rng, &home, &bx);
        match verdict(&h, &p, 0.5) {
            Verdict::Admissible => {
                counts[0] += 1;
                let sol = h.forward_cold(&h.inverse(&p).unwrap()).unwrap();
                steps = steps.max(sol.iterations);
            }
            Verdict::BeyondLimits { .. } => counts[1] += 1,
            v => {
                eprintln!("{p:?}: {v:?}");
                counts[2] += 1;
            }
        }
    }
    (counts, steps)
}

#[test]
fn workspace_facts_of_the_default_geometry() {
    // docs/mechanisms.md: about 67% admissible in +-(20 mm, 15 deg), about 97% in +-(15, 10), every
    // rejection a joint limit, cold FK in at most 5 Newton steps.
    let n = 10_000;
    for (mm, deg, expect) in [(20.0, 15.0, 0.67), (15.0, 10.0, 0.97)] {
        let bx = PoseBox {
            half_width_mm: mm,
            half_width_deg: deg,
        };
        let (counts, steps) = workspace(bx, 1, n);
        eprintln!("+-({mm}, {deg}): {counts:?}, cold FK at most {steps} steps");
        let rate = f64::from(counts[0]) / f64::from(n);
        assert!((rate - expect).abs() < 0.03, "{rate} vs about {expect}");
        assert_eq!(counts[2], 0, "rejections other than joint limits");
        assert!(steps <= 5, "{steps}");
    }
}

#[test]
fn one_axis_workspace_limits() {
    // docs/mechanisms.md (no margin): x [-53.1, 62.0], y [-34.0, 35.7], z +-52.3 mm, gamma +-26.5,
    // beta +-40.1, alpha [-30.7, 26.5] deg. 0.1 inside each end is admissible, 0.2 beyond is not.
    let h = Hexapod::default_geometry();
    let ends = [
        (-53.1, 62.0),
        (-34.0, 35.7),
        (-52.3, 52.3),
        (-26.5, 26.5),
        (-40.1, 40.1),
        (-30.7, 26.5),
    ];
    for (axis, (lo, hi)) in ends.into_iter().enumerate() {
        for (end, inward) in [(lo, 1.0), (hi, -1.0)] {
            let at = |v: f64| {
                let mut p = h.home_pose();
                p.0[axis] += v;
                verdict(&h, &p, 0.0)
            };
            let inside = at(end + 0.1 * inward);
            assert_eq!(inside, Verdict::Admissible, "axis {axis} at {end} - 0.1");
            let outside = at(end - 0.2 * inward);
            assert!(
                matches!(outside, Verdict::BeyondLimits { .. }),
                "axis {axis} at {end} + 0.2: {outside:?}"
            );
        }
    }
}

#[test]
fn joint_limits_and_a_margin() {
    let h = Hexapod::default_geometry();
    let p = Pose::new(61.9, 300.0, 0.0, 0.0, 0.0, 0.0);
    assert!(h.admissible(&p, 0.0));
    // Joint 2 is within 0.1 mm of its limit there: a margin of 0.5 mm rejects the pose.
    let v = verdict(&h, &p, 0.5);
    assert!(
        matches!(v, Verdict::BeyondLimits { joint: 2, limit_mm, .. } if limit_mm == 29.5),
        "{v:?}"
    );
    let p = Pose::new(62.2, 300.0, 0.0, 0.0, 0.0, 0.0);
    assert!(!h.admissible(&p, 0.0));
}

#[test]
fn the_other_tests_of_admissibility_reject() {
    // With a long stroke, poses beyond the joint limits test the determinant's side and the cold
    // FK: each test rejects some draw of a wide box.
    let h = Hexapod::new(HexapodParams {
        joint_limit_mm: 200.0,
        ..HexapodParams::default()
    })
    .unwrap();
    let bx = PoseBox {
        half_width_mm: 80.0,
        half_width_deg: 60.0,
    };
    let mut rng = streams::pose_rng(2, 0);
    let mut seen = [0u32; 4];
    for _ in 0..20_000 {
        let p = sampling::draw(&mut rng, &h.home_pose(), &bx);
        match verdict(&h, &p, 0.0) {
            Verdict::Admissible => seen[0] += 1,
            Verdict::OtherSide => {
                let det = h.determinant(&p).unwrap();
                assert!(det > 0.0, "{det}");
                seen[1] += 1;
            }
            Verdict::ColdFkFailed => {
                let q = h.inverse(&p).unwrap();
                if matches!(h.forward_cold(&q), Err(HexFkError::NotConverged { .. })) {
                    seen[2] += 1;
                }
            }
            Verdict::ColdFkElsewhere => {
                let q = h.inverse(&p).unwrap();
                let back = h.forward_cold(&q).unwrap().pose;
                assert!(max_abs(&back.offset_from(&p)) > 1e-7);
                seen[3] += 1;
            }
            _ => {}
        }
    }
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
}

/// The message of `Hexapod::new`'s error for `params`.
fn error_of(params: HexapodParams) -> String {
    match Hexapod::new(params) {
        Ok(_) => panic!("{params:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

fn symmetric(rb: f64, rp: f64, bb: f64, bp: f64) -> HexapodParams {
    HexapodParams {
        geometry: HexapodGeometry::Symmetric {
            base_radius_mm: rb,
            platform_radius_mm: rp,
            base_half_angle_deg: bb,
            platform_half_angle_deg: bp,
        },
        ..HexapodParams::default()
    }
}

fn joints(edit: impl FnOnce(&mut [[f64; 3]; 6], &mut [[f64; 3]; 6])) -> HexapodParams {
    let mut p = default_as_joints();
    if let HexapodGeometry::Joints {
        base_joints_mm,
        platform_joints_mm,
    } = &mut p.geometry
    {
        edit(base_joints_mm, platform_joints_mm);
    }
    p
}

#[test]
fn every_validation_error_names_its_key_path() {
    let d = HexapodParams::default();
    let cases: Vec<(HexapodParams, &str)> = vec![
        (
            symmetric(f64::NAN, 75.0, 10.0, 10.0),
            "mechanism.base_radius_mm = NaN: must be a finite number",
        ),
        (
            symmetric(150.0, -75.0, 10.0, 10.0),
            "mechanism.platform_radius_mm = -75: must be positive",
        ),
        (
            symmetric(150.0, 75.0, 0.0, 10.0),
            "mechanism.base_half_angle_deg = 0: must be strictly between 0 and 60",
        ),
        (
            symmetric(150.0, 75.0, 10.0, 60.0),
            "mechanism.platform_half_angle_deg = 60: must be strictly between 0 and 60",
        ),
        (
            symmetric(150.0, 75.0, 1e-12, 10.0),
            "mechanism.base_half_angle_deg = 0.000000000001: base joint 1 = [",
        ),
        (
            HexapodParams {
                home_height_mm: 0.0,
                ..d
            },
            "mechanism.home_height_mm = 0: must be positive",
        ),
        (
            HexapodParams {
                joint_limit_mm: 0.0,
                ..d
            },
            "mechanism.joint_limit_mm = 0: must be positive",
        ),
        (
            HexapodParams {
                joint_limit_mm: -1.0,
                ..d
            },
            "mechanism.joint_limit_mm = -1: must be positive",
        ),
        (
            HexapodParams {
                source_distance_mm: f64::INFINITY,
                ..d
            },
            "mechanism.source_distance_mm = inf: must be a finite number",
        ),
        (
            joints(|b, _| b[3][1] = f64::NAN),
            "mechanism.base_joints_mm[3] = [",
        ),
        (
            joints(|_, p| p[4] = p[2]),
            "mechanism.platform_joints_mm[4] = [",
        ),
        (
            joints(|b, _| b[5] = [b[1][0], b[1][1] + 1e-7, b[1][2]]),
            "mechanism.base_joints_mm[5] = [",
        ),
        // Platform joint 1 moved to 0.5 mm in front of base joint 1 at home.
        (
            joints(|b, p| p[1] = [b[1][0], b[1][1], -179.5]),
            "mechanism.base_joints_mm[1] = [",
        ),
        // Rb = Rp and psi = theta: six parallel legs at home.
        (
            symmetric(100.0, 100.0, 10.0, 50.0),
            "mechanism.base_radius_mm = 100, mechanism.platform_radius_mm = 100, \
             mechanism.base_half_angle_deg = 10, mechanism.platform_half_angle_deg = 50, \
             mechanism.home_height_mm = 180: the home pose is at a direct-kinematic singularity \
             of this geometry (twist Jacobian det = 0e0; normalized by the platform radius L, |det| / \
             (L^3 prod of row norms) = 0e0 < 1e-6)",
        ),
    ];
    for (params, start) in cases {
        let msg = error_of(params);
        assert!(
            msg.starts_with(start),
            "{msg}\n  should start with\n{start}"
        );
    }
    // The short leg and the coincident joints say what is wrong with them.
    let msg = error_of(joints(|b, p| p[1] = [b[1][0], b[1][1], -179.5]));
    assert!(
        msg.contains("mechanism.platform_joints_mm[1] = [")
            && msg.contains("leg 1 (0-based) is 0.5 mm long at home"),
        "{msg}"
    );
    let msg = error_of(joints(|_, p| p[4] = p[2]));
    assert!(
        msg.contains("and mechanism.platform_joints_mm[2] = [") && msg.contains("0e0 mm apart"),
        "{msg}"
    );
    // Nearly parallel legs are singular too, whatever the scale: the test is relative.
    let msg = error_of(symmetric(100.0, 100.0, 10.0, 49.9));
    assert!(
        msg.contains("the home pose is at a direct-kinematic singularity"),
        "{msg}"
    );
    let scaled = Hexapod::new(HexapodParams {
        home_height_mm: 1800.0,
        source_distance_mm: 3000.0,
        joint_limit_mm: 300.0,
        ..symmetric(1500.0, 750.0, 10.0, 10.0)
    })
    .unwrap();
    let ratio = scaled.home_det() / Hexapod::default_geometry().home_det();
    assert!((ratio / 1000.0 - 1.0).abs() < 1e-9, "{ratio}");
    // A valid geometry is accepted (the checks can pass).
    assert!(Hexapod::new(default_as_joints()).is_ok());
    assert!(matches!(
        Hexapod::new(symmetric(100.0, 100.0, 10.0, 50.0)),
        Err(HexapodError::SingularHome { .. })
    ));
}

#[test]
fn key_paths_of_a_file() {
    // As an experiment file's `[mechanism]` table would be read (serde_path_to_error + toml).
    let read = |text: &str| -> String {
        let de = toml::Deserializer::parse(text).unwrap();
        match serde_path_to_error::deserialize::<_, HexapodParams>(de) {
            Ok(p) => format!("ok {p:?}"),
            Err(e) => format!("{}: {}", e.path(), e.inner()),
        }
    };
    assert!(read("base_radius_mm = 140").starts_with("ok "));
    let msg = read("base_radius_mm = 140\nlink_mm = 1");
    assert!(
        msg.starts_with("link_mm: ") && msg.contains("unknown field `link_mm`"),
        "{msg}"
    );
    let msg = read("base_joints_mm = [[1, 2, 3], [4, 5, 6]]\nplatform_joints_mm = []");
    assert!(
        msg.starts_with("base_joints_mm: ")
            && msg.contains("invalid length 2, expected an array of length 6"),
        "{msg}"
    );
    let six =
        "[[150, 0, 0], [75, 130, 0], [-75, 130, 0], [-150, 0, 0], [-75, -130, 0], [75, -130, 0]]";
    let msg = read(&format!(
        "base_joints_mm = {six}\nplatform_joints_mm = {six}\nplatform_half_angle_deg = 5"
    ));
    assert!(
        msg.contains("mechanism.platform_half_angle_deg = 5 conflicts with"),
        "{msg}"
    );
    let msg = read(&format!("platform_joints_mm = {six}"));
    assert!(
        msg.contains("mechanism.base_joints_mm is missing: mechanism.platform_joints_mm was given"),
        "{msg}"
    );
}

/// The FK as first written (before the chord steps): Newton on the Euler angles from `start`,
/// factoring the Jacobian at every iterate with `linalg::solve_in_place`, from the public API
/// (IK's residual, the twist Jacobian times `E`), kept as the reference of the faster FK.
fn reference_forward(h: &Hexapod, q: &[f64; 6], start: &Pose) -> Result<HexFkSolution, HexFkError> {
    if !(q.iter().all(|v| v.is_finite()) && start.is_finite()) {
        return Err(HexFkError::NonFinite { iteration: 0 });
    }
    let home = h.home_lengths_mm();
    if let Some(leg) = (0..6).find(|&i| !(home[i] + q[i] >= 1.0)) {
        let length_mm = home[leg] + q[leg];
        return Err(HexFkError::ShortLeg {
            iteration: None,
            leg,
            length_mm,
        });
    }
    let mut pose = *start;
    let mut residual_mm = f64::INFINITY;
    for it in 0..=FK_MAX_ITERATIONS {
        let ik = match h.inverse(&pose) {
            Ok(ik) => ik,
            Err(losloc::hexapod::HexIkError::ShortLeg { leg, length_mm }) => {
                return Err(HexFkError::ShortLeg {
                    iteration: Some(it),
                    leg,
                    length_mm,
                })
            }
            Err(_) => return Err(HexFkError::NonFinite { iteration: it }),
        };
        let f: [f64; 6] = std::array::from_fn(|i| ik[i] - q[i]);
        residual_mm = max_abs(&f);
        if !residual_mm.is_finite() {
            return Err(HexFkError::NonFinite { iteration: it });
        }
        if residual_mm <= FK_TOL_MM {
            return Ok(HexFkSolution {
                pose,
                iterations: it,
                factorizations: it,
                residual_mm,
            });
        }
        if it == FK_MAX_ITERATIONS {
            break;
        }
        let jac = h.jacobian(&pose).unwrap();
        let (sa, ca) = pose.0[5].to_radians().sin_cos();
        let axes = [
            pose.to_isometry().rot.column(0),
            losloc::geometry::Vec3::new(-sa, ca, 0.0),
            losloc::geometry::Vec3::new(0.0, 0.0, 1.0),
        ];
        let mut a = [0.0; 36];
        for (i, row) in jac.iter().enumerate() {
            let m = losloc::geometry::Vec3::new(row[3], row[4], row[5]);
            for k in 0..3 {
                a[i + 6 * k] = row[k];
                a[i + 6 * (3 + k)] = m.dot(axes[k]);
            }
        }
        let mut step = f;
        if solve_in_place(&mut a, 6, &mut step, 1).is_err() {
            return Err(HexFkError::Singular { iteration: it });
        }
        for k in 0..3 {
            pose.0[k] -= step[k];
            pose.0[3 + k] -= step[3 + k].to_degrees();
        }
    }
    Err(HexFkError::NotConverged {
        iterations: FK_MAX_ITERATIONS,
        residual_mm,
    })
}

/// `docs/mechanisms.md`'s admissibility as first written, on [`reference_forward`] cold from home;
/// with the cold FK's solution where it converged.
fn reference_admissibility(
    h: &Hexapod,
    pose: &Pose,
    margin_mm: f64,
) -> (Verdict, Option<HexFkSolution>) {
    let q = match h.inverse(pose) {
        Ok(q) => q,
        Err(e) => return (Verdict::NoIk(e.into()), None),
    };
    let limit_mm = h.joint_limit_mm() - margin_mm;
    if let Some(joint) = q.iter().position(|v| !(v.abs() <= limit_mm)) {
        let v = Verdict::BeyondLimits {
            joint,
            value_mm: q[joint],
            limit_mm,
        };
        return (v, None);
    }
    let det = h.determinant(pose).unwrap();
    if !(det * h.home_det() > 0.0) {
        return (Verdict::OtherSide, None);
    }
    match reference_forward(h, &q, &h.home_pose()) {
        Err(_) => (Verdict::ColdFkFailed, None),
        Ok(sol) if max_abs(&sol.pose.offset_from(pose)) <= ROUND_TRIP_TOL => {
            (Verdict::Admissible, Some(sol))
        }
        Ok(sol) => (Verdict::ColdFkElsewhere, Some(sol)),
    }
}

/// The verdict's kind: which test decided.
fn verdict_kind(v: &Verdict) -> String {
    let text = format!("{v:?}");
    text.split(['{', '(', ' ']).next().unwrap_or("").to_string()
}

#[test]
fn admissibility_decisions_match_the_newton_fk_as_first_written() {
    // 10^4 draws of the default start box on the default hexapod (accepted or beyond the limits),
    // and 10^4 of a wide box on a long-stroke hexapod, where every test of admissibility rejects
    // some draws (the other side, cold FK failures, cold FK elsewhere).
    let long = Hexapod::new(HexapodParams {
        joint_limit_mm: 200.0,
        ..HexapodParams::default()
    })
    .unwrap();
    let cases = [
        (Hexapod::default_geometry(), 20.0, 15.0, 0.5),
        (long, 80.0, 60.0, 0.0),
    ];
    for (k, (h, mm, deg, margin)) in cases.into_iter().enumerate() {
        let bx = PoseBox {
            half_width_mm: mm,
            half_width_deg: deg,
        };
        let mut rng = streams::pose_rng(11 + k as u64, 0);
        let mut kinds = std::collections::BTreeMap::<String, u32>::new();
        for n in 0..10_000 {
            let p = sampling::draw(&mut rng, &h.home_pose(), &bx);
            let (new, (old, old_fk)) = (
                verdict(&h, &p, margin),
                reference_admissibility(&h, &p, margin),
            );
            assert_eq!(new, old, "draw {n} of box {k}: {p:?}");
            // Where the reference's cold FK converged, the library's takes the same Newton
            // steps to the same pose.
            if let Some(old_fk) = old_fk {
                let new_fk = h.forward_cold(&h.inverse(&p).unwrap()).unwrap();
                assert_eq!(
                    (new_fk.pose, new_fk.iterations),
                    (old_fk.pose, old_fk.iterations),
                    "draw {n} of box {k}"
                );
            }
            let kind = verdict_kind(&new);
            *kinds.entry(kind).or_default() += 1;
        }
        eprintln!("box {k}: {kinds:?}");
        let expect: &[&str] = if k == 0 {
            &["Admissible", "BeyondLimits"]
        } else {
            &["Admissible", "ColdFkElsewhere", "ColdFkFailed", "OtherSide"]
        };
        assert_eq!(kinds.keys().map(String::as_str).collect::<Vec<_>>(), expect);
    }
}

#[test]
fn warm_fk_matches_the_newton_fk_as_first_written() {
    // Admissible poses, each solved from a nearby pose without factors, then a correction step
    // (up to 0.2 mm, 0.1 deg) further on the factors carried from that solve, as the loop does.
    let h = Hexapod::default_geometry();
    let bx = PoseBox {
        half_width_mm: 15.0,
        half_width_deg: 10.0,
    };
    let near_box = PoseBox {
        half_width_mm: 0.5,
        half_width_deg: 0.25,
    };
    let step = PoseBox {
        half_width_mm: 0.2,
        half_width_deg: 0.1,
    };
    let mut rng = streams::pose_rng(5, 0);
    let (mut solves, mut factorizations) = (0usize, 0usize);
    for _ in 0..2000 {
        let p = sampling::draw(&mut rng, &h.home_pose(), &bx);
        let next = sampling::draw(&mut rng, &p, &step);
        if !(h.admissible(&p, 0.5) && h.admissible(&next, 0.5)) {
            continue;
        }
        let q = h.inverse(&p).unwrap();
        let near = sampling::draw(&mut rng, &p, &near_box);
        let new = h.forward(&q, &near).unwrap();
        let old = reference_forward(&h, &q, &near).unwrap();
        assert!(
            max_abs(&new.pose.offset_from(&old.pose)) < 1e-10,
            "{new:?}\n{old:?}"
        );
        assert!(new.residual_mm <= FK_TOL_MM, "{new:?}");
        assert!(
            (1..=old.iterations).contains(&new.factorizations),
            "{new:?}\n{old:?}"
        );
        // The correction step, on the carried factors.
        let mut warm = HexWarm::at(near);
        h.forward_warm(&q, &mut warm).unwrap();
        assert_eq!((warm.pose, warm.has_factors()), (new.pose, true));
        let q_next = h.inverse(&next).unwrap();
        let carried = h.forward_warm(&q_next, &mut warm).unwrap();
        let old = reference_forward(&h, &q_next, &new.pose).unwrap();
        assert!(
            max_abs(&carried.pose.offset_from(&old.pose)) < 1e-10,
            "{carried:?}\n{old:?}"
        );
        assert!(max_abs(&carried.pose.offset_from(&next)) < 1e-9);
        assert_eq!(warm.pose, carried.pose);
        solves += 1;
        factorizations += carried.factorizations;
    }
    eprintln!("{solves} correction steps on carried factors: {factorizations} factorizations");
    assert!(solves > 1500, "{solves}");
    // The carried factors do the work: hardly any step needs a new factorization.
    assert!(factorizations * 10 < solves, "{factorizations} of {solves}");
}

#[test]
fn a_failed_warm_solve_leaves_the_warm_state_as_it_was() {
    let h = Hexapod::default_geometry();
    let p = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let mut warm = h.cold_start();
    let sol = h.forward_warm(&h.inverse(&p).unwrap(), &mut warm).unwrap();
    assert_eq!(warm.pose, sol.pose);
    let before = warm;
    // Leg 0 400 mm long and leg 1 108 mm: no pose has them.
    let e = h.forward_warm(&[192.0, -100.0, 0.0, 0.0, 0.0, 0.0], &mut warm);
    assert_eq!(
        e,
        h.forward(&[192.0, -100.0, 0.0, 0.0, 0.0, 0.0], &before.pose)
    );
    assert!(e.is_err() && warm == before, "{e:?}");
    // The cold start carries the home factors: its first step factors nothing.
    let near_home = h
        .inverse(&Pose::new(0.01, 300.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap();
    let cold = h.forward_cold(&near_home).unwrap();
    let newton = reference_forward(&h, &near_home, &h.home_pose()).unwrap();
    assert!(newton.iterations >= 2, "{newton:?}");
    assert_eq!(
        (cold.iterations, cold.factorizations),
        (newton.iterations, newton.iterations - 1),
        "{cold:?} {newton:?}"
    );
    assert!(h.cold_start().has_factors() && !HexWarm::at(p).has_factors());
}

#[test]
fn a_stroke_that_takes_a_leg_below_1_mm_is_an_error() {
    // Home legs are 208.06008755 mm: a limit of 207.06 leaves 1.0000875 mm, 207.07 leaves less.
    let ok = HexapodParams {
        joint_limit_mm: 207.06,
        ..HexapodParams::default()
    };
    assert!(Hexapod::new(ok).is_ok());
    let too_long = HexapodParams {
        joint_limit_mm: 207.07,
        ..HexapodParams::default()
    };
    let msg = error_of(too_long);
    assert!(
        msg.starts_with("mechanism.joint_limit_mm = 207.07: leg 0 (0-based) is 208.0600875")
            && msg.contains("mm long at home and would be 0.99")
            && msg.contains("legs must be at least 1 mm, so the limit must be at most 207.0600875"),
        "{msg}"
    );
    assert!(matches!(
        Hexapod::new(HexapodParams {
            joint_limit_mm: 500.0,
            ..HexapodParams::default()
        }),
        Err(HexapodError::StrokeTooLong {
            leg: 0,
            value: 500.0,
            ..
        })
    ));
    // A user's geometry whose leg 3 is 30 mm long at home (platform joint 150 mm in front of its
    // base joint) names that leg: a 30 mm stroke would take it to 0.
    let short = joints(|b, p| p[3] = [b[3][0], b[3][1], -150.0]);
    let msg = error_of(HexapodParams {
        joint_limit_mm: 30.0,
        ..short
    });
    assert!(
        msg.starts_with("mechanism.joint_limit_mm = 30: leg 3 (0-based) is "),
        "{msg}"
    );
}

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn ik_fk_and_admissibility_allocate_nothing() {
    assert_eq!(
        allocations_during(|| drop(std::hint::black_box(vec![1u8]))),
        1
    );
    let h = Hexapod::default_geometry();
    let p = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let near = Pose::new(9.2, 305.9, -10.1, -5.1, 7.05, -2.0);
    let far = Pose::new(0.0, 300.0, 90.0, 0.0, 0.0, 0.0);
    let n = allocations_during(|| {
        let q = h.inverse(&p).unwrap();
        std::hint::black_box(h.forward(&q, &near).unwrap());
        std::hint::black_box(h.forward_cold(&q).unwrap());
        let mut warm = h.cold_start();
        std::hint::black_box(h.forward_warm(&q, &mut warm).unwrap());
        warm.pose = near;
        std::hint::black_box(h.forward_warm(&q, &mut warm).unwrap());
        std::hint::black_box(Kinematics::admissibility(&h, &p, 0.5, Extent::Complete).ok());
        std::hint::black_box(Kinematics::admissibility(&h, &far, 0.5, Extent::Complete).ok());
        std::hint::black_box(h.forward(&[192.0, -100.0, 0.0, 0.0, 0.0, 0.0], &near).err());
        std::hint::black_box(h.jacobian(&p).unwrap());
        std::hint::black_box(h.determinant(&p).unwrap());
    });
    assert_eq!(n, 0);
}
