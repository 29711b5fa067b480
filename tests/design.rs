//! The layout designer (`losloc design`, `losloc::design`): at least as good as an exhaustive
//! search over a coarse lattice and never worse than the experiment's own layout; its reported
//! bounds are `fisher::crlb`'s; the 4-point optimum of a centred square workspace is symmetric;
//! the same at any thread count; bad input refused with exit 2 and nothing written.

use std::path::Path;

use assert_cmd::Command;
use losloc::design::{self, Criterion, Design, DesignSettings, Problem};
use losloc::experiment::ExperimentSpec;
use losloc::fisher;
use losloc::mechanism::Kinematics;
use losloc::sensing::{Sensing, Targets};

/// A small random workspace with PSD noise.
const SMALL: &str = r#"
name = "design-small"
seed = 5
[sensing]
psd_noise_um = 0.003
[poses]
source = "random"
start_half_width_mm = 4.0
start_half_width_deg = 3.0
desired_half_width_mm = 3.0
desired_half_width_deg = 2.0
"#;

/// A centred square workspace: home and the desired poses at +-4 mm in x and z (no rotation),
/// every trial starting at home.
const SQUARE: &str = r#"
name = "design-square"
[sensing]
psd_noise_um = 0.003
[poses]
source = "cases"
repeats = 1
cases = [
  { start = [0, 300, 0, 0, 0, 0], desired = [0, 300, 0, 0, 0, 0] },
  { start = [0, 300, 0, 0, 0, 0], desired = [4, 300, 4, 0, 0, 0] },
  { start = [0, 300, 0, 0, 0, 0], desired = [-4, 300, 4, 0, 0, 0] },
  { start = [0, 300, 0, 0, 0, 0], desired = [4, 300, -4, 0, 0, 0] },
  { start = [0, 300, 0, 0, 0, 0], desired = [-4, 300, -4, 0, 0, 0] },
]
"#;

fn spec(text: &str) -> ExperimentSpec {
    ExperimentSpec::from_toml_str(text, "test.toml").unwrap()
}

fn settings(spec: &ExperimentSpec, criterion: Criterion, poses: usize) -> DesignSettings {
    DesignSettings {
        criterion,
        poses,
        starts: 3,
        max_iterations: 2000,
        ..DesignSettings::for_spec(spec)
    }
}

fn targets(points: &[[f64; 2]]) -> Targets {
    Targets::new(points).unwrap()
}

/// The best cost over every set of 4 distinct points of a 5 x 5 lattice of the square `[-a, a]`.
fn lattice_best(problem: &Problem, a: f64) -> f64 {
    let steps = [-a, -a / 2.0, 0.0, a / 2.0, a];
    let nodes: Vec<[f64; 2]> = steps
        .iter()
        .flat_map(|x| steps.iter().map(move |z| [*x, *z]))
        .collect();
    let mut best = f64::INFINITY;
    let n = nodes.len();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                for l in k + 1..n {
                    let t = targets(&[nodes[i], nodes[j], nodes[k], nodes[l]]);
                    best = best.min(problem.evaluate(&t).cost);
                }
            }
        }
    }
    best
}

#[test]
fn the_design_beats_a_lattice_search_and_the_experiments_own_layout() {
    let spec = spec(SMALL);
    for criterion in [Criterion::A, Criterion::D] {
        let d = design::design(&spec, &settings(&spec, criterion, 6), 2).unwrap();
        let problem = Problem::new(&spec, d.poses.clone(), criterion);
        let got = problem.evaluate(&targets(&d.after.targets_mm)).cost;
        let lattice = lattice_best(&problem, d.margin.usable_half_size_mm);
        // The lattice holds the corners of the square; the design differs from a lattice layout
        // by the order of its points (summation order) and its 0.1 um rounding at most.
        assert!(
            got <= lattice + 1e-9 * lattice.abs(),
            "{criterion:?}: designed {got} vs lattice {lattice}"
        );
        let own = problem.evaluate(&Targets::PAPER).cost;
        assert!(got <= own, "{criterion:?}: designed {got} vs own {own}");
        assert_eq!(d.after.criterion, Some(got));
        assert_eq!(d.before.criterion, Some(own));
        assert!(
            got < own,
            "{criterion:?}: the paper's square is not the optimum here"
        );
    }
    let d = design::design(&spec, &settings(&spec, Criterion::Reach, 6), 2).unwrap();
    assert!(d.after.share_within_tolerance >= d.before.share_within_tolerance);
}

