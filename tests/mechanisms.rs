//! The 6-UPS hexapod end to end, through the library and the binary, on fixed seeds:
//! the Table 1 motion without noise (offsets shrink by about -eta per measurement) and with the
//! paper's noise (converged at 3 or 4), the hexapod's default experiment byte-identical at any
//! thread count and sharding, `merge` and `check` refusing to mix mechanisms, every bad
//! `[mechanism]` refused (exit 2, the key path named, no output), and a user's joints equal to
//! the symmetric default giving the symmetric default's statistics. The assertions are on shapes
//! (docs/mechanisms.md's facts), not on tuned numbers.

mod common;

use std::path::{Path, PathBuf};

use common::{losloc_ok, losloc_output, parse_json, six_numbers};
use losloc::experiment::ExperimentSpec;
use losloc::hexapod::Hexapod;
use losloc::mechanism::Kinematics;
use losloc::mechanisms::Mechanism;
use losloc::report::trial::{self as trials, TrialOptions};
use losloc::Pose;
use serde_json::Value;

const HOME: &str = "0,300,0,0,0,0";
const TABLE1_DESIRED: &str = "9,306,-10,-5,7,-2";
const HEXAPOD_DEFAULT: &str = "experiments/hexapod-default.toml";

/// The paper's Table 1, first row (the 3xPPRS): the hexapod's first offsets differ from it.
const TABLE1_ROW1: [f64; 6] = [
    0.186786, 0.123310, -0.227655, -0.116450, 0.149631, -0.048170,
];

/// Offsets below this (mm or deg) are at rounding level: their ratios say nothing.
const ROUNDING_LEVEL: f64 = 1e-9;

fn s(p: &Path) -> &str {
    p.to_str().expect("tempdir paths are UTF-8")
}

fn write(dir: &Path, file: &str, body: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, body).unwrap();
    p
}

/// The offsets of every measurement of a trial report (JSON).
fn offsets(report: &Value) -> Vec<[f64; 6]> {
    report["iterations"]
        .as_array()
        .expect("iterations is an array")
        .iter()
        .map(|it| six_numbers(&it["offset"], "offset"))
        .collect()
}

/// The summary text before its `timing` key.
fn before_timing(text: &str) -> &str {
    let at = text
        .find("\"timing\"")
        .unwrap_or_else(|| panic!("no timing key in:\n{text}"));
    &text[..at]
}

/// The summary text after its `experiment_hash` line: every statistic, without the echo.
fn statistics(text: &str) -> &str {
    let at = text
        .find("\"experiment_hash\"")
        .unwrap_or_else(|| panic!("no experiment_hash in:\n{text}"));
    let end = text[at..].find('\n').expect("a line per key") + at;
    &text[end..]
}

/// `losloc run FILE --no-timing -q -o DIR/OUT ARGS...`, returning the summary's text.
fn run(dir: &Path, experiment: &Path, out: &str, args: &[&str]) -> String {
    let out = dir.join(out);
    let mut all = vec!["run", s(experiment), "--no-timing", "-q", "-o", s(&out)];
    all.extend_from_slice(args);
    losloc_ok(&all);
    std::fs::read_to_string(out).unwrap()
}

/// Runs `losloc args...`, requiring exit 2 with every needle in stderr; returns stderr.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let out = losloc_output(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "losloc {args:?}: want exit 2, got {:?}; stderr:\n{stderr}",
        out.status
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "losloc {args:?}: stderr lacks {n:?}:\n{stderr}"
        );
    }
    assert!(out.stdout.is_empty(), "losloc {args:?} printed output");
    stderr
}

// ---- The Table 1 motion ----

