//! With exact readings every estimator finds the pose: random admissible poses, every
//! shipped target pattern and a few random lists, every [`Method`], zero failures and every
//! estimate within 1e-8 mm / deg of the truth.
//!
//! The poses come from a seeded ChaCha8, so every run draws the same ones: 10^5 for each pattern.

mod common;

use common::admissible;
use common::estimate_all;
use losloc::estimation::{EstimatorConfig, EstimatorWarm, Method};
use losloc::pprs::Pprs;
use losloc::sensing::{Sensing, SensorNoise, Targets};
use losloc::Pose;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The shipped patterns: the default first.
const SHIPPED: [&str; 5] = [
    "square:4",
    "square:8",
    "ring:5:7",
    "ring:12:6",
    "list:-4,-4;4,-4;4,4;-4,4;0,6;6,0",
];

/// Random `list:` patterns drawn for the test.
const RANDOM_LISTS: usize = 3;

/// Largest error (mm, deg) of an estimate from exact readings with a shipped pattern.
const EXACT_TOL: f64 = 1e-8;

/// Largest error (mm, deg) with a random list: the same as for the shipped patterns. (Before the
/// estimator polished loose estimates on the readings, one random four-point list with a nearly
/// collinear triangle left `paper-lsq` 1.4e-8 off in 2 of 10^5 draws.)
const RANDOM_LIST_TOL: f64 = 1e-8;

/// A pose uniform in home +- (20 mm, 15 deg), as the property tests draw.
fn pose_in_box(rng: &mut ChaCha8Rng) -> Pose {
    let t = |rng: &mut ChaCha8Rng| rng.random_range(-20.0..=20.0);
    let r = |rng: &mut ChaCha8Rng| rng.random_range(-15.0..=15.0);
    Pose::new(t(rng), 300.0 + t(rng), t(rng), r(rng), r(rng), r(rng))
}

/// Smallest principal spread (mm, the root of the smaller eigenvalue of the centred scatter).
fn narrowest_spread_mm(points: &[[f64; 2]]) -> f64 {
    let n = points.len() as f64;
    let mean = |k: usize| points.iter().map(|p| p[k]).sum::<f64>() / n;
    let (mx, mz) = (mean(0), mean(1));
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for p in points {
        let (x, z) = (p[0] - mx, p[1] - mz);
        (a, b, c) = (a + x * x / n, b + x * z / n, c + z * z / n);
    }
    (0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt())
        .max(0.0)
        .sqrt()
}

/// Least principal spread of a random list (mm). The shipped patterns spread 3.5-5 mm every
/// way; a nearly collinear list (a spread under 1 mm) amplifies rounding in Eq. 9 past 1e-8
/// although every root is found, which is conditioning, not a missed root.
const MIN_SPREAD_MM: f64 = 2.0;

/// A random `list:` pattern of 4 to 8 points in +-7 mm, no two closer than 2 mm, spread at least
/// [`MIN_SPREAD_MM`] every way.
fn random_list(rng: &mut ChaCha8Rng) -> String {
    let n = rng.random_range(4..=8usize);
    let mut points: Vec<[f64; 2]> = Vec::new();
    while points.len() < n || narrowest_spread_mm(&points) < MIN_SPREAD_MM {
        if points.len() == n {
            points.clear();
        }
        let p = [rng.random_range(-7.0..=7.0), rng.random_range(-7.0..=7.0)];
        if points
            .iter()
            .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 2.0)
        {
            points.push(p);
        }
    }
    let text: Vec<String> = points
        .iter()
        .map(|p| format!("{},{}", p[0], p[1]))
        .collect();
    format!("list:{}", text.join(";"))
}

