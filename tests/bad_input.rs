//! Bad input as a user meets it: every malformed experiment file, flag, summary or pose is refused
//! with exit status 2 and a message that names the file, the key path or flag, and the bad value;
//! an output path given with `-o` is never created, and an existing file there is left as it was.

mod common;

use std::path::{Path, PathBuf};

use common::{losloc_ok, losloc_output};

/// What an existing output file holds before a refused command; it must hold it after.
const PREVIOUS: &[u8] = b"previous content, not a summary\n";

fn s(p: &Path) -> String {
    p.to_str().expect("tempdir paths are UTF-8").to_owned()
}

/// Runs `losloc args...` and requires exit status 2 and every needle in stderr; returns stderr.
fn refused(args: &[String], needles: &[&str]) -> String {
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = losloc_output(&argv);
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
    stderr
}

/// Runs `losloc args... -o OUT` twice, requiring a refusal (see [`refused`]) both times: with OUT
/// absent (it must stay absent) and with OUT holding [`PREVIOUS`] (it must be left byte-identical).
fn refused_with_output(dir: &Path, args: &[String], needles: &[&str]) {
    let fresh = dir.join("fresh-out.json");
    let _ = std::fs::remove_file(&fresh);
    let mut a = args.to_vec();
    a.extend(["-o".to_owned(), s(&fresh)]);
    refused(&a, needles);
    assert!(!fresh.exists(), "losloc {a:?} created {}", fresh.display());

    let existing = dir.join("existing-out.json");
    std::fs::write(&existing, PREVIOUS).unwrap();
    let mut a = args.to_vec();
    a.extend(["-o".to_owned(), s(&existing)]);
    refused(&a, needles);
    assert_eq!(
        std::fs::read(&existing).unwrap(),
        PREVIOUS,
        "losloc {a:?} touched {}",
        existing.display()
    );
    // No temporary file left beside it either.
    let left: Vec<String> = common::dir_entries(dir)
        .into_iter()
        .filter(|n| n.contains("out.json") && n != "existing-out.json")
        .collect();
    assert!(left.is_empty(), "losloc {a:?} left {left:?}");
}

/// Writes `body` to `DIR/FILE`, returning the path.
fn write(dir: &Path, file: &str, body: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, body).unwrap();
    p
}

/// `losloc run FILE -q -o OUT` on an experiment file holding `body` is refused; the message names
/// the file and every needle.
fn bad_experiment(file: &str, body: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), file, body);
    let mut all = vec![file];
    all.extend_from_slice(needles);
    refused_with_output(
        dir.path(),
        &["run".to_owned(), s(&exp), "-q".to_owned()],
        &all,
    );
}

// ---- Experiment files ----

#[test]
fn not_toml() {
    bad_experiment(
        "not-toml.toml",
        "name = \"x\ntrials = 50\n",
        &["invalid TOML", "line 1"],
    );
}

#[test]
fn unknown_key_suggests_the_closest_known_one() {
    bad_experiment(
        "typo.toml",
        "name = \"x\"\ntrails = 50\n",
        &["'trails'", "did you mean 'trials'"],
    );
}

#[test]
fn unknown_key_in_a_section() {
    bad_experiment(
        "typo-section.toml",
        "name = \"x\"\ntrials = 50\n[actuation]\nsigma_mu = 0.1\n",
        &["'actuation.sigma_mu'", "did you mean 'sigma_um'"],
    );
}

#[test]
fn wrong_type() {
    bad_experiment(
        "wrong-type.toml",
        "name = \"x\"\ntrials = \"fifty\"\n",
        &["trials", "fifty"],
    );
}

#[test]
fn nan() {
    bad_experiment(
        "nan.toml",
        "name = \"x\"\ntrials = 50\n[actuation]\neta = nan\n",
        &["actuation.eta", "nan", "finite"],
    );
}

#[test]
fn infinity() {
    bad_experiment(
        "inf.toml",
        "name = \"x\"\ntrials = 50\n[actuation]\nsigma_um = inf\n",
        &["actuation.sigma_um", "inf", "finite"],
    );
}

