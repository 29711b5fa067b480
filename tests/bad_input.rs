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

#[test]
fn trial_index_without_an_experiment_says_what_it_needs() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [&[][..], &["--desired", "9,306,-10,-5,7,-2"][..]] {
        let mut args = vec!["trial".to_owned(), "--index".to_owned(), "3".to_owned()];
        args.extend(extra.iter().map(|a| a.to_string()));
        refused_with_output(
            dir.path(),
            &args,
            &["Error: --index needs --from-experiment FILE", "--index 3"],
        );
        let e = refused(&args, &[]);
        assert!(!e.contains("--desired"), "{e}");
    }
}

#[test]
fn every_trial_flag_is_checked_by_its_options_range() {
    use losloc::report::trial::{Range, TrialOption, TrialOptions};
    let dir = tempfile::tempdir().unwrap();
    for option in TrialOption::ALL {
        let range = option.range();
        let bad = match range {
            Range::Eta => "1.5",
            Range::NonNegative => "-1",
            Range::Positive | Range::Count => "0",
            other => panic!("no bad value for {other:?}"),
        };
        let flag = format!("--{}", option.name().replace('_', "-"));
        let rule = format!("{bad} must be {}", range.rule());
        refused_with_output(
            dir.path(),
            &[
                "trial",
                "--desired",
                "9,306,-10,-5,7,-2",
                flag.as_str(),
                bad,
            ]
            .map(str::to_owned),
            &[&format!("invalid value '{bad}' for '{flag} <"), &rule],
        );
        // The library's check of the options refuses the same value by the same rule.
        let v: f64 = bad.parse().unwrap();
        let mut o = TrialOptions::default();
        match option {
            TrialOption::Eta => o.eta = v,
            TrialOption::SigmaUm => o.sigma_um = v,
            TrialOption::MaxIterations => o.max_iterations = v as u32,
            TrialOption::Iterations => o.iterations = Some(v as u32),
            TrialOption::ToleranceMm => o.tolerance_mm = v,
            TrialOption::ToleranceDeg => o.tolerance_deg = v,
            TrialOption::PsdNoiseUm => o.psd_noise_um = v,
            TrialOption::PsdResolutionUm => o.psd_resolution_um = v,
            TrialOption::PointingNoiseUrad => o.pointing_noise_urad = v,
            TrialOption::ReadingsPerRay => o.readings_per_ray = v as u32,
            other => panic!("no field for {other:?}"),
        }
        assert_eq!(
            o.validate().map_err(|e| e.to_string()),
            Err(format!("{}={bad}: must be {}", option.name(), range.rule()))
        );
    }
}

// ---- Issue 28, point 7: each input that showed a problem ----

/// `losloc args` (no output file) refused with exit 2 and a first stderr line starting `start`.
fn refused_first_line(args: &[&str], start: &str) -> String {
    let out = losloc_output(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "losloc {args:?}: {stderr}");
    let first = stderr.lines().next().unwrap_or("");
    assert!(
        first.starts_with(start),
        "losloc {args:?}: want {start:?}, got:\n{stderr}"
    );
    stderr
}

#[test]
fn an_empty_sweep_axis_is_an_error() {
    bad_experiment(
        "empty-axis.toml",
        "name = \"x\"\ntrials = 5\n[sweep]\neta = []\n",
        &["sweep.eta = []", "an empty list sweeps nothing"],
    );
}

#[test]
fn a_sweep_refuses_partial_on_interrupt() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        "sweep.toml",
        "name = \"x\"\ntrials = 5\n[sweep]\neta = [0.01, 0.02]\n",
    );
    refused_with_output(
        dir.path(),
        &[
            "run".into(),
            s(&exp),
            "-q".into(),
            "--partial-on-interrupt".into(),
        ],
        &[
            "--partial-on-interrupt: ",
            "has a [sweep], which cannot stop part-way",
        ],
    );
}

#[test]
fn compare_and_bound_need_a_sensor_model() {
    bad_experiment(
        "compare.toml",
        "name = \"x\"\ntrials = 5\n[sensing]\ncompare = [\"paper\", \"ml\"]\n",
        &["sensing.compare", "needs a sensor model"],
    );
    bad_experiment(
        "bound.toml",
        "name = \"x\"\ntrials = 5\n[sensing]\nbound = \"per-measurement\"\n",
        &["sensing.bound", "needs a sensor model"],
    );
}

