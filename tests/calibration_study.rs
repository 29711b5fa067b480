//! The calibration study (`[calibration] poses = N`) and the believed machine (`[calibrated]`),
//! through the experiment file (`docs/calibration.md`): `poses = 0` is no study, byte for byte;
//! the study's state is the same at any thread count and merges exactly across trial ranges;
//! an experiment believing its own machine as built converges at the first measurement; a
//! calibration report is a `[calibrated] file`; bad sections name their key.

mod common;

use common::{losloc_ok, losloc_output, parse_json};
use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::ExperimentSpec;
use losloc::summary::{Summary, TrialRange};

/// A small 3xPPRS study: 8 machines as built, each calibrated from 12 poses.
const STUDY: &str = r#"
name = "study"
seed = 7
trials = 8

[machine]
geometry_sigma_um = 50.0
joint_offset_sigma_um = 100.0

[sensing]
psd_noise_um = 0.001
steering_gain_sigma = 1e-4
steering_offset_sigma_urad = 20.0
psd_scale_sigma = 1e-5

[calibration]
poses = 12
fit = ["joint-offsets", "geometry", "steering", "psd-scale", "psd-distortion"]
"#;

fn spec(text: &str) -> ExperimentSpec {
    ExperimentSpec::from_toml_str(text, "test.toml").unwrap()
}

fn run(spec: &ExperimentSpec, range: TrialRange, threads: usize) -> losloc::summary::Accumulator {
    let opts = RunOptions {
        threads,
        progress: None,
        rows: None,
        cancel: None,
    };
    runner::run(spec, range, opts).unwrap()
}

fn summary_json(spec: &ExperimentSpec, acc: losloc::summary::Accumulator) -> String {
    let range = TrialRange {
        start: 0,
        end: spec.trials,
    };
    Summary::build(spec.clone(), range, acc, true)
        .unwrap()
        .to_json()
        .unwrap()
}

#[test]
fn poses_zero_is_the_experiment_without_the_section() {
    let with = spec(&STUDY.replace("poses = 12", "poses = 0"));
    let cut = STUDY.find("[calibration]").unwrap();
    let without = spec(&STUDY[..cut]);
    assert_eq!(with, without);
    let all = TrialRange { start: 0, end: 8 };
    let a = summary_json(&with, run(&with, all, 1));
    let b = summary_json(&without, run(&without, all, 1));
    assert_eq!(a, b);
    assert!(!a.contains("\"calibration\""));
}

#[test]
fn the_study_is_the_same_at_any_thread_count_and_merges_exactly() {
    let s = spec(STUDY);
    let all = TrialRange { start: 0, end: 8 };
    let one = run(&s, all, 1);
    assert_eq!(run(&s, all, 2), one);
    let mut parts = run(&s, TrialRange { start: 5, end: 8 }, 1);
    parts.merge(&run(&s, TrialRange { start: 0, end: 5 }, 2));
    assert_eq!(parts, one);
    let json = parse_json(&summary_json(&s, one));
    let c = &json["calibration"];
    assert_eq!(c["calibrated"], 8, "{c}");
    // The LOS identifies the steering and the PSD's scale alone on every machine.
    for g in ["steering", "psd-scale"] {
        assert_eq!(c["groups"][g]["identified"], 8, "{g}: {c}");
    }
    // Believing each machine's calibration, the platform really ends far closer to where it is
    // sent than believing the model (the same machines, the same noise).
    let mean = |k: &str| {
        c[k]["true_offset"]["ended_with_estimate"]["translation_norm_mm"]["mean"]
            .as_f64()
            .unwrap()
    };
    assert!(
        mean("calibrated_loop") < 0.1 * mean("uncalibrated"),
        "{} vs {}",
        mean("calibrated_loop"),
        mean("uncalibrated")
    );
}

/// Explicit as-built values (no tolerance), the actuation exact, the readings exact.
const AS_BUILT: &str = r#"
name = "believed"
seed = 3
trials = 12

[actuation]
eta = 0.0
sigma_um = 0.0

[machine]
joint_offset_um = [11.0, -7.0, 4.0, -13.0, 9.0, 2.0]
link_mm = [164.01, 163.98, 164.02]
base_radius_mm = [150.02, 149.99, 150.01]
chain_angle_deg = [0.01, 120.0, 239.98]

