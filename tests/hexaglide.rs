//! The mechanism seam put to the test by a mechanism the library does not know: the 6-PUS
//! hexaglide of `examples/hexaglide/` (written against the public API only), its kinematics
//! checked on their own, then a seeded batch run through the engine at 1 and 2 threads and as two
//! merged shards, byte for byte.

#[allow(dead_code)]
#[path = "../examples/hexaglide/hexaglide.rs"]
mod hexaglide;

use hexaglide::{Hexaglide, HexaglideParams};
use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::sampling::{self, PoseBox};
use losloc::experiment::{streams, ExperimentSpec};
use losloc::mechanism::{Extent, Kinematics};
use losloc::summary::{Summary, TrialRange};
use losloc::Pose;

fn hexaglide() -> Hexaglide {
    Hexaglide::new(HexaglideParams::default()).unwrap()
}

#[test]
fn ik_then_fk_returns_the_pose_and_the_admissibility_follows_the_rule() {
    let h = hexaglide();
    let home = h.home_pose();
    let bx = PoseBox {
        half_width_mm: 4.0,
        half_width_deg: 2.0,
    };
    let mut rng = streams::pose_rng(3, 0);
    let (mut admitted, mut rejected) = (0, 0);
    for _ in 0..300 {
        let pose = sampling::draw(&mut rng, &home, &bx);
        let Ok(a) = h.admissibility(&pose, 0.5, Extent::Complete) else {
            rejected += 1;
            continue;
        };
        if !a.admissible() {
            rejected += 1;
            continue;
        }
        admitted += 1;
        // Warm from home and cold: both return the pose the IK started from.
        let mut warm = h.cold_start();
        let sol = h.forward(&a.ik.joints, &mut warm).unwrap();
        let off = sol.pose.offset_from(&pose);
        assert!(off.iter().all(|d| d.abs() < 1e-9), "{pose:?}: {off:?}");
        assert_eq!(warm, sol.pose);
        assert!(a.ik.joints.iter().all(|q| q.abs() <= 29.5));
    }
    assert!(admitted > 200, "{admitted} admitted, {rejected} rejected");
    // Far outside the stroke: rejected by the limits, which the rule checks before any FK.
    let far = Pose::new(32.0, 300.0, 0.0, 0.0, 0.0, 0.0);
    let a = h.admissibility(&far, 0.0, Extent::UntilRejected).unwrap();
    assert!(a.beyond_limits.is_some() && !a.admissible(), "{a:?}");
    // Every slider moves with x alone (the rails are parallel to x).
    let ik = h
        .inverse(&Pose::new(1.5, 300.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap();
    assert!(
        ik.joints.iter().all(|q| (q - 1.5).abs() < 1e-9),
        "{:?}",
        ik.joints
    );
}

const EXPERIMENT: &str = r#"
name = "hexaglide-test"
seed = 11
trials = 3000
[poses]
start_half_width_mm = 5.0
start_half_width_deg = 3.0
desired_half_width_mm = 4.0
desired_half_width_deg = 2.0
"#;

fn summary(spec: &ExperimentSpec, threads: usize, range: TrialRange) -> Summary<&ExperimentSpec> {
    let opts = RunOptions {
        threads,
        progress: None,
        rows: None,
        cancel: None,
    };
    let acc = runner::run_with(spec, hexaglide(), range, opts).unwrap();
    Summary::build(spec, range, acc, true).unwrap()
}

#[test]
fn a_batch_on_the_hexaglide_is_deterministic_and_converges() {
    let spec = ExperimentSpec::from_toml_str(EXPERIMENT, "hexaglide-test.toml").unwrap();
    let all = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    let one = summary(&spec, 1, all).to_json().unwrap();
    let two = summary(&spec, 2, all).to_json().unwrap();
    assert_eq!(one, two, "1 and 2 threads differ");
    // Two shards cut at a chunk boundary, merged, equal the whole run.
    let (a, b) = (
        TrialRange {
            start: 0,
            end: 2048,
        },
        TrialRange {
            start: 2048,
            end: spec.trials(),
        },
    );
    let opts = |threads| RunOptions {
        threads,
        progress: None,
        rows: None,
        cancel: None,
    };
    let mut acc = runner::run_with(&spec, hexaglide(), a, opts(2)).unwrap();
    acc.merge(&runner::run_with(&spec, hexaglide(), b, opts(1)).unwrap());
    let merged = Summary::build(&spec, all, acc, true)
        .unwrap()
        .to_json()
        .unwrap();
    assert_eq!(merged, one, "merged shards differ from one run");
    // The loop works on it: most trials converge, every trial is counted.
    let v: serde_json::Value = serde_json::from_str(&one).unwrap();
    let outcomes = v["outcomes"].as_object().unwrap();
    let total: u64 = outcomes.values().map(|c| c.as_u64().unwrap()).sum();
    assert_eq!(total, spec.trials());
    let converged = outcomes["converged"].as_u64().unwrap();
    assert!(converged * 10 >= spec.trials() * 9, "{outcomes:?}");
    // The hexaglide's own joint names, not the 3xPPRS's, in whatever details it has.
    if let Some(details) = v["outcome_details"].as_object() {
        assert!(
            !details.keys().any(|k| k.starts_with("joint_limit_u")),
            "{details:?}"
        );
    }
}