/// `crlb` of `points` at each of `d`'s poses, as the trial computes it.
fn crlb_std(spec: &ExperimentSpec, d: &Design, points: &[[f64; 2]]) -> Vec<[f64; 6]> {
    let m = spec.mechanism();
    let sensing = Sensing {
        targets: targets(points),
        ..spec.sensing.sensing()
    };
    d.poses
        .iter()
        .map(|p| {
            let psd = m.world_from_psd(&p.to_isometry());
            fisher::crlb(&sensing.aim(&psd), &sensing.noise, p, &psd)
                .unwrap()
                .std
        })
        .collect()
}

#[test]
fn the_reported_bounds_are_the_crlb_at_those_targets() {
    let spec = spec(SMALL);
    let d = design::design(&spec, &settings(&spec, Criterion::E, 8), 1).unwrap();
    for (report, per_pose) in [(&d.after, &d.bound_after), (&d.before, &d.bound_before)] {
        let want = crlb_std(&spec, &d, &report.targets_mm);
        assert_eq!(per_pose, &want);
        for k in 0..6 {
            let mean = want.iter().map(|s| s[k]).sum::<f64>() / want.len() as f64;
            let max = want.iter().map(|s| s[k]).fold(0.0f64, f64::max);
            assert!(
                (report.bound.mean[k] - mean).abs() <= 1e-15 * mean,
                "axis {k}"
            );
            assert_eq!(report.bound.max[k], max, "axis {k}");
        }
        let cfg = spec.localizer().config;
        let within = want
            .iter()
            .filter(|s| !cfg.above_tolerance(s).iter().any(|a| *a))
            .count();
        assert_eq!(
            report.share_within_tolerance,
            within as f64 / want.len() as f64
        );
    }
}

#[test]
fn the_four_point_optimum_of_a_centred_square_workspace_is_symmetric() {
    let spec = spec(SQUARE);
    for criterion in [Criterion::A, Criterion::E] {
        let d = design::design(&spec, &settings(&spec, criterion, 1), 2).unwrap();
        let pts = &d.after.targets_mm;
        assert_eq!(pts.len(), 4);
        let has = |q: [f64; 2]| {
            pts.iter()
                .any(|p| (p[0] - q[0]).abs() < 1e-3 && (p[1] - q[1]).abs() < 1e-3)
        };
        for p in pts {
            assert!(
                has([-p[0], p[1]]),
                "{criterion:?}: {pts:?} not symmetric in x"
            );
            assert!(
                has([p[0], -p[1]]),
                "{criterion:?}: {pts:?} not symmetric in z"
            );
        }
        // Not all on one point or one line: a layout, not a degenerate one.
        let spread = pts
            .iter()
            .map(|p| p[0].abs().min(p[1].abs()))
            .fold(0.0, f64::max);
        assert!(spread > 0.1, "{criterion:?}: {pts:?}");
    }
}

#[test]
fn a_design_is_the_same_at_one_and_two_threads() {
    let spec = spec(SMALL);
    let s = settings(&spec, Criterion::Reach, 12);
    let one = design::design(&spec, &s, 1).unwrap();
    let two = design::design(&spec, &s, 2).unwrap();
    assert_eq!(one.to_json(&spec), two.to_json(&spec));
    assert_eq!(one, two);
    let other = design::design(&spec, &DesignSettings { seed: 6, ..s }, 2).unwrap();
    assert_ne!(one.poses, other.poses, "the seed draws the poses");
}

// ---- the command ----

