//! `losloc trial` as a user drives it: the Table 1 table and JSON, pose parsing (negative first
//! components), seeds, input errors (exit 2, flag and value named, no output file), start modes,
//! and replaying a trial of an experiment; a sweep summary read back by plot, merge and check; the
//! binary's layout (clap types in `cli.rs` only).

mod common;

use common::svg::{parse, Element};
use common::{dir_entries, losloc_ok, losloc_output, parse_json, repo_path, same_six, six_numbers};
use losloc::experiment::runner::TrialContext;
use losloc::experiment::ExperimentSpec;
use losloc::fisher;
use losloc::pprs::Pprs;
use losloc::report::plot::AXIS_COLORS;
use losloc::sensing::{Sensing, SensorNoise, Targets};
use losloc::Pose;
use serde_json::Value;

const HOME: &str = "0,300,0,0,0,0";
const TABLE1_DESIRED: &str = "9,306,-10,-5,7,-2";

/// Table 1, first row, as the paper prints it (x, y, z mm; gamma, beta, alpha deg).
const TABLE1_ROW1: [f64; 6] = [
    0.186786, 0.123310, -0.227655, -0.116450, 0.149631, -0.048170,
];

/// The Table 1 case without noise, five measurements, as JSON.
fn table1_json() -> Value {
    parse_json(&table1_trial(&["--json"]))
}

/// `losloc trial` of the Table 1 case without noise, five measurements, with `extra` flags.
fn table1_trial(extra: &[&str]) -> String {
    let mut args = vec![
        "trial",
        "--start",
        HOME,
        "--desired",
        TABLE1_DESIRED,
        "--sigma-um",
        "0",
        "--iterations",
        "5",
    ];
    args.extend_from_slice(extra);
    losloc_ok(&args)
}

/// The offsets of every iteration of a trial report.
fn offsets(report: &Value) -> Vec<[f64; 6]> {
    report["iterations"]
        .as_array()
        .expect("iterations is an array")
        .iter()
        .map(|it| six_numbers(&it["offset"], "offset"))
        .collect()
}

#[test]
fn table1_table_has_five_rows_and_converges_at_three() {
    let out = losloc_ok(&[
        "trial",
        "--start",
        HOME,
        "--desired",
        TABLE1_DESIRED,
        "--sigma-um",
        "0",
        "--iterations",
        "5",
    ]);
    // Iteration rows start with the iteration number (right-aligned), then six numbers.
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| {
            let mut f = l.split_whitespace();
            f.next().is_some_and(|n| n.parse::<u32>().is_ok())
                && f.take(6).filter(|v| v.parse::<f64>().is_ok()).count() == 6
        })
        .collect();
    assert_eq!(rows.len(), 5, "expected 5 iteration rows:\n{out}");
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(
            row.split_whitespace().next(),
            Some((k + 1).to_string().as_str()),
            "row {k} is not iteration {}:\n{out}",
            k + 1
        );
    }
    assert!(rows[0].contains("0.186786"), "row 1: {}", rows[0]);
    assert!(rows[0].contains("-0.227655"), "row 1: {}", rows[0]);
    // The converged marker sits on row 3 and only there.
    let marked: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.contains("converged"))
        .map(|(k, _)| k + 1)
        .collect();
    assert_eq!(marked, vec![3], "converged marker:\n{out}");
    assert!(
        out.contains("outcome: converged") && out.contains("iteration 3"),
        "outcome line:\n{out}"
    );
}

