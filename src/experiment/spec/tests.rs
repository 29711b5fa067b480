//! Tests of the experiment format: the shipped files, the defaults, and every error message.

use super::*;
use crate::mechanism::Kinematics;

const ORIGIN: &str = "experiments/x.toml";

fn experiments_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")
}

fn shipped(name: &str) -> ExperimentSpec {
    ExperimentSpec::from_file(&experiments_dir().join(name)).unwrap()
}

/// Parses `text` expecting an error, and checks that its message contains every `needle`.
fn error_of(text: &str, needles: &[&str]) -> SpecError {
    let e = ExperimentSpec::from_toml_str(text, ORIGIN).expect_err(text);
    let msg = e.to_string();
    assert!(msg.starts_with(ORIGIN), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "message {msg:?} lacks {n:?}");
    }
    e
}

/// A minimal valid file with `extra` appended.
fn with(extra: &str) -> String {
    format!("name = \"x\"\n{extra}\n")
}

#[test]
fn default_experiment_parses_and_is_the_embedded_file() {
    let from_file = shipped("default.toml");
    assert_eq!(from_file, ExperimentSpec::default_experiment());
    assert_eq!(from_file.name, "default");
    assert_eq!((from_file.seed, from_file.trials()), (1, 10_000));
    assert!(matches!(from_file.poses, PoseSource::Random(_)));
}

#[test]
fn default_file_spells_out_the_code_defaults() {
    // Everything but the name left out: the resolved spec must equal default.toml's explicit one.
    let minimal = ExperimentSpec::from_toml_str("name = \"default\"", ORIGIN).unwrap();
    assert_eq!(minimal, ExperimentSpec::default_experiment());
}

#[test]
fn default_localizer_is_the_papers() {
    let spec = ExperimentSpec::default_experiment();
    let paper = Localizer::paper();
    assert_eq!(spec.localizer(), paper);
    assert_eq!(spec.mechanism(), Mechanism::paper());
    let home = spec.mechanism().home_pose();
    for (a, b) in spec.home_pose().0.iter().zip(home.0) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", spec.home_pose(), home);
    }
}

#[test]
fn every_shipped_experiment_parses() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(experiments_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let spec = ExperimentSpec::from_file(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                Some(spec.name.as_str()),
                path.file_stem().and_then(|s| s.to_str()),
                "the name of {} is its file stem",
                path.display()
            );
            names.push(spec.name);
        }
    }
    names.sort();
    let expected = [
        "backlash",
        "ci-small",
        "default",
        "design-4",
        "design-square4",
        "hexapod-calibration",
        "hexapod-campaign",
        "hexapod-default",
        "hexapod-table1-noise",
        "hexapod-tolerances",
        "map-default",
        "map-hexapod",
        "monte-carlo-1m",
        "paper-b1",
        "paper-table1",
        "paper-table1-noise",
        "pprs-calibration",
        "psd-calibration",
        "sensing-quantization",
        "sweep-eta-sigma",
        "sweep-psd-noise",
        "sweep-psd-noise-hexapod",
    ];
    assert_eq!(names, expected);
}

#[test]
fn the_map_experiments_are_their_bases_with_a_map() {
    let mut spec = shipped("map-default.toml");
    assert!(spec.map.is_some());
    spec.name = "default".into();
    spec.map = None;
    assert_eq!(spec, ExperimentSpec::default_experiment());
    let mut spec = shipped("map-hexapod.toml");
    assert!(spec.map_geometry().is_some());
    assert_eq!(spec.sensing.psd_noise_um, 0.003);
    spec.name = "hexapod-default".into();
    spec.map = None;
    spec.sensing.psd_noise_um = 0.0;
    assert_eq!(spec, shipped("hexapod-default.toml"));
}

#[test]
fn monte_carlo_1m_is_default_with_a_million_trials() {
    let mut spec = shipped("monte-carlo-1m.toml");
    assert_eq!(spec.trials(), 1_000_000);
    spec.name = "default".into();
    spec.trials = 10_000;
    assert_eq!(spec, ExperimentSpec::default_experiment());
}