/// Draws `n` admissible poses from `seed`, offsets each by up to +-0.5 mm / deg, reads exactly
/// with `pattern` and estimates with every method. Returns the failures, described.
fn failures(pattern: &str, n: usize, seed: u64, tol: f64) -> Vec<String> {
    let m = Pprs::paper();
    let s = Sensing::with_targets(Targets::parse(pattern).expect("the pattern parses"));
    let cfg = EstimatorConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut bad = Vec::new();
    let mut done = 0;
    while done < n {
        let desired = pose_in_box(&mut rng);
        if !admissible(&m, &desired) {
            continue;
        }
        done += 1;
        let dx: [f64; 6] = std::array::from_fn(|_| rng.random_range(-0.5..=0.5));
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let r = match s.read(&aim, &m.world_from_psd(&actual.to_isometry())) {
            Ok(r) => r,
            Err(e) => {
                bad.push(format!("{pattern} {desired:?} dx {dx:?}: read: {e:?}"));
                continue;
            }
        };
        let all = estimate_all(
            &aim,
            &r,
            &m.platform_from_psd,
            &cfg,
            &SensorNoise::EXACT,
            &mut EstimatorWarm::default(),
        );
        for (method, e) in Method::ALL.iter().zip(&all) {
            let outcome = match e {
                Ok(e) => {
                    let d = e.pose.offset_from(&actual);
                    let worst = d.iter().fold(0.0f64, |w, v| w.max(v.abs()));
                    if worst < tol {
                        continue;
                    }
                    format!("off by {worst:e}: {d:?}")
                }
                Err(err) => format!("{err:?}"),
            };
            bad.push(format!(
                "{} {pattern} desired {desired:?} dx {dx:?}: {outcome}",
                method.name()
            ));
        }
    }
    bad
}

/// Asserts no failure, with the tolerance of the pattern's kind.
fn assert_none(pattern: &str, n: usize, seed: u64) {
    let tol = if SHIPPED.contains(&pattern) {
        EXACT_TOL
    } else {
        RANDOM_LIST_TOL
    };
    let bad = failures(pattern, n, seed, tol);
    assert!(
        bad.is_empty(),
        "{} failures in {n} poses with {pattern}, the first:\n{}",
        bad.len(),
        bad.iter().take(10).cloned().collect::<Vec<_>>().join("\n")
    );
}

/// The patterns of the test: the shipped ones and [`RANDOM_LISTS`] random lists.
fn patterns() -> Vec<String> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x16_1157);
    let mut out: Vec<String> = SHIPPED.iter().map(|s| s.to_string()).collect();
    out.extend((0..RANDOM_LISTS).map(|_| random_list(&mut rng)));
    out
}

/// 10^5 poses with the `k`-th pattern of [`patterns`] (one test each, so they run in parallel;
/// all eight take about 40 s on one loaded core in the test profile).
fn hundred_thousand(k: usize) {
    assert_none(&patterns()[k], 100_000, 1000 + k as u64);
}

#[test]
fn square_4_the_default_never_fails() {
    hundred_thousand(0);
}

#[test]
fn square_8_never_fails() {
    hundred_thousand(1);
}

#[test]
fn ring_5_7_never_fails() {
    hundred_thousand(2);
}

#[test]
fn ring_12_6_never_fails() {
    hundred_thousand(3);
}

#[test]
fn the_six_listed_targets_never_fail() {
    hundred_thousand(4);
}

#[test]
fn random_list_1_never_fails() {
    hundred_thousand(5);
}

#[test]
fn random_list_2_never_fails() {
    hundred_thousand(6);
}

#[test]
fn random_list_3_never_fails() {
    hundred_thousand(7);
}

#[test]
fn the_random_lists_are_valid_and_varied() {
    let p = patterns();
    assert_eq!(p.len(), SHIPPED.len() + RANDOM_LISTS);
    for list in &p[SHIPPED.len()..] {
        let t = Targets::parse(list).unwrap_or_else(|e| panic!("{list}: {e:?}"));
        assert!((4..=8).contains(&t.len()), "{list}");
        let points: Vec<[f64; 2]> = list[5..]
            .split(';')
            .map(|p| {
                let (x, z) = p.split_once(',').unwrap();
                [x.parse().unwrap(), z.parse().unwrap()]
            })
            .collect();
        assert!(narrowest_spread_mm(&points) >= MIN_SPREAD_MM, "{list}");
    }
    assert_ne!(p[SHIPPED.len()], p[SHIPPED.len() + 1]);
    let square = [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]];
    assert!((narrowest_spread_mm(&square) - 4.0).abs() < 1e-12);
    assert!(narrowest_spread_mm(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]) < 1e-12);
}