#[test]
fn table1_json_has_the_documented_shape_and_the_papers_first_row() {
    let v = table1_json();
    assert!(v["outcome"].is_string(), "outcome: {}", v["outcome"]);
    assert_eq!(v["outcome"], "converged");
    assert!(
        v["converged_at"].is_u64() || v["converged_at"].is_null(),
        "converged_at: {}",
        v["converged_at"]
    );
    assert_eq!(v["converged_at"].as_u64(), Some(3));
    six_numbers(&v["desired_joints_mm"], "desired_joints_mm");
    let desired = six_numbers(&v["desired_pose"], "desired_pose");
    assert_eq!(desired, [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]);

    let its = v["iterations"].as_array().expect("iterations is an array");
    assert_eq!(its.len(), 5);
    for (k, it) in its.iter().enumerate() {
        assert!(it.is_object(), "iteration {k}: {it}");
        assert_eq!(it["iteration"].as_u64(), Some(k as u64 + 1), "{it}");
        let off = six_numbers(&it["offset"], "offset");
        let est = six_numbers(&it["estimated_pose"], "estimated_pose");
        six_numbers(&it["true_pose"], "true_pose");
        // The offset is estimated minus desired (the sign Table 1 prints).
        for c in 0..6 {
            assert!(
                (est[c] - desired[c] - off[c]).abs() < 1e-9,
                "iteration {}: offset[{c}] {} != estimated - desired {}",
                k + 1,
                off[c],
                est[c] - desired[c]
            );
        }
    }
    let row1 = six_numbers(&its[0]["offset"], "offset");
    for c in 0..6 {
        assert!(
            (row1[c] - TABLE1_ROW1[c]).abs() < 1e-6,
            "iteration 1 column {c}: {} vs paper {}",
            row1[c],
            TABLE1_ROW1[c]
        );
    }
}

#[test]
fn negative_first_pose_component_parses_with_and_without_equals() {
    let start = "1,308,-5,10,-38,-24";
    let spaced = losloc_ok(&[
        "trial",
        "--start",
        start,
        "--desired",
        "-5,293,-8,6,-11,-5",
        "--json",
    ]);
    let joined = losloc_ok(&[
        "trial",
        &format!("--start={start}"),
        "--desired=-5,293,-8,6,-11,-5",
        "--json",
    ]);
    assert_eq!(spaced, joined);
    let v = parse_json(&spaced);
    assert_eq!(
        six_numbers(&v["desired_pose"], "desired_pose"),
        [-5.0, 293.0, -8.0, 6.0, -11.0, -5.0]
    );
    assert_eq!(
        six_numbers(&v["start_pose"], "start_pose"),
        [1.0, 308.0, -5.0, 10.0, -38.0, -24.0]
    );
    // A negative first start component too.
    let v = parse_json(&losloc_ok(&[
        "trial",
        "--start",
        "-1,300,0,0,0,0",
        "--desired",
        TABLE1_DESIRED,
        "--json",
    ]));
    assert_eq!(v["start_pose"][0].as_f64(), Some(-1.0));
}

#[test]
fn same_seed_reproduces_and_different_seeds_differ() {
    let args = |seed: &'static str| {
        [
            "trial",
            "--start",
            HOME,
            "--desired",
            TABLE1_DESIRED,
            "--seed",
            seed,
            "--iterations",
            "3",
            "--json",
        ]
    };
    let a = losloc_ok(&args("7"));
    let b = losloc_ok(&args("7"));
    assert_eq!(a, b, "same seed, different output");
    let c = losloc_ok(&args("8"));
    let (oa, oc) = (offsets(&parse_json(&a)), offsets(&parse_json(&c)));
    assert_eq!(oa.len(), 3);
    assert_eq!(oc.len(), 3);
    for k in 0..3 {
        assert_ne!(oa[k], oc[k], "iteration {}: seeds 7 and 8 agree", k + 1);
    }
    // Without noise the seed does not matter.
    let quiet = |seed: &str| {
        losloc_ok(&[
            "trial",
            "--desired",
            TABLE1_DESIRED,
            "--sigma-um",
            "0",
            "--seed",
            seed,
            "--json",
        ])
    };
    assert_eq!(quiet("7"), quiet("8"));
}