/// The Table 1 motion on the default hexapod without any noise, five measurements, from the
/// library (as `losloc trial` runs it).
fn table1_from_the_library() -> Value {
    let opts = TrialOptions {
        mechanism: trials::default_mechanism("6-UPS").expect("a shipped kind"),
        sigma_um: 0.0,
        iterations: Some(5),
        ..TrialOptions::default()
    };
    assert_eq!(opts.eta, 0.02);
    assert_eq!(opts.psd_noise_um, 0.0);
    assert_eq!(opts.pointing_noise_urad, 0.0);
    let setup = trials::setup(&opts, "test").unwrap();
    let loc = trials::localizer(&setup);
    assert_eq!(loc.mechanism.kind(), "6-UPS");
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let report = trials::run(&loc, &loc.mechanism.home_pose(), &desired, 1, 0).unwrap();
    serde_json::to_value(&report).unwrap()
}

#[test]
fn table1_motion_on_the_hexapod_shrinks_by_minus_eta_per_measurement() {
    let lib = table1_from_the_library();
    let cli = parse_json(&losloc_ok(&[
        "trial",
        "--mechanism",
        "6-UPS",
        "--start",
        HOME,
        "--desired",
        TABLE1_DESIRED,
        "--sigma-um",
        "0",
        "--iterations",
        "5",
        "--json",
    ]));
    assert_eq!(lib, cli, "the binary's trial is the library's");
    let off = offsets(&cli);
    assert_eq!(off.len(), 5);
    // The hexapod maps the overshoot differently from the 3xPPRS: its first row is not Table 1's.
    let moved = off[0]
        .iter()
        .zip(TABLE1_ROW1)
        .map(|(h, p)| (h - p).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "first offsets {:?} are Table 1's", off[0]);
    // Measurements 2-4: each offset about -eta times the previous one, axis by axis.
    let mut compared = 0;
    for (k, pair) in off.windows(2).enumerate().take(3) {
        for (axis, (&prev, &cur)) in pair[0].iter().zip(&pair[1]).enumerate() {
            if prev.abs() < ROUNDING_LEVEL || cur.abs() < ROUNDING_LEVEL {
                continue;
            }
            let ratio = cur / prev;
            assert!(
                (ratio + 0.02).abs() <= 0.01 * 0.02,
                "measurement {}, axis {axis}: ratio {ratio} (offsets {prev}, {cur})",
                k + 2
            );
            compared += 1;
        }
    }
    assert_eq!(
        compared, 18,
        "every ratio of measurements 2-4 is above rounding level"
    );
    assert_eq!(cli["converged_at"], 3, "{cli}");
}

#[test]
fn table1_motion_with_the_papers_noise_converges_at_three_mostly_else_four() {
    let dir = tempfile::tempdir().unwrap();
    let exp = common::repo_path("experiments/hexapod-table1-noise.toml");
    let spec = ExperimentSpec::from_file(&exp).unwrap();
    assert_eq!(spec.mechanism.kind(), "6-UPS");
    assert_eq!(spec.trials(), 1000);
    assert_eq!(
        (spec.actuation.eta.mean(), spec.actuation.sigma_um),
        (0.02, 0.0333)
    );
    let v = parse_json(&run(dir.path(), &exp, "t1.json", &["--threads", "2"]));
    assert_eq!(v["trials"], 1000);
    assert_eq!(v["outcomes"]["converged"], 1000, "{}", v["outcomes"]);
    let hist = v["iterations"]["histogram"]
        .as_object()
        .expect("a histogram");
    let at = |k: &str| hist.get(k).and_then(Value::as_u64).unwrap_or(0);
    let keys: Vec<&String> = hist.keys().collect();
    assert!(
        keys.iter().all(|k| *k == "3" || *k == "4"),
        "converged at other measurements: {hist:?}"
    );
    assert_eq!(at("3") + at("4"), 1000, "{hist:?}");
    assert!(at("3") > 500, "most at 3: {hist:?}");
    assert!(at("4") > 0, "the rest at 4: {hist:?}");
}

// ---- Determinism ----