[sensing]
steering_gain_error = [2e-4, -1.5e-4]
steering_offset_urad = [30.0, -20.0]
psd_scale_error = [1e-4, -2e-4]
source_offset_um = [12.0, -30.0, 7.0]
"#;

#[test]
fn believing_the_machine_as_built_converges_at_the_first_measurement() {
    let believed = format!(
        "{AS_BUILT}\n[calibrated]\njoint_offset_um = [11.0, -7.0, 4.0, -13.0, 9.0, 2.0]\n\
         link_mm = [164.01, 163.98, 164.02]\nbase_radius_mm = [150.02, 149.99, 150.01]\n\
         chain_angle_deg = [0.01, 120.0, 239.98]\nsteering_gain_error = [2e-4, -1.5e-4]\n\
         steering_offset_urad = [30.0, -20.0]\npsd_scale_error = [1e-4, -2e-4]\n\
         source_offset_um = [12.0, -30.0, 7.0]\n"
    );
    let all = TrialRange { start: 0, end: 12 };
    let b = spec(&believed);
    let json = parse_json(&summary_json(&b, run(&b, all, 1)));
    assert_eq!(
        json["iterations"]["histogram"]["1"], 12,
        "{}",
        json["iterations"]
    );
    assert_eq!(json["true_offset"]["within_tolerance"]["converged"], 12);
    let n = spec(AS_BUILT);
    let json = parse_json(&summary_json(&n, run(&n, all, 1)));
    assert_eq!(
        json["true_offset"]["within_tolerance"]["ended_with_estimate"],
        0
    );
}

#[test]
fn a_calibration_report_is_a_calibrated_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let base = STUDY.replace("trials = 8", "trials = 2");
    let cut = base.find("[calibration]").unwrap();
    std::fs::write(p("machine.toml"), &base[..cut]).unwrap();
    losloc_ok(&[
        "campaign",
        &p("machine.toml"),
        "--poses",
        "16",
        "-o",
        &p("c.csv"),
    ]);
    let fit = "joint-offsets,geometry,steering,psd-scale,psd-distortion";
    let args = ["calibrate", &p("machine.toml"), &p("c.csv"), "--fit", fit];
    losloc_ok(&[&args[..], &["-o", &p("cal.json")]].concat());
    let report = parse_json(&std::fs::read_to_string(p("cal.json")).unwrap());
    let believed = format!("{}\n[calibrated]\nfile = \"cal.json\"\n", &base[..cut]);
    std::fs::write(p("believed.toml"), believed).unwrap();
    let s = ExperimentSpec::from_file(std::path::Path::new(&p("believed.toml"))).unwrap();
    let echoed = serde_json::to_value(s.calibrated.as_ref().unwrap()).unwrap();
    assert_eq!(echoed, report["calibrated"]);
    assert!(
        report["calibrated"]["psd_scale_error"].is_array(),
        "{report}"
    );
}

#[test]
fn bad_sections_name_their_key() {
    let dir = tempfile::tempdir().unwrap();
    let cut = STUDY.find("[calibration]").unwrap();
    for (section, key) in [
        (
            "[calibrated]\njoint_offset_um = [1.0, 2.0]\n",
            "calibrated.joint_offset_um",
        ),
        (
            "[calibrated]\nsource_offset_um = [1e9, 0.0, 0.0]\n",
            "calibrated.source_offset_um[0]",
        ),
        ("[calibrated]\nnot_a_key = 1.0\n", "not_a_key"),
        (
            "[calibrated]\nbase_joints_mm = [[0.0, 0.0, 0.0]]\n",
            "calibrated",
        ),
        (
            "[calibrated]\nfile = \"x.json\"\nlink_mm = [1.0, 1.0, 1.0]\n",
            "calibrated.link_mm",
        ),
        ("[calibrated]\nfile = \"missing.json\"\n", "calibrated.file"),
        (
            "[calibration]\nposes = 4\nfit = [\"nope\"]\n",
            "calibration.fit[0]",
        ),
        (
            "[calibration]\nposes = 4\ndesign = \"best\"\n",
            "calibration.design",
        ),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, format!("{}{section}", &STUDY[..cut])).unwrap();
        let o = losloc_output(&["run", path.to_str().unwrap(), "--quiet", "-o", "/dev/null"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{section}: {err}");
        assert!(err.contains(key), "{section}: expected {key} in {err}");
    }
}