#[test]
fn bad_input_exits_2_names_flag_and_value_and_writes_nothing() {
    let good = ["--desired", TABLE1_DESIRED];
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (vec!["--desired", "1,2,3,4,5"], "--desired", "1,2,3,4,5"),
        (
            vec!["--desired", "1,2,3,4,5,6,7"],
            "--desired",
            "1,2,3,4,5,6,7",
        ),
        (vec!["--desired", "9,306,NaN,-5,7,-2"], "--desired", "NaN"),
        (vec!["--desired", "9,306,inf,-5,7,-2"], "--desired", "inf"),
        (vec!["--desired", "9,306,abc,-5,7,-2"], "--desired", "abc"),
        (
            vec!["--desired", "9,306,,-5,7,-2"],
            "--desired",
            "9,306,,-5,7,-2",
        ),
        (
            vec!["--desired", "50,300,0,0,0,0"],
            "--desired",
            "50,300,0,0,0,0",
        ),
        (
            [&good[..], &["--start", "0,300,x,0,0,0"]].concat(),
            "--start",
            "0,300,x,0,0,0",
        ),
        (
            [&good[..], &["--sigma-um", "-1"]].concat(),
            "--sigma-um",
            "-1",
        ),
        ([&good[..], &["--eta", "-1"]].concat(), "--eta", "-1"),
        ([&good[..], &["--eta", "-2.5"]].concat(), "--eta", "-2.5"),
        (
            [&good[..], &["--tolerance-mm", "0"]].concat(),
            "--tolerance-mm",
            "0",
        ),
        (
            [&good[..], &["--tolerance-deg", "-0.1"]].concat(),
            "--tolerance-deg",
            "-0.1",
        ),
        (
            [&good[..], &["--max-iterations", "0"]].concat(),
            "--max-iterations",
            "0",
        ),
        (
            [&good[..], &["--iterations", "0"]].concat(),
            "--iterations",
            "0",
        ),
        (
            [&good[..], &["--estimator", "mle"]].concat(),
            "--estimator",
            "mle",
        ),
        (
            [&good[..], &["--psd-noise-um", "-0.1"]].concat(),
            "--psd-noise-um",
            "-0.1",
        ),
        (
            [&good[..], &["--psd-resolution-um", "nan"]].concat(),
            "--psd-resolution-um",
            "nan",
        ),
        (
            [&good[..], &["--pointing-noise-urad", "-2"]].concat(),
            "--pointing-noise-urad",
            "-2",
        ),
        (
            [&good[..], &["--readings-per-ray", "0"]].concat(),
            "--readings-per-ray",
            "0",
        ),
        (
            [&good[..], &["--readings-per-ray", "1001"]].concat(),
            "--readings-per-ray",
            "1001",
        ),
        (
            [&good[..], &["--targets", "ring:3:6"]].concat(),
            "--targets",
            "ring:3:6",
        ),
        (
            [&good[..], &["--targets", "ring:12:12"]].concat(),
            "--targets",
            "ring:12:12",
        ),
    ];
    for (args, flag, value) in cases {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("out.txt");
        let file_s = file.to_str().unwrap();
        let mut all = vec!["trial"];
        all.extend(&args);
        all.extend(["-o", file_s]);
        let out = losloc_output(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{all:?}: exit {:?}, stderr:\n{stderr}",
            out.status.code()
        );
        assert!(
            stderr.contains(flag) && stderr.contains(value),
            "{all:?}: stderr does not name {flag} and {value}:\n{stderr}"
        );
        assert!(out.stdout.is_empty(), "{all:?}: printed to stdout");
        assert!(!file.exists(), "{all:?}: created {}", file.display());
        assert!(
            dir_entries(dir.path()).is_empty(),
            "{all:?}: left {:?}",
            dir_entries(dir.path())
        );
    }
}

#[test]
fn output_file_holds_what_is_printed() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("t1.json");
    let printed = losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--sigma-um",
        "0",
        "--json",
        "-o",
        file.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), printed);
    assert_eq!(dir_entries(dir.path()), vec!["t1.json".to_string()]);
    // The default start is home: the same as the explicit Table 1 run (minus its 5-run flag).
    assert_eq!(parse_json(&printed)["converged_at"].as_u64(), Some(3));
}

#[test]
fn from_home_start_mode_equals_exact_when_starting_at_home() {
    let run = |mode: &str, start: &str| {
        parse_json(&losloc_ok(&[
            "trial",
            "--start",
            start,
            "--desired",
            TABLE1_DESIRED,
            "--start-mode",
            mode,
            "--iterations",
            "4",
            "--json",
        ]))
    };
    let (exact, home) = (run("exact", HOME), run("from-home", HOME));
    let (oe, oh) = (offsets(&exact), offsets(&home));
    assert_eq!(oe.len(), 4);
    assert_eq!(oh.len(), 4);
    for k in 0..4 {
        for c in 0..6 {
            assert!(
                (oe[k][c] - oh[k][c]).abs() < 1e-9,
                "iteration {} column {c}: exact {} from-home {}",
                k + 1,
                oe[k][c],
                oh[k][c]
            );
        }
    }
    assert_eq!(exact["converged_at"], home["converged_at"]);
    // Away from home the two modes differ (the flag is honoured).
    let start = "1,308,-5,10,-38,-24";
    let (a, b) = (
        offsets(&run("exact", start))[0],
        offsets(&run("from-home", start))[0],
    );
    assert!(
        a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-3),
        "exact {a:?} and from-home {b:?} agree away from home"
    );
}