#[test]
fn negative_sigma() {
    bad_experiment(
        "neg-sigma.toml",
        "name = \"x\"\ntrials = 50\n[actuation]\nsigma_um = -0.1\n",
        &["actuation.sigma_um", "-0.1", ">= 0"],
    );
}

#[test]
fn eta_below_minus_one() {
    bad_experiment(
        "eta.toml",
        "name = \"x\"\ntrials = 50\n[actuation]\neta = -1.5\n",
        &["actuation.eta", "-1.5", "> -1"],
    );
}

#[test]
fn zero_tolerance() {
    bad_experiment(
        "tol-zero.toml",
        "name = \"x\"\ntrials = 50\n[loop]\ntolerance_mm = 0\n",
        &["loop.tolerance_mm", "= 0", "> 0"],
    );
}

#[test]
fn negative_tolerance() {
    bad_experiment(
        "tol-neg.toml",
        "name = \"x\"\ntrials = 50\n[loop]\ntolerance_deg = -0.001\n",
        &["loop.tolerance_deg", "-0.001", "> 0"],
    );
}

#[test]
fn zero_agreement_tolerance() {
    bad_experiment(
        "agree-zero.toml",
        "name = \"x\"\ntrials = 50\n[estimator]\nagreement_tol_mm = 0\n",
        &["estimator.agreement_tol_mm", "0"],
    );
}

#[test]
fn zero_trials() {
    bad_experiment(
        "trials-zero.toml",
        "name = \"x\"\ntrials = 0\n",
        &["trials", "= 0", ">= 1"],
    );
}

#[test]
fn trials_beyond_u64() {
    bad_experiment(
        "trials-huge.toml",
        "name = \"x\"\ntrials = 99999999999999999999\n",
        &["trials", "99999999999999999999"],
    );
}

#[test]
fn joint_limits_beyond_the_mechanisms_reach() {
    bad_experiment(
        "reach.toml",
        "name = \"x\"\ntrials = 50\n[mechanism]\njoint_limit_mm = 200\n",
        &["mechanism.joint_limit_mm", "200", "reach"],
    );
}

#[test]
fn pose_box_with_no_admissible_pose() {
    // Every joint within 0.1 mm of home: no desired pose in the default box is admissible.
    bad_experiment(
        "no-pose.toml",
        "name = \"x\"\ntrials = 50\n[poses]\nstart_half_width_mm = 0\nstart_half_width_deg = 0\n\
         joint_margin_mm = 29.9\nmax_draws = 200\n",
        &["no admissible", "200 draws", "poses."],
    );
}

#[test]
fn huge_pose_box_with_one_draw() {
    bad_experiment(
        "huge-box.toml",
        "name = \"x\"\ntrials = 50\n[poses]\ndesired_half_width_mm = 1000\n\
         start_half_width_mm = 1000\nmax_draws = 1\n",
        &["no admissible", "1 draws", "poses."],
    );
}

#[test]
fn target_point_off_the_psd() {
    bad_experiment(
        "off-psd.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\n\
         targets_mm = [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 40.0]]\n",
        &["sensing.targets_mm[3]", "40", "psd_half_size_mm"],
    );
}

// ---- --shard ----

#[test]
fn negative_psd_noise() {
    bad_experiment(
        "psd-noise.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\npsd_noise_um = -0.1\n",
        &["sensing.psd_noise_um", "-0.1", ">= 0"],
    );
}

#[test]
fn zero_readings_per_ray() {
    bad_experiment(
        "readings.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\nreadings_per_ray = 0\n",
        &["sensing.readings_per_ray", "= 0", ">= 1"],
    );
}

#[test]
fn unknown_estimator_method_suggests_the_closest() {
    bad_experiment(
        "method.toml",
        "name = \"x\"\ntrials = 50\n[estimator]\nmethod = \"paper_lsq\"\n",
        &[
            "estimator.method",
            "\"paper_lsq\"",
            "did you mean \"paper-lsq\"",
        ],
    );
}

