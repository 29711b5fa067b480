//! Shared generators for property tests: admissible poses of the paper's mechanism.
#![allow(dead_code)]

pub mod svg;

use losloc::estimation::{
    Estimate, EstimationError, Estimator, EstimatorConfig, EstimatorWarm, Method,
};
use losloc::geometry::Isometry;
use losloc::mechanism::Kinematics;
use losloc::pprs::Pprs;
use losloc::sensing::{Aim, Readings, SensorNoise};
use losloc::Pose;
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};

/// The seed every ordinary run of the property tests draws its cases from, so that every run of a
/// commit (CI's included) tests the same cases and gives the same verdict.
pub const PROPTEST_SEED: u64 = 0x6c6f_736c_6f63_0016;

/// Property-test configuration: `cases` cases from the fixed [`PROPTEST_SEED`], failures replayed
/// first from the committed file `regressions` (a path under the crate root, by convention
/// `proptest-regressions/<test file>.txt`).
///
/// A soak (fresh cases on every run, for hunting rare failures): `LOSLOC_PROPTEST_SOAK=1` draws a
/// random seed, `PROPTEST_CASES=N` sets the number of cases (10,000 by default in a soak), and
/// `PROPTEST_RNG_SEED=S` replays one seed; `scripts/soak-properties.sh` wraps it. A failure found
/// by a soak is written to `proptest-regressions/` and belongs in the next commit.
pub fn proptest_config(regressions: &'static str, cases: u32) -> ProptestConfig {
    // `default()` reads PROPTEST_CASES, PROPTEST_RNG_SEED and proptest's other variables.
    let mut c = ProptestConfig::default();
    let soak = std::env::var_os("LOSLOC_PROPTEST_SOAK").is_some_and(|v| !v.is_empty() && v != "0");
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = if soak { 10_000 } else { cases };
    }
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = if soak {
            RngSeed::Random
        } else {
            RngSeed::Fixed(PROPTEST_SEED)
        };
    }
    c.failure_persistence = Some(Box::new(FileFailurePersistence::Direct(regressions)));
    c
}

/// A pose uniform in home +- (half_mm, half_deg).
pub fn pose_in_box(half_mm: f64, half_deg: f64) -> impl Strategy<Value = Pose> {
    let t = -half_mm..=half_mm;
    let r = -half_deg..=half_deg;
    (t.clone(), t.clone(), t, r.clone(), r.clone(), r)
        .prop_map(|(x, y, z, g, b, a)| Pose::new(x, 300.0 + y, z, g, b, a))
}

/// True when the pose is reachable: IK on the working branch, joints within the limits, on the
/// working assembly mode, and cold-start FK returns it (the library's test, margin 0).
pub fn admissible(m: &Pprs, p: &Pose) -> bool {
    m.admissible(p, 0.0)
}

/// Every method on the same readings, in the order of [`Method::ALL`]: the paper's and the
/// least-squares estimate from `warm` (in that order), the maximum-likelihood fit from the
/// paper's estimate.
pub fn estimate_all(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    config: &EstimatorConfig,
    noise: &SensorNoise,
    warm: &mut EstimatorWarm,
) -> [Result<Estimate, EstimationError>; 3] {
    let paper = Estimator {
        method: Method::Paper,
        config: *config,
        noise: *noise,
        platform_from_psd: *platform_from_psd,
    };
    let first = paper.estimate(aim, readings, warm).result;
    let lsq = paper.with_method(Method::PaperLsq);
    let second = lsq.estimate(aim, readings, warm).result;
    let ml = paper.ml_from(aim, readings, &first);
    [first, second, ml]
}

/// The paper's estimate from a cold start.
pub fn estimate(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    config: &EstimatorConfig,
) -> Result<Estimate, EstimationError> {
    let paper = Estimator {
        method: Method::Paper,
        config: *config,
        noise: SensorNoise::EXACT,
        platform_from_psd: *platform_from_psd,
    };
    paper
        .estimate(aim, readings, &mut EstimatorWarm::default())
        .result
}

/// An admissible pose in home +- (20 mm, 15 deg).
pub fn admissible_pose() -> impl Strategy<Value = Pose> {
    let m = Pprs::paper();
    pose_in_box(20.0, 15.0).prop_filter("admissible", move |p| admissible(&m, p))
}

// ---- Helpers for the command-line tests (tests/cli.rs, tests/batch.rs). ----

/// Longest a single `losloc` invocation may take in a test before it counts as hung.
pub const CMD_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(300);

/// The crate root (where `experiments/` lives).
pub fn crate_root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path under the crate root, e.g. `repo_path("experiments/default.toml")`.
pub fn repo_path(rel: &str) -> std::path::PathBuf {
    crate_root().join(rel)
}

/// The `losloc` binary, run from the crate root with a timeout.
pub fn losloc() -> assert_cmd::Command {
    let mut c = assert_cmd::Command::cargo_bin("losloc").expect("the losloc binary is built");
    c.current_dir(crate_root()).timeout(CMD_TIMEOUT);
    // Inside a Slurm array or an Indexed Job these would turn every run into a shard.
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(var);
    }
    c
}

/// Runs `losloc args...` and returns its output (whatever the exit status).
pub fn losloc_output(args: &[&str]) -> std::process::Output {
    losloc().args(args).output().expect("losloc runs")
}

/// Runs `losloc args...`, requires exit status 0, and returns stdout.
pub fn losloc_ok(args: &[&str]) -> String {
    let out = losloc_output(args);
    assert!(
        out.status.success(),
        "losloc {args:?} failed ({:?}):\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("stdout is UTF-8")
}

/// Parses JSON text, with the text in the panic message when it is not JSON.
pub fn parse_json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}):\n{text}"))
}

/// A JSON array of exactly six numbers, as an array.
pub fn six_numbers(v: &serde_json::Value, what: &str) -> [f64; 6] {
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("{what} is not an array: {v}"));
    assert_eq!(a.len(), 6, "{what} has {} entries: {v}", a.len());
    let mut out = [0.0; 6];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x
            .as_f64()
            .unwrap_or_else(|| panic!("{what} has a non-number: {v}"));
    }
    out
}

/// The names of the entries of a folder, sorted.
pub fn dir_entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("folder is readable")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// True when `a` and `b` are the same number up to one unit in the last place. Numbers read back
/// from JSON need this: serde_json (without its `float_roundtrip` feature) may parse a decimal
/// one ulp away from the correctly rounded value that Rust's `str::parse` (used for CSV) gives.
pub fn same_f64(a: f64, b: f64) -> bool {
    a == b
        || (a.is_sign_positive() == b.is_sign_positive() && a.to_bits().abs_diff(b.to_bits()) <= 1)
}

/// [`same_f64`] for every component.
pub fn same_six(a: &[f64; 6], b: &[f64; 6]) -> bool {
    a.iter().zip(b).all(|(x, y)| same_f64(*x, *y))
}