#[test]
fn from_experiment_replays_a_trial_reproducibly() {
    let exp = repo_path("experiments/default.toml");
    let exp_s = exp.to_str().unwrap();
    let args = [
        "trial",
        "--from-experiment",
        exp_s,
        "--index",
        "3",
        "--json",
    ];
    let a = losloc_ok(&args);
    assert_eq!(a, losloc_ok(&args), "replay is not reproducible");
    let v = parse_json(&a);
    // Its poses are trial 3's (not trial 4's, not the defaults).
    let spec = ExperimentSpec::from_file(&exp).unwrap();
    let ctx = TrialContext::new(&spec);
    let p3 = ctx.poses(3).unwrap();
    // See same_f64 for why numbers read back from JSON may be 1 ulp off.
    let (js, jd) = (
        six_numbers(&v["start_pose"], "start_pose"),
        six_numbers(&v["desired_pose"], "desired_pose"),
    );
    assert!(
        same_six(&js, &p3.input.start.0),
        "{js:?} vs {:?}",
        p3.input.start.0
    );
    assert!(
        same_six(&jd, &p3.input.desired.0),
        "{jd:?} vs {:?}",
        p3.input.desired.0
    );
    assert_ne!(ctx.poses(4).unwrap().input.start.0, p3.input.start.0);
    assert!(!offsets(&v).is_empty());
    // A relative path from the crate root works too.
    let rel = losloc_ok(&[
        "trial",
        "--from-experiment",
        "experiments/default.toml",
        "--index",
        "3",
        "--json",
    ]);
    assert_eq!(rel, a);
}

/// `losloc trial --mechanism KIND` of the Table 1 motion without noise, five measurements, with
/// `extra` flags.
fn table1_on(kind: &str, extra: &[&str]) -> String {
    let mut args = vec!["--mechanism", kind];
    args.extend_from_slice(extra);
    table1_trial(&args)
}

#[test]
fn trial_on_either_mechanism_prints_the_table_and_json_as_before() {
    // --mechanism 3xPPRS is the default, byte for byte.
    let default = table1_trial;
    assert_eq!(table1_on("3xPPRS", &["--json"]), default(&["--json"]));
    assert_eq!(table1_on("3xPPRS", &[]), default(&[]));
    let pprs = table1_on("3xPPRS", &[]);
    let hex = table1_on("6-UPS", &[]);
    assert_ne!(hex, pprs, "--mechanism 6-UPS ran the 3xPPRS");
    // The same table: the same header line, five rows, converged at 3.
    let header = |t: &str| t.lines().next().unwrap_or_default().to_string();
    assert_eq!(header(&hex), header(&pprs));
    assert_eq!(hex.lines().count(), pprs.lines().count(), "{hex}\n{pprs}");
    assert!(hex.contains("<- converged"), "{hex}");
    // The same JSON keys.
    let (h, p) = (
        parse_json(&table1_on("6-UPS", &["--json"])),
        parse_json(&table1_on("3xPPRS", &["--json"])),
    );
    let keys = |v: &Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(&h), keys(&p));
    assert_eq!(offsets(&h).len(), 5);
    assert_ne!(offsets(&h)[0], offsets(&p)[0]);
}

#[test]
fn from_experiment_takes_the_experiments_mechanism() {
    // Trial 0 of the hexapod's Table 1 experiment is the flags' trial on the hexapod (seed 1,
    // index 0, the paper's noise), not the 3xPPRS's.
    let replay = losloc_ok(&[
        "trial",
        "--from-experiment",
        "experiments/hexapod-table1-noise.toml",
        "--index",
        "0",
        "--json",
    ]);
    let flags = |kind: &str| {
        losloc_ok(&[
            "trial",
            "--mechanism",
            kind,
            "--desired",
            TABLE1_DESIRED,
            "--json",
        ])
    };
    assert_eq!(replay, flags("6-UPS"));
    assert_ne!(replay, flags("3xPPRS"));
}