#[test]
fn target_pattern_and_list_together() {
    bad_experiment(
        "targets-both.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\ntargets = \"ring:12:6\"\n\
         targets_mm = [[-5, -5], [5, -5], [5, 5], [-5, 5]]\n",
        &["sensing.targets", "\"ring:12:6\"", "sensing.targets_mm"],
    );
}

#[test]
fn bad_target_pattern() {
    bad_experiment(
        "targets-pattern.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\ntargets = \"ring:12\"\n",
        &["sensing.targets", "\"ring:12\"", "ring:N:R"],
    );
    bad_experiment(
        "targets-off.toml",
        "name = \"x\"\ntrials = 50\n[sensing]\ntargets = \"square:10\"\n",
        &["sensing.targets", "\"square:10\"", "off the PSD"],
    );
}

#[test]
fn bad_sweep_estimator() {
    bad_experiment(
        "sweep-method.toml",
        "name = \"x\"\ntrials = 50\n[sweep]\nestimator = [\"paper\", \"ML\"]\n",
        &[
            "sweep.estimator[1]",
            "\"ML\"",
            "\"paper\", \"paper-lsq\", \"ml\"",
        ],
    );
}

#[test]
fn bad_shards() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "small.toml", "name = \"small\"\ntrials = 50\n");
    for (spec, why) in [
        ("3/3", "K must be below N"),
        ("1/0", "N must be at least 1"),
        ("-1/2", "non-negative"),
        ("x", "expected K/N"),
    ] {
        let args = [
            "run".to_owned(),
            s(&exp),
            "-q".to_owned(),
            "--shard".to_owned(),
            spec.to_owned(),
        ];
        refused_with_output(dir.path(), &args, &["--shard", &format!("'{spec}'"), why]);
    }
}

// ---- merge ----

/// Runs shards 0, 1, 2 of 3 of a 2100-trial experiment with this seed (three chunks), writing
/// `DIR/PREFIX-K.json`.
fn shards(dir: &Path, seed: u64, prefix: &str) -> Vec<PathBuf> {
    let exp = write(
        dir,
        &format!("{prefix}.toml"),
        &format!("name = \"shards\"\nseed = {seed}\ntrials = 2100\n"),
    );
    (0..3)
        .map(|k| {
            let out = dir.join(format!("{prefix}-{k}.json"));
            losloc_ok(&[
                "run",
                &s(&exp),
                "--shard",
                &format!("{k}/3"),
                "-q",
                "-o",
                &s(&out),
            ]);
            out
        })
        .collect()
}

fn merge_args(inputs: &[&PathBuf]) -> Vec<String> {
    std::iter::once("merge".to_owned())
        .chain(inputs.iter().map(|p| s(p)))
        .collect()
}

#[test]
fn merge_a_truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let sh = shards(dir.path(), 5, "a");
    let text = std::fs::read(&sh[1]).unwrap();
    let trunc = dir.path().join("truncated.json");
    std::fs::write(&trunc, &text[..text.len() / 2]).unwrap();
    refused_with_output(
        dir.path(),
        &merge_args(&[&sh[0], &trunc, &sh[2]]),
        &["truncated.json", "JSON"],
    );
}

#[test]
fn merge_a_file_from_another_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let sh = shards(dir.path(), 5, "a");
    let other = shards(dir.path(), 6, "b");
    refused_with_output(
        dir.path(),
        &merge_args(&[&sh[0], &other[1], &sh[2]]),
        &["b-1.json", "different experiment", "seed", "5", "6"],
    );
}