fn losloc() -> Command {
    Command::cargo_bin("losloc").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_command_writes_a_design_whose_targets_paste_into_an_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "small.toml", SMALL);
    let run = |threads: &str, out: &str| {
        losloc()
            .arg("design")
            .arg(&exp)
            .args(["--poses", "8", "--starts", "2", "--max-iterations", "800"])
            .args(["--criterion", "d", "--threads", threads, "-o"])
            .arg(dir.path().join(out))
            .arg("--plot")
            .arg(dir.path().join(format!("{out}.svg")))
            .assert()
            .success();
        std::fs::read_to_string(dir.path().join(out)).unwrap()
    };
    let one = run("1", "one.json");
    assert_eq!(one, run("2", "two.json"), "1 and 2 threads");
    let json: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert_eq!(json["seed"], 5);
    assert_eq!(json["criterion"], "d");
    let line = json["sensing_toml"].as_str().unwrap();
    let pasted = format!(
        "{}\n{line}\n",
        SMALL
            .replace("[poses]", "[poses_]")
            .split("[poses_]")
            .next()
            .unwrap()
    );
    let spec = ExperimentSpec::from_toml_str(&pasted, "pasted.toml").unwrap();
    let want: Vec<[f64; 2]> = serde_json::from_value(json["targets_mm"].clone()).unwrap();
    assert_eq!(spec.sensing.targets_mm, want);
    let svg = std::fs::read_to_string(dir.path().join("one.json.svg")).unwrap();
    assert!(svg.contains("<title>Layout design: 4 points, criterion d, 8 poses</title>"));
    assert!(svg.contains("x_L (mm)") && svg.contains("worst bound / tolerance"));
}

/// `losloc design ARGS -o OUT` fails with exit 2, naming `needle` on stderr, writing nothing.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let out = dir.join("never.json");
    let a = losloc()
        .arg("design")
        .args(args)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(!out.exists(), "{args:?}: wrote {}", out.display());
}

#[test]
fn bad_input_is_refused_with_exit_2_naming_the_flag_or_key() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "small.toml", SMALL);
    let e = exp.to_str().unwrap();
    refused(dir.path(), &[e, "--criterion", "f"], "'f' for '--criterion");
    refused(dir.path(), &[e, "--rays", "3"], "--rays");
    refused(dir.path(), &[e, "--rays", "65"], "65");
    refused(dir.path(), &[e, "--poses", "0"], "--poses");
    refused(dir.path(), &[e, "--poses", "100001"], "100001");
    refused(
        dir.path(),
        &[e, "--targets", "square:12"],
        "--targets square:12",
    );
    let exact = write(dir.path(), "exact.toml", "name = \"exact\"\n");
    refused(
        dir.path(),
        &[exact.to_str().unwrap()],
        "sensing.psd_noise_um = 0",
    );
    let tiny = SMALL.replace(
        "psd_noise_um = 0.003",
        "psd_noise_um = 0.003\npsd_half_size_mm = 0.1\ntargets = \"square:0.05\"",
    );
    let tiny = write(dir.path(), "tiny.toml", &tiny);
    refused(
        dir.path(),
        &[tiny.to_str().unwrap()],
        "sensing.psd_half_size_mm = 0.1: too small for any layout",
    );
}

// ---- the shipped pair: the designed 4-point layout against the paper's square ----

fn shipped(name: &str) -> ExperimentSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(name);
    ExperimentSpec::from_file(&path).unwrap()
}

#[test]
fn the_shipped_designed_layout_is_the_designers_and_converges_at_least_as_often() {
    let square = shipped("design-square4.toml");
    let designed = shipped("design-4.toml");
    // experiments/design-4.toml is `losloc design experiments/design-square4.toml --rays 4`.
    let d = design::design(&square, &DesignSettings::for_spec(&square), 2).unwrap();
    assert_eq!(designed.sensing.targets_mm, d.after.targets_mm);
    let mut same = designed.clone();
    same.sensing.targets_mm = square.sensing.targets_mm.clone();
    same.name = square.name.clone();
    assert_eq!(
        same, square,
        "the two experiments differ only in their targets"
    );
    let rate = |mut spec: ExperimentSpec| {
        spec.trials = 300;
        let request = losloc::experiment::app::Request {
            threads: 2,
            ..Default::default()
        };
        let s = losloc::experiment::app::run(spec, request).unwrap();
        assert_eq!(
            s.outcomes["psd_miss"], 0,
            "{}: a ray left the PSD",
            s.experiment.name
        );
        s.iterations.convergence_rate.unwrap()
    };
    let (r_square, r_designed) = (rate(square), rate(designed));
    assert!(
        r_designed >= r_square,
        "designed {r_designed} vs square:4 {r_square}"
    );
}