#[test]
fn a_noisy_trial_reports_alike_from_an_experiment_and_from_flags() {
    // The Table 1 motion with PSD noise (1 um), named two ways: trial 0 of an experiment and the
    // flags of the same trial (seed 1, index 0). Both report the bound at every measurement.
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("noisy.toml");
    std::fs::write(
        &exp,
        format!(
            "name = \"noisy\"\nseed = 1\n[sensing]\npsd_noise_um = 1\n[poses]\nsource = \"cases\"\n\
             repeats = 1\ncases = [{{ start = [{HOME}], desired = [{TABLE1_DESIRED}] }}]\n"
        ),
    )
    .unwrap();
    let replay = losloc_ok(&[
        "trial",
        "--from-experiment",
        exp.to_str().unwrap(),
        "--index",
        "0",
        "--json",
    ]);
    let flags = losloc_ok(&[
        "trial",
        "--start",
        HOME,
        "--desired",
        TABLE1_DESIRED,
        "--psd-noise-um",
        "1",
        "--json",
    ]);
    assert_eq!(replay, flags, "the two ways report different trials");
    let v = parse_json(&replay);
    let its = v["iterations"].as_array().unwrap();
    assert!(!its.is_empty());
    for it in its {
        let bound = six_numbers(&it["crlb_std"], "crlb_std");
        assert!(bound.iter().all(|b| *b > 0.0), "{bound:?}");
    }
    assert_eq!(v["setup"]["sensing"]["psd_noise_um"], 1.0);
}

#[test]
fn from_experiment_index_beyond_the_trials_is_an_error() {
    for (file, index) in [
        ("experiments/default.toml", "99999999"),
        ("experiments/default.toml", "10000"),
        ("experiments/paper-table1.toml", "1"),
    ] {
        let out = losloc_output(&["trial", "--from-experiment", file, "--index", index]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file} {index}: {stderr}");
        assert!(
            stderr.contains("--index") && stderr.contains(index),
            "{file} {index}: {stderr}"
        );
        assert!(out.stdout.is_empty());
    }
    // The last trial exists.
    losloc_ok(&[
        "trial",
        "--from-experiment",
        "experiments/paper-table1.toml",
        "--index",
        "0",
    ]);
}

#[test]
fn iteration_limit_reports_null_converged_at() {
    let v = parse_json(&losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--max-iterations",
        "2",
        "--json",
    ]));
    assert_eq!(v["outcome"], "iteration_limit");
    assert!(v["converged_at"].is_null(), "{}", v["converged_at"]);
    let its = v["iterations"].as_array().unwrap();
    assert_eq!(its.len(), 2);
    assert!(its.iter().all(|it| it["within_tolerance"] == false));
    // The same run, stopping at convergence, converges at 3 (the limit above is what stopped it).
    let v = parse_json(&losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--max-iterations",
        "3",
        "--json",
    ]));
    assert_eq!(v["converged_at"].as_u64(), Some(3));
    assert_eq!(v["iterations"].as_array().unwrap().len(), 3);
    assert_eq!(v["iterations"][2]["within_tolerance"], true);
}