#[test]
fn hexapod_default_is_byte_identical_across_threads_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let exp = common::repo_path(HEXAPOD_DEFAULT);
    // 2100 trials: three chunks of 1024 at most, one per shard of 3.
    let n = ["--trials", "2100"];
    let one = run(
        dir.path(),
        &exp,
        "one.json",
        &[&n[..], &["--threads", "1"]].concat(),
    );
    let two = run(
        dir.path(),
        &exp,
        "two.json",
        &[&n[..], &["--threads", "2"]].concat(),
    );
    assert_eq!(before_timing(&one), before_timing(&two));
    let v = parse_json(&one);
    assert_eq!(v["experiment"]["mechanism"]["kind"], "6-UPS");
    assert_eq!(v["trials"], 2100);
    let shards: Vec<PathBuf> = (0..3)
        .map(|k| {
            let shard = format!("{k}/3");
            let name = format!("shard-{k}.json");
            run(
                dir.path(),
                &exp,
                &name,
                &[&n[..], &["--shard", &shard]].concat(),
            );
            dir.path().join(name)
        })
        .collect();
    // Any order.
    let merged = losloc_ok(&["merge", s(&shards[2]), s(&shards[0]), s(&shards[1])]);
    assert_eq!(before_timing(&merged), before_timing(&one));
}

// ---- Mixing mechanisms ----

#[test]
fn merge_and_check_refuse_a_hexapod_summary_with_a_3xpprs_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hex_exp = common::repo_path(HEXAPOD_DEFAULT);
    let pprs_exp = common::repo_path("experiments/default.toml");
    // Whole runs: the mechanisms are compared before the trial ranges.
    let args = ["--trials", "300"];
    run(d, &hex_exp, "hex-0.json", &args);
    run(d, &pprs_exp, "pprs-1.json", &args);
    let (hex, pprs) = (d.join("hex-0.json"), d.join("pprs-1.json"));
    let out = d.join("merged.json");
    refused(
        &["merge", s(&hex), s(&pprs), "-o", s(&out)],
        &[
            "mechanism differs: 6-UPS in",
            "hex-0.json",
            "3xPPRS in",
            "pprs-1.json",
        ],
    );
    refused(
        &["merge", s(&pprs), s(&hex), "-o", s(&out)],
        &["mechanism differs: 3xPPRS in", "6-UPS in"],
    );
    assert!(!out.exists(), "a refused merge wrote {}", out.display());
    refused(
        &["check", s(&hex), "--against", s(&pprs)],
        &[
            "mechanism differs: 6-UPS in",
            "hex-0.json",
            "3xPPRS in",
            "pprs-1.json",
        ],
    );
    // A summary of the same mechanism is compared (here against itself: identical).
    losloc_ok(&["check", s(&hex), "--against", s(&hex)]);
}

// ---- Bad [mechanism] tables ----

/// Six datasheet points, as TOML.
fn points(p: &[[f64; 3]]) -> String {
    let rows: Vec<String> = p
        .iter()
        .map(|[a, b, c]| format!("[{a:.16e}, {b:.16e}, {c:.16e}]"))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// The symmetric default's datasheet joints, from docs/mechanisms.md's formulas (Rb = 150, Rp = 75,
/// bb = bp = 10 deg): base `(Rb cos theta_i, Rb sin theta_i, 0)`, platform `(Rp cos psi_i, ...)`.
fn default_joints() -> ([[f64; 3]; 6], [[f64; 3]; 6]) {
    let (bb, bp) = (10.0, 10.0);
    let theta = [-bb, bb, 120.0 - bb, 120.0 + bb, 240.0 - bb, 240.0 + bb];
    let psi = [
        -60.0 + bp,
        60.0 - bp,
        60.0 + bp,
        180.0 - bp,
        180.0 + bp,
        300.0 - bp,
    ];
    let at = |r: f64, deg: f64| {
        let a: f64 = f64::to_radians(deg);
        [r * a.cos(), r * a.sin(), 0.0]
    };
    (theta.map(|t| at(150.0, t)), psi.map(|p| at(75.0, p)))
}

/// `losloc run` of an experiment whose `[mechanism]` holds `table` is refused: exit 2, the file
/// and every needle named, no output file written (nor an existing one touched).
fn bad_mechanism(file: &str, table: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        file,
        &format!("name = \"bad\"\ntrials = 10\n\n[mechanism]\n{table}\n"),
    );
    let out = dir.path().join("out.json");
    let mut all = vec![file];
    all.extend_from_slice(needles);
    refused(&["run", s(&exp), "-q", "-o", s(&out)], &all);
    assert!(
        !out.exists(),
        "{file}: a refused run wrote {}",
        out.display()
    );
    std::fs::write(&out, "previous\n").unwrap();
    refused(&["run", s(&exp), "-q", "-o", s(&out)], &all);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous\n");
    let mut want = vec![file.to_string(), "out.json".to_string()];
    want.sort();
    assert_eq!(
        common::dir_entries(dir.path()),
        want,
        "a temporary file was left"
    );
}

