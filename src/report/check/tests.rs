use super::rows::{mean, quantile, rate};
use super::*;
use crate::experiment::runner::{self, RunOptions};
use crate::experiment::ExperimentSpec;
use crate::stats::Moments;
use crate::summary::TrialRange;

/// splitmix64 uniforms in (0, 1).
fn uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// `n` values of `draw` (given uniforms).
fn sample(seed: u64, n: usize, draw: fn(&mut dyn FnMut() -> f64) -> f64) -> Moments {
    let mut u = uniforms(seed);
    let mut m = Moments::new();
    for _ in 0..n {
        m.add(draw(&mut u));
    }
    m
}

fn exponential(u: &mut dyn FnMut() -> f64) -> f64 {
    -u().ln()
}

fn normal(u: &mut dyn FnMut() -> f64) -> f64 {
    (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()
}

fn quantile_row(g: &Moments, s: &Moments, p: f64) -> Row {
    let (qg, qs) = (|p| g.quantile(p), |p| s.quantile(p));
    quantile("q".into(), p, (&qg, g.count()), (&qs, s.count()), 0.01, 4.0).unwrap()
}

#[test]
fn rate_test_is_a_pooled_two_proportion_z_test() {
    let r = rate("r".into(), (50, 100), (50, 100), 4.0);
    assert!(r.passed && r.ratio() == 0.0);
    let r = rate("r".into(), (0, 1000), (0, 1000), 4.0);
    assert!(r.passed && r.allowed == 0.0);
    // p = 0.945, se = sqrt(p (1 - p) 2/1000) = 0.010196; diff 0.09 is 8.8 se.
    let r = rate("r".into(), (990, 1000), (900, 1000), 4.0);
    assert!(
        (r.allowed - 4.0 * 0.010_195_6).abs() < 1e-6,
        "{}",
        r.allowed
    );
    assert!(!r.passed);
    // k events against none: z = sqrt(k / (1 - p)), so 15 passes and 18 fails.
    assert!(rate("r".into(), (0, 1_000_000), (15, 1_000_000), 4.0).passed);
    assert!(!rate("r".into(), (0, 1_000_000), (18, 1_000_000), 4.0).passed);
}

#[test]
fn mean_test_uses_both_standard_errors() {
    // se = sqrt(1/100 + 1/100) = 0.1414: 0.5 is 3.5 se, 0.6 is 4.2 se.
    assert!(mean("m".into(), (1.0, 1.0, 100), (1.5, 1.0, 100), 4.0).passed);
    let r = mean("m".into(), (1.0, 1.0, 100), (1.6, 1.0, 100), 4.0);
    assert!(!r.passed);
    assert!((r.ratio() - 0.6 / (4.0 * 0.02f64.sqrt())).abs() < 1e-12);
}

#[test]
fn quantile_allowance_holds_same_distribution_samples_and_catches_a_change() {
    // 300 pairs of independent samples of 2000 from one distribution: none fails at z = 4.
    for (name, draw) in [
        (
            "exponential",
            exponential as fn(&mut dyn FnMut() -> f64) -> f64,
        ),
        ("normal", normal),
    ] {
        let mut worst: f64 = 0.0;
        for k in 0..300 {
            let g = sample(2 * k + 1, 2000, draw);
            let s = sample(2 * k + 2, 2000, draw);
            for p in [0.5, 0.9, 0.95, 0.99] {
                worst = worst.max(quantile_row(&g, &s, p).ratio());
            }
        }
        assert!(
            worst <= 1.0,
            "{name}: a same-distribution quantile moved {worst} of its limit"
        );
        // The limit is not loose either: the largest ratio is a sizeable part of it.
        assert!(worst > 0.3, "{name}: largest ratio {worst}");
    }
    // Values 30% larger: p90 of 2000 exponentials moves 0.69, about 7 standard errors.
    let g = sample(1, 2000, exponential);
    let mut u = uniforms(2);
    let mut s = Moments::new();
    for _ in 0..2000 {
        s.add(1.3 * exponential(&mut u));
    }
    assert!(!quantile_row(&g, &s, 0.9).passed);
    assert!(!quantile_row(&g, &s, 0.5).passed);
}

#[test]
fn quantile_test_fails_at_about_the_nominal_rate() {
    // At z = 2 (nominal two-sided rate 4.6%), 1000 pairs of 300 normals: the median, where
    // Wilson's interval is the normal one, fails near the nominal rate; the tails no more often.
    let rate_at = |p: f64| {
        let fails = (0..1000)
            .filter(|k| {
                let g = sample(2 * k + 7, 300, normal);
                let s = sample(2 * k + 8, 300, normal);
                let (qg, qs) = (|p| g.quantile(p), |p| s.quantile(p));
                !quantile("q".into(), p, (&qg, 300), (&qs, 300), 0.01, 2.0)
                    .unwrap()
                    .passed
            })
            .count();
        fails as f64 / 1000.0
    };
    let median = rate_at(0.5);
    assert!((0.025..=0.07).contains(&median), "median fails {median}");
    for p in [0.9, 0.95, 0.99] {
        let r = rate_at(p);
        assert!(r <= 0.07, "p{p} fails {r}");
    }
}

#[test]
fn integer_quantiles_allow_a_step_only_where_the_distribution_has_one() {
    use crate::stats::Histogram;
    let hist = |threes: u64, fours: u64| {
        let mut h = Histogram::new();
        h.add_n(3, threes);
        h.add_n(4, fours);
        h
    };
    let row = |g: &Histogram, s: &Histogram, p: f64| {
        let qg = |p| g.quantile(p).map(f64::from);
        let qs = |p| s.quantile(p).map(f64::from);
        quantile(
            "it".into(),
            p,
            (&qg, g.count()),
            (&qs, s.count()),
            0.01,
            4.0,
        )
        .unwrap()
    };
    // The median sits near the 3/4 step: 3 against 4 passes.
    let (g, s) = (hist(1010, 990), hist(990, 1010));
    let r = row(&g, &s, 0.5);
    assert_eq!((r.golden, r.summary), (3.0, 4.0));
    assert!(r.passed);
    // Far from the step it does not.
    let (g, s) = (hist(200, 1800), hist(1900, 100));
    assert!(!row(&g, &s, 0.5).passed);
}

#[test]
fn json_differences_name_leaf_paths() {
    let a: Value = serde_json::json!({"a": {"b": [1, 2, 3]}, "c": "x", "d": 1});
    let b: Value = serde_json::json!({"a": {"b": [1, 5]}, "c": "x", "e": 2});
    let d: Vec<String> = json_differences(&a, &b, 10)
        .iter()
        .map(|d| d.to_string())
        .collect();
    assert_eq!(
        d,
        [
            "a.b[1]: 2 -> 5",
            "a.b[2]: 3 -> (absent)",
            "d: 1 -> (absent)",
            "e: (absent) -> 2"
        ]
    );
    assert_eq!(json_differences(&a, &b, 2).len(), 2);
    assert!(json_differences(&a, &a, 10).is_empty());
}

/// A summary's text: `trials` trials of the default experiment with this seed and eta.
pub(crate) fn summary_text(trials: u64, seed: u64, eta: f64) -> String {
    let mut spec = ExperimentSpec::default_experiment();
    (spec.trials, spec.seed) = (trials, seed);
    spec.actuation.eta = crate::experiment::spec::Eta::One(eta);
    let range = TrialRange {
        start: 0,
        end: trials,
    };
    let opts = RunOptions {
        threads: 1,
        progress: None,
        rows: None,
        cancel: None,
    };
    let acc = runner::run(&spec, range, opts).expect("runs");
    Summary::build(spec, range, acc, true)
        .unwrap()
        .to_json()
        .unwrap()
}

fn run_check(s: &str, g: &str, statistical: bool) -> Report {
    let (s, g) = (read("s.json", s).unwrap(), read("g.json", g).unwrap());
    check(&s, &g, Tolerances::default(), statistical).unwrap()
}

#[test]
fn identical_mode_requires_every_field_and_reports_what_moved() {
    let g = summary_text(300, 5, 0.02);
    let r = run_check(&g, &g, false);
    assert_eq!(r.mode, Mode::Identical);
    assert!(r.passed(), "{}", r.render(true));
    assert!(r
        .render(false)
        .contains("identical: every field but timing matches"));
    // One count changed by one (and its state): identical mode fails, naming the field.
    let s = g.replacen("\"converged\": ", "\"converged\": 1", 1);
    let r = run_check(&s, &g, false);
    assert!(!r.passed());
    assert_eq!(r.differences.len(), 1, "{:?}", r.differences);
    assert_eq!(r.differences[0].path, "outcomes.converged");
    let text = r.render(false);
    assert!(text.contains("FAIL: 1 fields differ"), "{text}");
    assert!(text.contains("check: REGRESSION"), "{text}");
}

#[test]
fn statistical_mode_compares_another_seed_and_sees_eta() {
    let g = summary_text(600, 5, 0.02);
    let r = run_check(&summary_text(600, 6, 0.02), &g, false);
    assert!(matches!(r.mode, Mode::Statistical(_)));
    assert_eq!(r.experiment_differences.len(), 1);
    assert_eq!(r.experiment_differences[0].to_string(), "seed: 5 -> 6");
    assert!(r.passed(), "{}", r.render(true));
    let r = run_check(&summary_text(600, 5, 0.03), &g, false);
    assert!(!r.passed(), "{}", r.render(true));
    // --statistical on an identical rerun: every row at ratio 0.
    let r = run_check(&g, &g, true);
    assert_eq!(r.mode, Mode::Statistical("--statistical".into()));
    assert!(r.rows.iter().all(|x| x.ratio() == 0.0));
    assert!(r.rows.len() > 50, "{}", r.rows.len());
}

#[test]
fn bad_input_is_named() {
    let g = summary_text(100, 5, 0.02);
    let e = read("g.json", &g[..g.len() - 10]).unwrap_err().to_string();
    assert!(e.starts_with("g.json: not valid JSON (truncated?)"), "{e}");
    let e = read("x.json", "{\"name\": 1}").unwrap_err().to_string();
    assert!(
        e.starts_with("x.json: not a losloc summary of schema"),
        "{e}"
    );
    let e = read("x.json", &g.replacen("\"outcomes\"", "\"outcome\"", 1))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.json: not a losloc summary: "), "{e}");
}