#[test]
fn absurd_noise_is_refused_with_its_range() {
    bad_experiment(
        "pointing.toml",
        "name = \"x\"\ntrials = 5\n[sensing]\npointing_noise_urad = 1e100\n",
        &[
            "sensing.pointing_noise_urad = 1e100",
            "must be in [0, 1000000] (1 rad)",
        ],
    );
    bad_experiment(
        "psd.toml",
        "name = \"x\"\ntrials = 5\n[sensing]\npsd_noise_um = 1e300\n",
        &[
            "sensing.psd_noise_um = 1e300",
            "must be in [0, 1000000] (1 m)",
        ],
    );
    bad_experiment(
        "eta.toml",
        "name = \"x\"\ntrials = 5\n[actuation]\neta = 1e300\n",
        &["actuation.eta = 1e300", "must be in (-1, 1]"],
    );
}

#[test]
fn trial_from_a_sweep_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        "sweep.toml",
        "name = \"x\"\ntrials = 5\n[sweep]\neta = [0.01, 0.02]\n",
    );
    refused_first_line(
        &["trial", "--from-experiment", &s(&exp), "--index", "0"],
        &format!(
            "Error: --from-experiment {}: has a [sweep] of 2 points",
            s(&exp)
        ),
    );
}

#[test]
fn negative_numbers_reach_the_range_checks() {
    let default = common::repo_path("experiments/default.toml");
    let e = refused_first_line(
        &["trial", "--from-experiment", &s(&default), "--index", "-1"],
        "error: invalid value '-1' for '--index <INDEX>': -1 is out of range: trial indices start at 0",
    );
    assert!(!e.contains("unexpected argument"), "{e}");
    let e = refused_first_line(
        &[
            "trial",
            "--desired",
            "9,306,-10,-5,7,-2",
            "--max-iterations",
            "-1",
        ],
        "error: invalid value '-1' for '--max-iterations <MAX_ITERATIONS>': -1 must be in 1..=1000",
    );
    assert!(!e.contains("unexpected argument"), "{e}");
    let g = common::repo_path("tests/golden/ci-small.json");
    let e = refused_first_line(
        &["check", &s(&g), "--against", &s(&g), "--z", "-1"],
        "error: invalid value '-1' for '--z <Z>': -1 must be > 0",
    );
    assert!(!e.contains("unexpected argument"), "{e}");
}

#[test]
fn trial_eta_has_a_range_and_huge_numbers_print_compactly() {
    let e = refused_first_line(
        &["trial", "--desired", "9,306,-10,-5,7,-2", "--eta", "1e300"],
        "error: invalid value '1e300' for '--eta <ETA>': 1e300 must be in (-1, 1]",
    );
    assert!(e.len() < 400, "{e}");
    refused_first_line(
        &[
            "trial",
            "--desired",
            "9,306,-10,-5,7,-2",
            "--sigma-um",
            "-1e300",
        ],
        "error: invalid value '-1e300' for '--sigma-um <SIGMA_UM>': -1e300 must be >= 0",
    );
}

#[test]
fn log_every_says_what_it_takes() {
    refused_first_line(
        &["run", "--trials", "5", "--log-every", "0.5"],
        "error: invalid value '0.5' for '--log-every <SECONDS>': '0.5' is not whole seconds from 1 to 86400",
    );
    refused_first_line(
        &["run", "--trials", "5", "--log-every", "0"],
        "error: invalid value '0' for '--log-every <SECONDS>': 0 is out of range: whole seconds from 1 to 86400",
    );
}