#[test]
fn paper_table1_files() {
    let t1 = shipped("paper-table1.toml");
    assert_eq!(t1.trials(), 1);
    assert_eq!(t1.actuation.sigma_um, 0.0);
    assert_eq!(t1.localizer().actuation.sigma_mm, 0.0);
    assert_eq!((t1.r#loop.max_iterations, t1.r#loop.run_all), (5, true));
    let (i, case) = t1.case_of_trial(0).unwrap();
    assert_eq!(i, 0);
    assert_eq!(case.start_pose(), t1.home_pose());
    assert_eq!(case.desired, [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]);
    assert!(t1.case_of_trial(1).is_none());

    let noisy = shipped("paper-table1-noise.toml");
    assert_eq!(noisy.trials(), 1000);
    assert_eq!(noisy.localizer().actuation, Actuation::PAPER);
    assert_eq!(noisy.r#loop, LoopSpec::default());
    assert_eq!(noisy.case_of_trial(999).unwrap().1, case);
}

#[test]
fn paper_b1_has_the_twenty_cases() {
    let b1 = shipped("paper-b1.toml");
    let PoseSource::Cases(cs) = &b1.poses else {
        panic!("paper-b1 is a cases experiment")
    };
    assert_eq!(
        (cs.cases.len(), cs.repeats, b1.trials()),
        (20, 1000, 20_000)
    );
    let labels: Vec<_> = cs.cases.iter().map(|c| c.label.clone().unwrap()).collect();
    let expected: Vec<_> = (1..=20).map(|i| format!("B1-{i}")).collect();
    assert_eq!(labels, expected);
    let first = &cs.cases[0];
    assert_eq!(first.start, [1.0, 308.0, -5.0, 10.0, -38.0, -24.0]);
    assert_eq!(first.desired, [-5.0, 293.0, -8.0, 6.0, -11.0, -5.0]);
    let second = &cs.cases[1];
    assert_eq!(second.start, [20.0, 305.0, -27.0, -16.0, -6.0, -17.0]);
    let last = &cs.cases[19];
    assert_eq!(last.start, [-12.0, 313.0, -29.0, 9.0, -6.0, -54.0]);
    assert_eq!(last.desired, [1.0, 298.0, 5.0, -3.0, -4.0, -4.0]);
    // Trial i runs case i / repeats.
    assert_eq!(b1.case_of_trial(0).unwrap().0, 0);
    assert_eq!(b1.case_of_trial(999).unwrap().0, 0);
    assert_eq!(b1.case_of_trial(1000).unwrap().0, 1);
    assert_eq!(b1.case_of_trial(19_999).unwrap().0, 19);
    assert!(b1.case_of_trial(20_000).is_none());
    assert_eq!(b1.localizer().actuation, Actuation::PAPER);
}

#[test]
fn random_experiments_have_no_cases() {
    assert!(ExperimentSpec::default_experiment()
        .case_of_trial(0)
        .is_none());
}

#[test]
fn resolved_spec_round_trips_through_json_and_toml() {
    for name in ["default.toml", "paper-b1.toml", "paper-table1.toml"] {
        let spec = shipped(name);
        let json = serde_json::to_string_pretty(&spec).unwrap();
        let back: ExperimentSpec = serde_json::from_str(&json).unwrap();
        assert_eq!(back, spec, "{name} through JSON");
        assert_eq!(serde_json::to_string_pretty(&back).unwrap(), json);
        let toml_text = toml::to_string(&spec).unwrap();
        let back = ExperimentSpec::from_toml_str(&toml_text, "<serialized>").unwrap();
        assert_eq!(back, spec, "{name} through TOML:\n{toml_text}");
    }
}

#[test]
fn serialized_spec_is_fully_resolved_in_field_order() {
    let spec = ExperimentSpec::from_toml_str(
        "name = \"t\"\n[poses]\nsource = \"cases\"\nrepeats = 3\n\
         cases = [{ start = [0, 300, 0, 0, 0, 0], desired = [1, 300, 0, 0, 0, 0] }]",
        ORIGIN,
    )
    .unwrap();
    let v = serde_json::to_value(&spec).unwrap();
    assert_eq!(v["trials"], 3);
    assert_eq!(v["seed"], 1);
    assert_eq!(v["actuation"]["sigma_um"], 0.0333);
    assert_eq!(v["estimator"]["eq9"], "three-hits");
    assert_eq!(v["loop"]["start_mode"], "exact");
    assert_eq!(v["poses"]["source"], "cases");
    assert_eq!(v["poses"]["cases"][0]["start"][1], 300.0);
    let json = serde_json::to_string(&spec).unwrap();
    let order = [
        "\"name\"",
        "\"seed\"",
        "\"trials\"",
        "\"mechanism\"",
        "\"actuation\"",
        "\"sensing\"",
        "\"estimator\"",
        "\"loop\"",
        "\"poses\"",
    ];
    let at: Vec<usize> = order.iter().map(|k| json.find(k).unwrap()).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{json}");
}

#[test]
fn integers_are_accepted_as_floats_and_options_parse() {
    let spec = ExperimentSpec::from_toml_str(
        &with(
            "[mechanism]\nlink_mm = 170\n[estimator]\neq9 = \"least-squares\"\n\
             [loop]\nstart_mode = \"from-home\"\n[actuation]\nsigma_um = 0",
        ),
        ORIGIN,
    )
    .unwrap();
    let MechanismSpec::Pprs(m) = &spec.mechanism else {
        panic!("a 3xPPRS")
    };
    assert_eq!(m.link_mm, 170.0);
    assert_eq!(spec.estimator.eq9, Eq9Mode::LeastSquares);
    assert_eq!(spec.r#loop.start_mode, StartMode::FromHome);
    assert_eq!(spec.localizer().actuation.sigma_mm, 0.0);
}

#[test]
fn cases_may_be_an_array_of_tables() {
    let spec = ExperimentSpec::from_toml_str(
        &with(
            "[poses]\nsource = \"cases\"\nrepeats = 2\n\
             [[poses.cases]]\nstart = [0, 300, 0, 0, 0, 0]\ndesired = [1, 300, 0, 0, 0, 0]\n\
             [[poses.cases]]\nlabel = \"b\"\nstart = [0, 300, 0, 0, 0, 0]\n\
             desired = [0, 301, 0, 0, 0, 0]",
        ),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(spec.trials(), 4);
    let (i, case) = spec.case_of_trial(3).unwrap();
    assert_eq!((i, case.label.as_deref()), (1, Some("b")));
}

#[test]
fn unknown_key_suggests_the_closest() {
    let e = error_of(
        &with("[actuation]\nsigma = 0.1"),
        &["unknown key 'actuation.sigma'", "did you mean 'sigma_um'?"],
    );
    assert!(
        matches!(&e, SpecError::UnknownKey { key, suggestion: Some(s), .. }
            if key == "sigma" && s == "sigma_um"),
        "{e:?}"
    );
    error_of(
        &with("seeed = 3"),
        &["unknown key 'seeed'", "did you mean 'seed'?"],
    );
    error_of(
        &with("[actuaton]\neta = 0.1"),
        &["unknown key 'actuaton'", "did you mean 'actuation'?"],
    );
    error_of(
        &with("[poses]\nsource = \"cases\"\nrepeat = 3"),
        &["unknown key 'poses.repeat'", "did you mean 'repeats'?"],
    );
    error_of(
        &with(
            "[poses]\nsource = \"cases\"\n\
             cases = [{ start = [0, 300, 0, 0, 0, 0], desired = [0, 300, 0, 0, 0, 0], lable = \"a\" }]",
        ),
        &["unknown key 'poses.cases[0].lable'", "did you mean 'label'?"],
    );
}

#[test]
fn unknown_value_suggests_the_closest() {
    error_of(
        &with("[estimator]\neq9 = \"three_hits\""),
        &[
            "estimator.eq9 = \"three_hits\"",
            "did you mean \"three-hits\"?",
        ],
    );
    error_of(
        &with("[poses]\nsource = \"randm\""),
        &["poses.source = \"randm\"", "did you mean \"random\"?"],
    );
    error_of(
        &with("[loop]\nstart_mode = \"home\""),
        &["loop.start_mode = \"home\"", "\"exact\", \"from-home\""],
    );
}

#[test]
fn wrong_type_names_the_key_and_value() {
    error_of(
        &with("[actuation]\neta = \"big\""),
        &["actuation.eta", "\"big\"", "line 3"],
    );
    error_of(&with("seed = -3"), &["seed", "-3"]);
    error_of(&with("[loop]\nrun_all = 1"), &["loop.run_all", "1"]);
    error_of(
        &with("mechanism = 3"),
        &["mechanism: invalid type: integer `3`, expected a table"],
    );
}

#[test]
fn non_finite_floats_are_rejected() {
    error_of(
        &with("[actuation]\nsigma_um = nan"),
        &["actuation.sigma_um = nan", "finite"],
    );
    error_of(
        &with("[mechanism]\nlink_mm = inf"),
        &["mechanism.link_mm = inf", "finite"],
    );
    error_of(
        &with("[loop]\ntolerance_deg = -inf"),
        &["loop.tolerance_deg = -inf", "finite"],
    );
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [4, nan], [-4, 4]]"),
        &["sensing.targets_mm[2] = [4, nan]", "finite"],
    );
}

#[test]
fn out_of_range_values_are_rejected() {
    error_of(
        &with("[actuation]\nsigma_um = -1"),
        &["experiments/x.toml: actuation.sigma_um = -1: must be >= 0"],
    );
    error_of(
        &with("[actuation]\neta = -1"),
        &["actuation.eta = -1: must be > -1"],
    );
    error_of(
        &with("[actuation]\neta = -1.5"),
        &["actuation.eta = -1.5: must be > -1"],
    );
    error_of(
        &with("[loop]\ntolerance_mm = 0"),
        &["loop.tolerance_mm = 0: must be > 0"],
    );
    error_of(
        &with("[loop]\nmax_iterations = 0"),
        &["loop.max_iterations = 0: must be >= 1"],
    );
    error_of(
        &with("[loop]\nmax_iterations = 1001"),
        &["loop.max_iterations = 1001: must be <= 1000"],
    );
    error_of(
        &with("[estimator]\nagreement_tol_mm = 0.0"),
        &["estimator.agreement_tol_mm = 0: must be > 0"],
    );
    error_of(
        &with("[sensing]\npsd_half_size_mm = 0"),
        &["sensing.psd_half_size_mm = 0"],
    );
    error_of(
        &with("[poses]\njoint_margin_mm = 30"),
        &["poses.joint_margin_mm = 30", "joint_limit_mm"],
    );
    error_of(
        &with("[poses]\nstart_half_width_deg = -1"),
        &["poses.start_half_width_deg = -1: must be >= 0"],
    );
    error_of(&with("[poses]\nmax_draws = 0"), &["poses.max_draws = 0"]);
    error_of("name = \"bad name\"", &["name = \"bad name\""]);
    error_of("name = \"\"", &["name = \"\""]);
}

#[test]
fn trial_counts_are_checked() {
    error_of(&with("trials = 0"), &["trials = 0: must be >= 1"]);
    error_of(&with("trials = -5"), &["trials", "-5"]);
    // Beyond i64: the TOML integer does not fit; the message names the key and shows the line.
    error_of(
        &with("trials = 99999999999999999999"),
        &["trials: ", "99999999999999999999", "line 2"],
    );
}

#[test]
fn mechanism_rules_are_checked() {
    error_of(
        &with("[mechanism]\njoint_limit_mm = 120"),
        &[
            "mechanism.joint_limit_mm = 120",
            "beyond the mechanism's reach",
            "115.11",
        ],
    );
    error_of(
        &with("[mechanism]\nlink_mm = 100"),
        &["mechanism.link_mm = 100", "home"],
    );
    error_of(
        &with("[mechanism]\nplatform_radius_mm = 150"),
        &["mechanism.platform_radius_mm = 150", "base_radius_mm"],
    );
    error_of(
        &with("[mechanism]\nsource_distance_mm = -300"),
        &["mechanism.source_distance_mm = -300: must be > 0"],
    );
}

#[test]
fn sensing_rules_are_checked() {
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [12, 4], [-4, 4]]"),
        &["sensing.targets_mm[2] = [12, 4]", "off the PSD"],
    );
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [4, 10], [-4, 4]]"),
        &["sensing.targets_mm[2] = [4, 10]", "off the PSD"],
    );
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [0, 0], [4, 4], [-4, 4]]"),
        &[
            "sensing.targets_mm",
            "[-4, -4], [0, 0], [4, 4]",
            "collinear",
        ],
    );
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [4, 4], [0, 0]]"),
        &["targets 1, 3, 4 are collinear"],
    );
    error_of(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [4, 4]]"),
        &["sensing.targets_mm", "3"],
    );
}