#[test]
fn merge_a_file_from_another_version() {
    let dir = tempfile::tempdir().unwrap();
    let sh = shards(dir.path(), 5, "a");
    let mut v: serde_json::Value = common::parse_json(&std::fs::read_to_string(&sh[1]).unwrap());
    v["engine"]["version"] = "9.9.9".into();
    let edited = dir.path().join("other-version.json");
    std::fs::write(&edited, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    refused_with_output(
        dir.path(),
        &merge_args(&[&sh[0], &edited, &sh[2]]),
        &["other-version.json", "9.9.9"],
    );
}

#[test]
fn merge_the_same_shard_twice() {
    let dir = tempfile::tempdir().unwrap();
    let sh = shards(dir.path(), 5, "a");
    refused_with_output(
        dir.path(),
        &merge_args(&[&sh[0], &sh[1], &sh[1], &sh[2]]),
        &["a-1.json", "twice"],
    );
}

// ---- check ----

#[test]
fn check_a_non_summary_json() {
    let dir = tempfile::tempdir().unwrap();
    let sh = shards(dir.path(), 5, "a");
    let bogus = write(dir.path(), "bogus.json", "{\"a\":1}\n");
    let needles = ["bogus.json", "not a losloc summary", "schema_version"];
    refused(
        &[
            "check".to_owned(),
            s(&bogus),
            "--against".to_owned(),
            s(&sh[0]),
        ],
        &needles,
    );
    refused(
        &[
            "check".to_owned(),
            s(&sh[0]),
            "--against".to_owned(),
            s(&bogus),
        ],
        &needles,
    );
}

// ---- trial ----

#[test]
fn trial_pose_with_five_numbers() {
    let dir = tempfile::tempdir().unwrap();
    refused_with_output(
        dir.path(),
        &[
            "trial".to_owned(),
            "--desired".to_owned(),
            "1,300,0,0,0".to_owned(),
        ],
        &["--desired", "1,300,0,0,0", "got 5"],
    );
    refused_with_output(
        dir.path(),
        &[
            "trial".to_owned(),
            "--start".to_owned(),
            "1,2,3,4,5".to_owned(),
            "--desired".to_owned(),
            "0,300,0,0,0,0".to_owned(),
        ],
        &["--start", "1,2,3,4,5", "got 5"],
    );
}

#[test]
fn trial_sensor_flags() {
    let dir = tempfile::tempdir().unwrap();
    let trial = |flag: &str, value: &str| {
        ["trial", "--desired", "9,306,-10,-5,7,-2", flag, value]
            .map(str::to_owned)
            .to_vec()
    };
    for (flag, value, why) in [
        (
            "--estimator",
            "least-squares",
            "possible values: paper, paper-lsq, ml",
        ),
        ("--psd-noise-um", "-1", "must be >= 0"),
        ("--psd-resolution-um", "inf", "not finite"),
        ("--pointing-noise-urad", "x", "not a number"),
        ("--readings-per-ray", "0", "1..=1000"),
        ("--targets", "ring:12", "ring:N:R"),
        ("--targets", "list:1,2;3", "'3' is not x,z"),
        ("--targets", "square:10", "off the PSD"),
        ("--targets", "list:-4,-4;0,0;4,4;-4,4", "collinear"),
    ] {
        refused_with_output(dir.path(), &trial(flag, value), &[flag, value, why]);
    }
}

#[test]
fn trial_bad_mechanism() {
    let dir = tempfile::tempdir().unwrap();
    let args = |extra: &[&str]| {
        let mut a = vec!["trial", "--desired", "9,306,-10,-5,7,-2"];
        a.extend_from_slice(extra);
        a.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    refused_with_output(
        dir.path(),
        &args(&["--mechanism", "6UPS"]),
        &["--mechanism", "6UPS", "possible values: 3xPPRS, 6-UPS"],
    );
    refused_with_output(
        dir.path(),
        &args(&["--mechanism", ""]),
        &["--mechanism", "possible values: 3xPPRS, 6-UPS"],
    );
    // --from-experiment takes the experiment's mechanism: giving both is an error.
    let replay = [
        "trial",
        "--from-experiment",
        "experiments/paper-table1.toml",
        "--index",
        "0",
        "--mechanism",
        "6-UPS",
    ]
    .map(str::to_owned);
    refused_with_output(dir.path(), &replay, &["--mechanism", "--from-experiment"]);
}