#[test]
fn plot_commands_write_svg_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    // One trial's offsets.
    losloc_ok(&[
        "trial",
        "--desired",
        "9,306,-10,-5,7,-2",
        "--plot",
        &d("trial.svg"),
    ]);
    // The same trial's report: one point per measurement in each axis's series.
    let v = parse_json(&losloc_ok(&[
        "trial",
        "--desired",
        "9,306,-10,-5,7,-2",
        "--json",
    ]));
    let measurements = v["iterations"].as_array().unwrap().len();
    assert!(measurements >= 2, "{v}");
    let trial = parse(&std::fs::read_to_string(d("trial.svg")).unwrap());
    assert_eq!(trial[0].name, "svg");
    for c in AXIS_COLORS {
        let lines = series_points(&trial, &c);
        assert_eq!(lines, [measurements], "series of colour {c:?}");
    }
    // A summary's panels: a median series per axis, and the labels.
    losloc_ok(&["run", "--trials", "300", "-q", "-o", &d("s.json")]);
    losloc_ok(&["plot", &d("s.json"), "-o", &d("s.svg")]);
    let svg = parse(&std::fs::read_to_string(d("s.svg")).unwrap());
    assert_eq!(svg[0].name, "svg");
    for c in AXIS_COLORS {
        let lines = series_points(&svg, &c);
        assert_eq!(
            lines.len(),
            1,
            "one median series of colour {c:?}: {lines:?}"
        );
        assert!(lines[0] > 2, "{lines:?}");
    }
    let texts: Vec<&str> = svg
        .iter()
        .filter(|e| e.name == "text")
        .map(|e| e.text.as_str())
        .collect();
    for label in ["x", "gamma", "|offset| [mm]", "measurement k"] {
        assert!(
            texts.contains(&label),
            "missing text {label:?} in {texts:?}"
        );
    }
    // Not a summary: exit 2, nothing written.
    std::fs::write(d("bad.json"), "{\"a\": 1}").unwrap();
    let out = losloc_output(&["plot", &d("bad.json"), "-o", &d("bad.svg")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.path().join("bad.svg").exists());
}

/// The point counts of the polylines of colour `c` with more than two points (legend swatches
/// and axes have two).
fn series_points(els: &[Element], c: &plotters::style::RGBColor) -> Vec<usize> {
    let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    els.iter()
        .filter(|e| e.name == "polyline" && e.attr("stroke") == hex)
        .map(|e| e.points().len())
        .filter(|n| *n > 2)
        .collect()
}

/// The bound each iteration of a noisy ring trial reports, against `fisher::crlb` at its true
/// pose (rays aimed at the desired pose, PSD noise 0.1 um), and its estimation error: not zero
/// (the noise reached the readings) and within 6 bound standard deviations on every axis.
fn check_bound_and_noise(v: &Value) {
    let m = Pprs::paper();
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let sensing = Sensing {
        noise: SensorNoise {
            psd_sigma_mm: 1e-4,
            ..SensorNoise::EXACT
        },
        ..Sensing::with_targets(Targets::parse("ring:12:6").unwrap())
    };
    let aim = sensing.aim(&m.world_from_psd(&desired.to_isometry()));
    let its = v["iterations"].as_array().expect("iterations");
    assert!(!its.is_empty(), "{v}");
    for it in its {
        let truth = Pose(six_numbers(&it["true_pose"], "true_pose"));
        let want = fisher::crlb(
            &aim,
            &sensing.noise,
            &truth,
            &m.world_from_psd(&truth.to_isometry()),
        )
        .unwrap()
        .std;
        let got = six_numbers(&it["crlb_std"], "crlb_std");
        let err = six_numbers(&it["estimation_error"], "estimation_error");
        let mut largest = 0.0f64;
        for k in 0..6 {
            assert!(
                (got[k] / want[k] - 1.0).abs() < 1e-9,
                "axis {k}: reported bound {} vs fisher::crlb {}",
                got[k],
                want[k]
            );
            let z = err[k] / want[k];
            assert!(z.abs() < 6.0, "axis {k}: error {} is {z:.1} bounds", err[k]);
            largest = largest.max(z.abs());
        }
        assert!(
            largest > 0.05,
            "estimation error {err:?} is far below the bound {want:?}: no noise applied?"
        );
    }
}

/// `losloc trial` with a sensor model, the ML estimator and twelve targets on a ring.
fn noisy_ring_trial() -> Value {
    parse_json(&losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--psd-noise-um",
        "0.1",
        "--estimator",
        "ml",
        "--targets",
        "ring:12:6",
        "--json",
    ]))
}