const CASE: &str = "{ start = [0, 300, 0, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] }";

fn cases_file(cases: &str, extra: &str) -> String {
    with(&format!(
        "{extra}\n[poses]\nsource = \"cases\"\nrepeats = 10\ncases = [{cases}]"
    ))
}

#[test]
fn pose_rules_are_checked() {
    error_of(
        &cases_file(
            &format!("{CASE}, {CASE}, {CASE}, {{ start = [0, 300, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] }}"),
            "",
        ),
        &["poses.cases[3].start", "invalid length 5", "line 6"],
    );
    error_of(
        &cases_file(
            &format!("{CASE}, {{ label = \"n\", start = [0, 300, 0, 0, 0, 0], desired = [nan, 306, -10, -5, 7, -2] }}"),
            "",
        ),
        &["poses.cases[1].desired = [nan, 306, -10, -5, 7, -2]", "finite", "\"n\""],
    );
    error_of(&cases_file("", ""), &["poses.cases = []", "at least one"]);
    error_of(
        &with("[poses]\nsource = \"cases\"\nrepeats = 2"),
        &["poses.cases: required key is missing"],
    );
    error_of(
        &cases_file(CASE, "").replace("repeats = 10", "repeats = 0"),
        &["poses.repeats = 0: must be >= 1"],
    );
    error_of(
        &with(&format!("[poses]\nsource = \"random\"\ncases = [{CASE}]")),
        &["poses.cases = [1 case]", "source = \"cases\""],
    );
    error_of(
        &cases_file(CASE, "").replace("repeats = 10", "repeats = 10\nmax_draws = 5"),
        &["poses.max_draws = 5", "source = \"random\""],
    );
}