#[test]
fn unknown_key_in_mechanism() {
    bad_mechanism(
        "unknown.toml",
        "kind = \"6-UPS\"\nbase_radius = 150.0",
        &["mechanism.base_radius", "base_radius_mm"],
    );
}

#[test]
fn key_of_the_other_kind() {
    bad_mechanism(
        "link.toml",
        "kind = \"6-UPS\"\nlink_mm = 164.0",
        &[
            "mechanism.link_mm",
            "164",
            "\"3xPPRS\"",
            "not of kind \"6-UPS\"",
        ],
    );
    bad_mechanism(
        "height.toml",
        "home_height_mm = 180.0",
        &["mechanism.home_height_mm", "180", "not of kind \"3xPPRS\""],
    );
    bad_mechanism(
        "joints-pprs.toml",
        "kind = \"3xPPRS\"\nbase_joints_mm = []",
        &["mechanism.base_joints_mm", "not of kind \"3xPPRS\""],
    );
}

#[test]
fn unknown_kind() {
    bad_mechanism(
        "kind.toml",
        "kind = \"6UPS\"",
        &["mechanism.kind", "6UPS", "\"3xPPRS\", \"6-UPS\""],
    );
}

#[test]
fn both_geometries() {
    let (base, platform) = default_joints();
    bad_mechanism(
        "both.toml",
        &format!(
            "kind = \"6-UPS\"\nplatform_half_angle_deg = 12.0\nbase_joints_mm = {}\n\
             platform_joints_mm = {}",
            points(&base),
            points(&platform)
        ),
        &["mechanism.platform_half_angle_deg", "12", "not both"],
    );
}

#[test]
fn five_and_seven_joints() {
    let (base, platform) = default_joints();
    let mut seven = platform.to_vec();
    seven.push([0.0, 0.0, 0.0]);
    bad_mechanism(
        "five.toml",
        &format!(
            "kind = \"6-UPS\"\nbase_joints_mm = {}\nplatform_joints_mm = {}",
            points(&base[..5]),
            points(&platform)
        ),
        &["mechanism.base_joints_mm", "six joints", "lists 5"],
    );
    bad_mechanism(
        "seven.toml",
        &format!(
            "kind = \"6-UPS\"\nbase_joints_mm = {}\nplatform_joints_mm = {}",
            points(&base),
            points(&seven)
        ),
        &["mechanism.platform_joints_mm", "six joints", "lists 7"],
    );
}

#[test]
fn coincident_joints() {
    let (mut base, platform) = default_joints();
    base[4] = base[2];
    bad_mechanism(
        "coincident.toml",
        &format!(
            "kind = \"6-UPS\"\nbase_joints_mm = {}\nplatform_joints_mm = {}",
            points(&base),
            points(&platform)
        ),
        &[
            "mechanism.base_joints_mm[4]",
            "mechanism.base_joints_mm[2]",
            "apart",
        ],
    );
}

#[test]
fn singular_home() {
    // Every platform joint straight in front of its base joint: six parallel legs, a twist
    // Jacobian of rank 3 at home.
    let (base, _) = default_joints();
    let table = format!(
        "kind = \"6-UPS\"\nbase_joints_mm = {}\nplatform_joints_mm = {}",
        points(&base),
        points(&base)
    );
    bad_mechanism(
        "parallel.toml",
        &table,
        &[
            "mechanism.base_joints_mm",
            "mechanism.platform_joints_mm",
            "singularity",
        ],
    );
    // The same legs from the symmetric keys: psi_i = theta_i when bp = 60 - bb, Rp = Rb.
    bad_mechanism(
        "parallel-symmetric.toml",
        "kind = \"6-UPS\"\nplatform_radius_mm = 150.0\nplatform_half_angle_deg = 50.0",
        &["mechanism.platform_half_angle_deg", "50", "singularity"],
    );
}