/// An empty shard is not refused (a job array runs every shard, and an empty one merges as
/// nothing), but it says so.
#[test]
fn an_empty_shard_warns() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("shard.json");
    let out = losloc_output(&[
        "run",
        "--trials",
        "100",
        "--shard",
        "1/3",
        "-q",
        "--no-timing",
        "-o",
        &s(&out_path),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.starts_with(
            "warning: shard 1/3 of 100 trials is empty: shards are cut at 1024-trial chunks, so \
             100 trials fill at most 1 shards"
        ),
        "{stderr}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(v["trials"], 0);
    // The shard that holds the trials (the last: shards are cut at chunk boundaries) does not
    // warn.
    let out = losloc_output(&[
        "run",
        "--trials",
        "100",
        "--shard",
        "2/3",
        "-q",
        "--no-timing",
        "-o",
        &s(&out_path),
    ]);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_degenerate_mechanism_is_blamed_on_its_key() {
    bad_experiment(
        "long-link.toml",
        "name = \"x\"\ntrials = 5\n[mechanism]\nlink_mm = 1e308\n",
        &[
            "mechanism.link_mm = 1e308",
            "must be in [0.001, 1000000] mm",
        ],
    );
    bad_experiment(
        "tiny-platform.toml",
        "name = \"x\"\ntrials = 5\n[mechanism]\nplatform_radius_mm = 1e-300\n",
        &[
            "mechanism.platform_radius_mm = 1e-300",
            "must be in [0.001, 1000000] mm",
        ],
    );
}

#[test]
fn a_case_outside_the_workspace_is_named_as_the_file_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        "cases.toml",
        "name = \"x\"\n[poses]\nsource = \"cases\"\nrepeats = 2\ncases = [\n\
         { start = [0, 300, 0, 0, 0, 0], desired = [1, 300, 0, 0, 0, 0] },\n\
         { start = [0, 300, 0, 0, 0, 0], desired = [0, 300, 200, 0, 0, 0] },\n]\n",
    );
    let e = refused(&["run".into(), s(&exp), "-q".into()], &[]);
    let first = e.lines().next().unwrap_or("");
    assert!(
        first.starts_with(&format!("Error: {}: poses.cases[1]: ", s(&exp))),
        "{e}"
    );
    let e = refused(
        &[
            "trial".into(),
            "--from-experiment".into(),
            s(&exp),
            "--index".into(),
            "3".into(),
        ],
        &[],
    );
    assert!(
        e.starts_with(&format!("Error: {}: poses.cases[1]: ", s(&exp))),
        "{e}"
    );
}

// ---- [map] ----

const MAP_BASE: &str = "name = \"x\"\ntrials = 5\n[map]\n";

#[test]
fn map_with_an_unknown_axis() {
    bad_experiment(
        "map-axis.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"q\"]\nbins = [4, 4]\n"),
        &["map.axes[1]", "\"q\"", "\"gamma\""],
    );
}

#[test]
fn map_with_one_axis_or_the_same_twice() {
    bad_experiment(
        "map-one-axis.toml",
        &format!("{MAP_BASE}axes = [\"x\"]\nbins = [4, 4]\n"),
        &["map.axes", "[\"x\"]", "two axes"],
    );
    bad_experiment(
        "map-same-axis.toml",
        &format!("{MAP_BASE}axes = [\"z\", \"z\"]\nbins = [4, 4]\n"),
        &["map.axes", "[\"z\", \"z\"]", "two different axes"],
    );
}

#[test]
fn map_bins_outside_their_range() {
    for (bins, path, value) in [
        ("[0, 4]", "map.bins[0]", "0"),
        ("[4, 513]", "map.bins[1]", "513"),
    ] {
        bad_experiment(
            "map-bins.toml",
            &format!("{MAP_BASE}axes = [\"x\", \"z\"]\nbins = {bins}\n"),
            &[path, value, "1..=512"],
        );
    }
    bad_experiment(
        "map-bins-count.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"z\"]\nbins = [4, 4, 4]\n"),
        &["map.bins", "[4, 4, 4]", "each of the two axes"],
    );
    bad_experiment(
        "map-bins-negative.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"z\"]\nbins = [-1, 4]\n"),
        &["map.bins[0]", "-1"],
    );
}

#[test]
fn map_with_an_unknown_key_or_a_missing_one() {
    bad_experiment(
        "map-key.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"z\"]\nbin = [4, 4]\n"),
        &["'map.bin'", "did you mean 'bins'"],
    );
    bad_experiment(
        "map-missing.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"z\"]\n"),
        &["map.bins", "missing"],
    );
}

#[test]
fn plot_map_of_an_unknown_statistic_or_a_summary_without_a_map() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(
        dir.path(),
        "mapped.toml",
        &format!("{MAP_BASE}axes = [\"x\", \"z\"]\nbins = [3, 3]\n"),
    );
    let mapped = dir.path().join("mapped.json");
    losloc_ok(&["run", &s(&exp), "-q", "-o", &s(&mapped)]);
    refused_with_output(
        dir.path(),
        &[
            "plot".to_owned(),
            s(&mapped),
            "--map".to_owned(),
            "final_offset.q_mm.mean".to_owned(),
        ],
        &[
            "mapped.json",
            "'final_offset.q_mm.mean'",
            "final_offset.x_mm.mean",
        ],
    );
    let plain = write(dir.path(), "plain.toml", "name = \"x\"\ntrials = 5\n");
    let unmapped = dir.path().join("plain.json");
    losloc_ok(&["run", &s(&plain), "-q", "-o", &s(&unmapped)]);
    refused_with_output(
        dir.path(),
        &[
            "plot".to_owned(),
            s(&unmapped),
            "--map".to_owned(),
            "trials".to_owned(),
        ],
        &["plain.json", "no maps", "[map]"],
    );
}