#[test]
fn cases_trials_are_derived_and_must_agree() {
    let spec = ExperimentSpec::from_toml_str(
        &cases_file(&format!("{CASE}, {CASE}"), "trials = 20"),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(spec.trials(), 20);
    error_of(
        &cases_file(&format!("{CASE}, {CASE}"), "trials = 7"),
        &["trials = 7", "2 x 10 = 20"],
    );
}

#[test]
fn missing_name_and_syntax_errors() {
    error_of("seed = 3", &["name: required key is missing"]);
    let e = error_of("name = \"x\"\n[actuation\neta = 1", &["line 2"]);
    assert!(matches!(e, SpecError::Syntax { .. }), "{e:?}");
    let e = ExperimentSpec::from_file(Path::new("/nonexistent/x.toml")).unwrap_err();
    assert!(matches!(e, SpecError::Io { .. }));
    assert!(e.to_string().starts_with("/nonexistent/x.toml: "), "{e}");
}

#[test]
fn validate_rechecks_after_overrides() {
    let mut spec = ExperimentSpec::default_experiment();
    spec.trials = 0;
    let e = spec.validate().unwrap_err();
    assert_eq!(e.path(), Some("trials"));
    spec.trials = u64::MAX;
    assert!(spec.validate().is_err());
    spec.trials = 5;
    spec.seed = u64::MAX;
    let e = spec.validate_as("cli").unwrap_err().to_string();
    assert!(e.contains("cli: seed = 18446744073709551615"), "{e}");
    spec.seed = i64::MAX as u64;
    assert!(spec.validate().is_ok());

    let mut b1 = shipped("paper-b1.toml");
    b1.trials = 100;
    let e = b1.validate().unwrap_err().to_string();
    assert!(e.contains("trials = 100"), "{e}");
}

// ---- Sensor models, target patterns and the estimator method ----

#[test]
fn sensor_keys_are_left_out_at_their_defaults() {
    // Experiments without the sensor keys serialize (and hash) as before the keys existed.
    let spec = ExperimentSpec::default_experiment();
    let v = serde_json::to_value(&spec).unwrap();
    let sensing: Vec<&String> = v["sensing"].as_object().unwrap().keys().collect();
    assert_eq!(sensing, ["psd_half_size_mm", "targets_mm"]);
    let estimator: Vec<&String> = v["estimator"].as_object().unwrap().keys().collect();
    assert_eq!(estimator, ["agreement_tol_mm", "eq9", "exhaustive"]);
    assert_eq!(SensingSpec::default().noise(), SensorNoise::EXACT);
    assert_eq!(spec.localizer().estimator.noise_mm, 0.0);
    // Given at their defaults, they are the same experiment.
    let explicit = ExperimentSpec::from_toml_str(
        "name = \"default\"\n[sensing]\npsd_noise_um = 0\npsd_resolution_um = 0.0\n\
         pointing_noise_urad = 0\nreadings_per_ray = 1\n[estimator]\nmethod = \"paper\"",
        ORIGIN,
    )
    .unwrap();
    assert_eq!(explicit, spec);
}

#[test]
fn study_keys_are_left_out_at_their_defaults_and_read_back() {
    use crate::localization::{BoundMode, Study};
    let spec = ExperimentSpec::default_experiment();
    assert_eq!(spec.localizer().study, Study::default());
    let explicit = ExperimentSpec::from_toml_str(
        "name = \"default\"\n[sensing]\ncompare = []\nbound = \"desired\"",
        ORIGIN,
    )
    .unwrap();
    assert_eq!(explicit, spec);
    let study = ExperimentSpec::from_toml_str(
        &with("[sensing]\npsd_noise_um = 0.003\ncompare = [\"ml\", \"paper\"]\nbound = \"per-measurement\""),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(study.sensing.compare, [Method::Ml, Method::Paper]);
    let loc = study.localizer();
    assert_eq!(loc.study.compare, [true, false, true]);
    assert_eq!(loc.study.bound, BoundMode::PerMeasurement);
    assert_eq!(
        loc.study.methods().collect::<Vec<_>>(),
        [Method::Paper, Method::Ml]
    );
    // Serialized as written (names in files, the list's order) and read back.
    let v = serde_json::to_value(&study).unwrap();
    assert_eq!(v["sensing"]["compare"], serde_json::json!(["ml", "paper"]));
    assert_eq!(v["sensing"]["bound"], "per-measurement");
    let back: ExperimentSpec = serde_json::from_value(v).unwrap();
    assert_eq!(back, study);
    for b in BoundMode::ALL {
        let v = serde_json::to_value(SensingSpec {
            bound: b,
            ..SensingSpec::default()
        })
        .unwrap();
        let name = v.get("bound").and_then(|v| v.as_str());
        assert_eq!(name.unwrap_or("desired"), b.name());
    }
}

#[test]
fn bad_study_keys_name_the_key_and_the_value() {
    error_of(
        &with("[sensing]\ncompare = [\"paper\", \"mle\"]"),
        &["sensing.compare[1] = \"mle\"", "did you mean \"ml\"?"],
    );
    error_of(
        &with("[sensing]\ncompare = [\"ml\", \"paper-lsq\", \"ml\"]"),
        &["sensing.compare[2] = \"ml\"", "listed twice"],
    );
    error_of(
        &with("[sensing]\ncompare = \"ml\""),
        &["sensing.compare", "line 3"],
    );
    error_of(
        &with("[sensing]\nbound = \"per_measurement\""),
        &[
            "sensing.bound = \"per_measurement\"",
            "did you mean \"per-measurement\"?",
        ],
    );
}

fn noisy() -> ExperimentSpec {
    ExperimentSpec::from_toml_str(
        &with(
            "[sensing]\ntargets = \"ring:12:6\"\npsd_noise_um = 0.1\npsd_resolution_um = 0.5\n\
             pointing_noise_urad = 2\nreadings_per_ray = 4\n[estimator]\nmethod = \"ml\"",
        ),
        ORIGIN,
    )
    .unwrap()
}

#[test]
fn sensor_keys_map_to_the_localizer_in_mm_and_rad() {
    let spec = noisy();
    let loc = spec.localizer();
    assert_eq!(loc.method, Method::Ml);
    let n = loc.sensing.noise;
    assert_eq!(n.psd_sigma_mm, 0.1 / 1000.0);
    assert_eq!(n.resolution_mm, 0.5 / 1000.0);
    assert_eq!(n.pointing_sigma_rad, 2.0 / 1e6);
    assert_eq!(n.readings_per_ray, 4);
    assert_eq!(loc.sensing.targets, Targets::ring(12, 6.0).unwrap());
    // The estimator's thresholds allow for the reading noise: PSD, quantization and the
    // pointing error at the source's distance, averaged over the 4 readings.
    let per_reading = (1e-4f64.powi(2) + 5e-4f64.powi(2) / 12.0 + (2e-6 * 300.0f64).powi(2)) / 4.0;
    let want = per_reading.sqrt();
    assert!(
        (loc.estimator.noise_mm - want).abs() < 1e-15,
        "{} vs {want}",
        loc.estimator.noise_mm
    );
    for m in ["paper", "paper-lsq", "ml"] {
        let s =
            ExperimentSpec::from_toml_str(&with(&format!("[estimator]\nmethod = \"{m}\"")), ORIGIN)
                .unwrap();
        assert_eq!(s.localizer().method.name(), m);
    }
}

#[test]
fn method_names_in_files_are_the_librarys() {
    for m in Method::ALL {
        let mut spec = ExperimentSpec::default_experiment();
        spec.estimator.method = m;
        let v = serde_json::to_value(&spec).unwrap();
        let name = v["estimator"].get("method").and_then(|v| v.as_str());
        let want = (m != Method::Paper).then_some(m.name());
        assert_eq!(name, want, "{m:?}");
    }
}

#[test]
fn a_target_pattern_is_expanded_and_left_out() {
    let spec = noisy();
    assert_eq!(spec.sensing.targets_mm.len(), 12);
    assert_eq!(
        spec.sensing.targets_mm,
        Targets::ring(12, 6.0).unwrap().as_slice()
    );
    let v = serde_json::to_value(&spec).unwrap();
    assert!(v["sensing"].get("targets").is_none(), "{}", v["sensing"]);
    assert_eq!(v["sensing"]["targets_mm"].as_array().unwrap().len(), 12);
    assert_eq!(v["sensing"]["psd_noise_um"], 0.1);
    assert_eq!(v["sensing"]["readings_per_ray"], 4);
    assert_eq!(v["estimator"]["method"], "ml");
    // The resolved form reads back, through JSON and TOML.
    let json = serde_json::to_string_pretty(&spec).unwrap();
    let back: ExperimentSpec = serde_json::from_str(&json).unwrap();
    assert_eq!(back, spec);
    let toml_text = toml::to_string(&spec).unwrap();
    let back = ExperimentSpec::from_toml_str(&toml_text, "<serialized>").unwrap();
    assert_eq!(back, spec, "{toml_text}");
    // Every pattern kind.
    let sq =
        ExperimentSpec::from_toml_str(&with("[sensing]\ntargets = \"square:8\""), ORIGIN).unwrap();
    assert_eq!(sq.sensing.targets_mm, Targets::square(8.0).as_slice());
    let list = ExperimentSpec::from_toml_str(
        &with("[sensing]\ntargets = \"list:-4,-4;4,-4;4,4;-4,4;0,5\""),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(list.sensing.targets_mm.len(), 5);
    assert_eq!(list.sensing.targets_mm[4], [0.0, 5.0]);
}

#[test]
fn targets_and_targets_mm_may_not_both_be_given() {
    error_of(
        &with(
            "[sensing]\ntargets = \"ring:12:6\"\n\
             targets_mm = [[-5, -5], [5, -5], [5, 5], [-5, 5]]",
        ),
        &[
            "sensing.targets = \"ring:12:6\"",
            "conflicts with sensing.targets_mm",
        ],
    );
    // targets_mm at its default (as default.toml spells it out) gives way to the pattern.
    let spec = ExperimentSpec::from_toml_str(
        &with(
            "[sensing]\ntargets = \"ring:12:6\"\n\
             targets_mm = [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]]",
        ),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(spec.sensing.targets_mm.len(), 12);
}

#[test]
fn bad_target_patterns_name_the_key_and_the_pattern() {
    error_of(
        &with("[sensing]\ntargets = \"ring:3:6\""),
        &[
            "sensing.targets = \"ring:3:6\"",
            "3 target points; need 4 to 64",
        ],
    );
    error_of(
        &with("[sensing]\ntargets = \"hexagon:6\""),
        &[
            "sensing.targets = \"hexagon:6\"",
            "unknown pattern 'hexagon'",
        ],
    );
    error_of(
        &with("[sensing]\ntargets = \"square:x\""),
        &[
            "sensing.targets = \"square:x\"",
            "'x' is not a finite number",
        ],
    );
    error_of(
        &with("[sensing]\ntargets = \"ring:65:6\""),
        &["sensing.targets = \"ring:65:6\"", "65 target points"],
    );
    // Points of a valid pattern that break the PSD's rules: the pattern is named, then the point.
    error_of(
        &with("[sensing]\ntargets = \"ring:12:12\""),
        &[
            "sensing.targets = \"ring:12:12\"",
            "expands to sensing.targets_mm[1] = [",
            "off the PSD",
        ],
    );
    error_of(
        &with("[sensing]\ntargets = \"list:-4,-4;0,0;4,4;-4,4\""),
        &["sensing.targets = \"list:-4,-4;0,0;4,4;-4,4\"", "collinear"],
    );
    error_of(
        &with("[sensing]\ntargets = 8"),
        &["sensing.targets", "invalid type: integer `8`"],
    );
}

#[test]
fn targets_mm_takes_4_to_64_points() {
    let five = ExperimentSpec::from_toml_str(
        &with("[sensing]\ntargets_mm = [[-4, -4], [4, -4], [4, 4], [-4, 4], [0, 5]]"),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(five.localizer().sensing.targets.len(), 5);
    let ring64 = Targets::ring(64, 6.0).unwrap();
    let pts: Vec<String> = ring64
        .as_slice()
        .iter()
        .map(|p| format!("[{:?}, {:?}]", p[0], p[1]))
        .collect();
    let spec = ExperimentSpec::from_toml_str(
        &with(&format!("[sensing]\ntargets_mm = [{}]", pts.join(", "))),
        ORIGIN,
    )
    .unwrap();
    assert_eq!(spec.sensing.targets_mm.len(), 64);
    let mut too_many = pts.clone();
    too_many.push("[0, 1]".into());
    error_of(
        &with(&format!(
            "[sensing]\ntargets_mm = [{}]",
            too_many.join(", ")
        )),
        &["sensing.targets_mm = [65 points]", "need 4 to 64"],
    );
}

#[test]
fn sensor_rules_are_checked() {
    error_of(
        &with("[sensing]\npsd_noise_um = -0.1"),
        &["experiments/x.toml: sensing.psd_noise_um = -0.1: must be >= 0"],
    );
    error_of(
        &with("[sensing]\npsd_noise_um = nan"),
        &["sensing.psd_noise_um = nan: must be a finite number"],
    );
    error_of(
        &with("[sensing]\npsd_resolution_um = -1"),
        &["sensing.psd_resolution_um = -1: must be >= 0"],
    );
    error_of(
        &with("[sensing]\npsd_resolution_um = inf"),
        &["sensing.psd_resolution_um = inf: must be a finite number"],
    );
    error_of(
        &with("[sensing]\npointing_noise_urad = -3"),
        &["sensing.pointing_noise_urad = -3: must be >= 0"],
    );
    error_of(
        &with("[sensing]\nreadings_per_ray = 0"),
        &["sensing.readings_per_ray = 0: must be >= 1"],
    );
    error_of(
        &with("[sensing]\nreadings_per_ray = 1001"),
        &["sensing.readings_per_ray = 1001: must be <= 1000"],
    );
    error_of(
        &with("[sensing]\nreadings_per_ray = -2"),
        &["sensing.readings_per_ray", "-2"],
    );
    error_of(
        &with("[sensing]\nreadings_per_ray = 2.5"),
        &["sensing.readings_per_ray", "2.5"],
    );
    error_of(
        &with("[sensing]\npsd_noise = 0.1"),
        &[
            "unknown key 'sensing.psd_noise'",
            "did you mean 'psd_noise_um'?",
        ],
    );
    error_of(
        &with("[sensing]\ntarget = \"ring:12:6\""),
        &["unknown key 'sensing.target'", "did you mean 'targets'?"],
    );
}

#[test]
fn unknown_method_suggests_the_closest() {
    let e = error_of(
        &with("[estimator]\nmethod = \"mle\""),
        &[
            "estimator.method = \"mle\"",
            "\"paper\", \"paper-lsq\", \"ml\"",
            "did you mean \"ml\"?",
        ],
    );
    assert!(matches!(e, SpecError::UnknownVariant { .. }), "{e:?}");
    error_of(
        &with("[estimator]\nmethod = \"paper_lsq\""),
        &[
            "estimator.method = \"paper_lsq\"",
            "did you mean \"paper-lsq\"?",
        ],
    );
    error_of(
        &with("[estimator]\nmethod = 3"),
        &["estimator.method", "wanted string", "line 3"],
    );
}