#[test]
fn a_stroke_that_leaves_a_leg_under_one_millimetre() {
    // Home legs about 21 mm long (H = 20 mm, each platform joint 5 deg from its base joint at
    // radius 75 mm), a stroke of 30 mm: a leg would be -9 mm at the end of its stroke.
    bad_mechanism(
        "stroke.toml",
        "kind = \"6-UPS\"\nhome_height_mm = 20.0\nbase_radius_mm = 75.0\n\
         platform_half_angle_deg = 45.0",
        &["mechanism.joint_limit_mm", "30"],
    );
}

// ---- A user's own joints ----

#[test]
fn user_joints_equal_to_the_symmetric_default_give_its_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let (base, platform) = default_joints();
    let user = write(
        dir.path(),
        "user.toml",
        &format!(
            "name = \"hexapod-default\"\nseed = 1\ntrials = 10000\n\n[mechanism]\n\
             kind = \"6-UPS\"\nbase_joints_mm = {}\nplatform_joints_mm = {}\n",
            points(&base),
            points(&platform)
        ),
    );
    // Through the library: the same joints, to the bit.
    let spec = ExperimentSpec::from_file(&user).unwrap();
    let Mechanism::Hexapod(h) = spec.mechanism() else {
        panic!("a hexapod: {:?}", spec.mechanism);
    };
    let d = Hexapod::default_geometry();
    assert_eq!(h.base_joints(), d.base_joints());
    assert_eq!(h.platform_joints(), d.platform_joints());
    assert_ne!(
        h.params(),
        d.params(),
        "the user's geometry is its own joint lists"
    );
    // Through the binary: every statistic byte-identical; the echoes differ.
    let args = ["--trials", "600", "--threads", "2"];
    let symmetric = common::repo_path(HEXAPOD_DEFAULT);
    let a = run(dir.path(), &symmetric, "symmetric.json", &args);
    let b = run(dir.path(), &user, "user.json", &args);
    assert_ne!(a, b, "the experiment echoes differ");
    assert_eq!(statistics(&a), statistics(&b));
    let v = parse_json(&b);
    assert!(
        v["experiment"]["mechanism"]["base_joints_mm"].is_array(),
        "{v}"
    );
    assert!(
        v["experiment"]["mechanism"]["base_radius_mm"].is_null(),
        "{v}"
    );
}

#[test]
fn the_default_joints_documented_in_hexapod_default_toml_are_the_default_geometry() {
    // hexapod-default.toml documents the default geometry as joint lists (commented out): they
    // must read back as the symmetric keys' joints, to the bit.
    let text = std::fs::read_to_string(common::repo_path(HEXAPOD_DEFAULT)).unwrap();
    let from = text
        .find("#   base_joints_mm = ")
        .expect("documented joints");
    let block: String = text[from..]
        .lines()
        .take_while(|l| l.starts_with("#   ") || l.starts_with("#         "))
        .map(|l| &l[1..])
        .collect::<Vec<_>>()
        .join("\n");
    assert!(block.contains("platform_joints_mm"), "{block}");
    let toml = format!("name = \"doc\"\n[mechanism]\nkind = \"6-UPS\"\n{block}\n");
    let spec = ExperimentSpec::from_toml_str(&toml, "documented").unwrap();
    let Mechanism::Hexapod(h) = spec.mechanism() else {
        panic!("a hexapod: {:?}", spec.mechanism);
    };
    let d = Hexapod::default_geometry();
    assert_eq!(h.base_joints(), d.base_joints());
    assert_eq!(h.platform_joints(), d.platform_joints());
    assert_eq!(h.home_lengths_mm(), d.home_lengths_mm());
}