#[test]
fn sensor_flags_reach_the_trial_and_its_report() {
    let v = noisy_ring_trial();
    assert!(v["outcome"].is_string(), "{v}");
    // The report says what was run: the estimator and the sensing keys of an experiment.
    let setup = &v["setup"];
    assert_eq!(setup["method"], "ml", "{setup}");
    let targets = setup["sensing"]["targets_mm"]
        .as_array()
        .expect("targets_mm");
    assert_eq!(targets.len(), 12, "{setup}");
    let first: Vec<f64> = targets[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // ring:12:6 starts at 225 deg on a 6 mm circle.
    let c = 6.0 * std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (first[0] + c).abs() < 1e-12 && (first[1] + c).abs() < 1e-12,
        "{first:?}"
    );
    assert_eq!(setup["sensing"]["psd_noise_um"], 0.1);
    assert_eq!(setup["sensing"]["psd_half_size_mm"], 10.0);
    assert!(
        setup["sensing"].get("readings_per_ray").is_none(),
        "{setup}"
    );
    check_bound_and_noise(&v);
    // Every flag at its default: the paper's trial, reported exactly as before the flags.
    let plain = losloc_ok(&["trial", "--desired", TABLE1_DESIRED, "--json"]);
    let explicit = losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--json",
        "--estimator",
        "paper",
        "--psd-noise-um",
        "0",
        "--psd-resolution-um",
        "0",
        "--pointing-noise-urad",
        "0",
        "--readings-per-ray",
        "1",
        "--targets",
        "square:4",
    ]);
    assert_eq!(plain, explicit);
    assert!(
        !plain.contains("\"setup\"") && !plain.contains("crlb_std"),
        "{plain}"
    );
}

#[test]
fn noisy_trial_reports_the_cramer_rao_bound() {
    let v = noisy_ring_trial();
    check_bound_and_noise(&v);
    let table = losloc_ok(&[
        "trial",
        "--desired",
        TABLE1_DESIRED,
        "--psd-noise-um",
        "0.1",
        "--estimator",
        "ml",
        "--targets",
        "ring:12:6",
    ]);
    assert!(table.contains("Cramer-Rao bound"), "{table}");
}

#[test]
fn a_sweep_summary_plots_and_is_refused_where_one_experiments_summary_is_needed() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    std::fs::write(
        d("sweep.toml"),
        "name = \"s\"\ntrials = 20\n[sweep]\neta = [0.01, 0.02]\n",
    )
    .unwrap();
    losloc_ok(&["run", &d("sweep.toml"), "-q", "-o", &d("sweep.json")]);
    // Read back as a sweep (its `points`), drawn against its only numeric parameter.
    losloc_ok(&["plot", &d("sweep.json"), "-o", &d("sweep.svg")]);
    let svg = parse(&std::fs::read_to_string(d("sweep.svg")).unwrap());
    let title = svg
        .iter()
        .find(|e| e.name == "title")
        .map(|e| e.text.as_str());
    assert_eq!(title, Some("Sweep over eta (2 points)"));
    // merge and check take one experiment's summary: exit 2, the file named, nothing written.
    for args in [
        vec!["merge", &d("sweep.json"), "-o", &d("merged.json")],
        vec!["check", &d("sweep.json"), "--against", &d("sweep.json")],
        vec![
            "plot",
            &d("sweep.json"),
            &d("sweep.json"),
            "--sweep",
            "actuation.eta",
            "-o",
            &d("two.svg"),
        ],
    ] {
        let out = losloc_output(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(&d("sweep.json")) && stderr.contains("a sweep summary"),
            "{args:?}: {stderr}"
        );
    }
    assert!(!dir.path().join("merged.json").exists());
    assert!(!dir.path().join("two.svg").exists());
}

#[test]
fn every_clap_type_is_in_cli_rs_which_imports_no_command() {
    // The binary's layers: commands/ use cli.rs, never the other way round.
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let cli = std::fs::read_to_string(src.join("cli.rs")).unwrap();
    assert!(
        cli.contains("derive(Debug, Parser)"),
        "cli.rs holds the parser"
    );
    assert!(!cli.contains("crate::commands"), "cli.rs imports commands");
    // commands/ and its folders (commands/reproduce/).
    let mut files = Vec::new();
    let mut dirs = vec![src.join("commands")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else {
                files.push(path);
            }
        }
    }
    assert!(
        files
            .iter()
            .any(|p| p.ends_with("commands/reproduce/text.rs")),
        "{files:?}"
    );
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            !text.contains("clap::") && !text.contains("use clap"),
            "{}: clap types belong in cli.rs",
            path.display()
        );
    }
}
