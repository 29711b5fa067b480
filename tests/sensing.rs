//! Realistic sensing: the estimators against the Cramér-Rao bound under reading noise.
//!
//! Each test draws noisy readings of a fixed pose from a seeded stream, runs the estimators on
//! them and compares the estimation errors with the bound of `losloc::fisher`.
#![allow(clippy::needless_range_loop)] // per-axis arithmetic reads best indexed

mod common;

use common::estimate_all;
use losloc::estimation::{ml, picks_mirror, EstimatorConfig, EstimatorWarm, Method};
use losloc::experiment::streams;
use losloc::fisher;
use losloc::pprs::Pprs;
use losloc::sensing::{Sensing, SensorNoise, Targets};
use losloc::Pose;
use rand::RngExt;

const TABLE1_DESIRED: Pose = Pose([9.0, 306.0, -10.0, -5.0, 7.0, -2.0]);

fn noise_um(sigma_um: f64) -> SensorNoise {
    SensorNoise {
        psd_sigma_mm: sigma_um * 1e-3,
        ..SensorNoise::EXACT
    }
}

/// Per method: squared errors per axis, mirror picks and failures over `draws` noisy readings of
/// `pose` (the rays aimed at `pose` itself).
struct Draws {
    sq: [[f64; 6]; 3],
    ok: [u64; 3],
    mirror: [u64; 3],
    draws: u64,
}

fn draw(pose: &Pose, sensing: &Sensing, draws: u64, seed: u64) -> Draws {
    let m = Pprs::paper();
    let psd = m.world_from_psd(&pose.to_isometry());
    let aim = sensing.aim(&psd);
    let cfg = EstimatorConfig {
        noise_mm: sensing.noise.psd_sigma_mm,
        ..EstimatorConfig::default()
    };
    let mut out = Draws {
        sq: [[0.0; 6]; 3],
        ok: [0; 3],
        mirror: [0; 3],
        draws,
    };
    let mut rng = streams::sensing_rng(seed, 0);
    let mut cache = EstimatorWarm::default();
    for _ in 0..draws {
        let r = sensing
            .read_noisy(&aim, &psd, &mut rng)
            .expect("on the PSD");
        let all = estimate_all(
            &aim,
            &r,
            &m.platform_from_psd,
            &cfg,
            &sensing.noise,
            &mut cache,
        );
        for (k, e) in all.iter().enumerate() {
            if let Ok(e) = e {
                out.ok[k] += 1;
                let err = e.pose.offset_from(pose);
                for a in 0..6 {
                    out.sq[k][a] += err[a] * err[a];
                }
                out.mirror[k] += u64::from(picks_mirror(&aim, &psd, &e.world_from_psd));
            }
        }
    }
    out
}

fn bound(pose: &Pose, sensing: &Sensing) -> [f64; 6] {
    let m = Pprs::paper();
    let psd = m.world_from_psd(&pose.to_isometry());
    let aim = sensing.aim(&psd);
    fisher::crlb(&aim, &sensing.noise, pose, &psd).unwrap().std
}

#[test]
fn exact_readings_every_estimator_is_exact() {
    let m = Pprs::paper();
    let desired = TABLE1_DESIRED;
    let actual = Pose::new(9.19, 306.12, -10.23, -5.12, 7.15, -2.05);
    for targets in [
        Targets::PAPER,
        Targets::square(8.0),
        Targets::ring(12, 6.0).unwrap(),
    ] {
        let s = Sensing::with_targets(targets);
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let r = s
            .read(&aim, &m.world_from_psd(&actual.to_isometry()))
            .unwrap();
        let all = estimate_all(
            &aim,
            &r,
            &m.platform_from_psd,
            &EstimatorConfig::default(),
            &SensorNoise::EXACT,
            &mut EstimatorWarm::default(),
        );
        for (k, e) in all.iter().enumerate() {
            let e = e
                .as_ref()
                .unwrap_or_else(|e| panic!("{:?}: {e:?}", Method::ALL[k]));
            for a in 0..6 {
                assert!(
                    (e.pose.0[a] - actual.0[a]).abs() < 1e-8,
                    "{:?} {} rays axis {a}: {:?}",
                    Method::ALL[k],
                    targets.len(),
                    e.pose
                );
            }
        }
    }
}

#[test]
fn ml_reaches_the_bound_and_the_paper_estimator_does_not() {
    let s = Sensing {
        noise: noise_um(0.1),
        ..Sensing::default()
    };
    let n = 2000;
    let d = draw(&TABLE1_DESIRED, &s, n, 20261214);
    let b = bound(&TABLE1_DESIRED, &s);
    let ml = Method::ALL.iter().position(|m| *m == Method::Ml).unwrap();
    assert_eq!(d.ok[ml], n, "every ml estimate succeeds at 0.1 um");
    let mut eff = [[0.0; 6]; 3];
    for k in 0..3 {
        for a in 0..6 {
            eff[k][a] = b[a] * b[a] / (d.sq[k][a] / d.ok[k] as f64);
        }
    }
    eprintln!("efficiency (paper, paper-lsq, ml) per axis: {eff:.3?}");
    for a in 0..6 {
        // Variance within 15% of the bound: the sample MSE of 2000 draws has a relative standard
        // error of about 3%.
        let ratio = (d.sq[ml][a] / n as f64) / (b[a] * b[a]);
        assert!(
            (0.85..1.15).contains(&ratio),
            "ml axis {a}: MSE / CRLB = {ratio}"
        );
    }
    let paper = 0;
    assert!(
        eff[paper][3] < 0.5,
        "paper gamma efficiency {}",
        eff[paper][3]
    );
}

/// A pose drawn from this file's box (+-15 mm about y = 300, +-10 deg), when admissible.
fn random_admissible_pose(m: &Pprs, rng: &mut impl RngExt) -> Option<Pose> {
    let p = Pose::new(
        rng.random_range(-15.0..15.0),
        300.0 + rng.random_range(-15.0..15.0),
        rng.random_range(-15.0..15.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(-10.0..10.0),
    );
    common::admissible(m, &p).then_some(p)
}

#[test]
fn ml_rarely_picks_the_mirror_over_random_cases() {
    let m = Pprs::paper();
    let mut rng = streams::pose_rng(7, 0);
    let s = Sensing {
        noise: noise_um(1.0),
        ..Sensing::default()
    };
    let (mut cases, mut picks, mut paper_picks, mut draws, mut ml_ok) = (0, 0, 0, 0, 0);
    while cases < 100 {
        let Some(p) = random_admissible_pose(&m, &mut rng) else {
            continue;
        };
        let d = draw(&p, &s, 100, 1000 + cases);
        picks += d.mirror[2];
        paper_picks += d.mirror[0];
        ml_ok += d.ok[2];
        draws += d.draws;
        cases += 1;
    }
    eprintln!(
        "mirror picks over {draws} draws: ml {picks} of {ml_ok} estimates, paper {paper_picks}"
    );
    // Picks count among successes: an `ml` that failed on the hard draws would pick nothing.
    assert_eq!(
        ml_ok,
        draws,
        "ml failed on {} of {draws} draws",
        draws - ml_ok
    );
    assert!(
        picks as f64 <= 0.001 * draws as f64,
        "ml picked the mirror in {picks} of {draws} draws"
    );
}

/// The `ml` fit runs the planar-hypothesis starts only when the fit from the paper's estimate
/// costs more than the chi-square gate: a paper's estimate in the mirror's basin (here the true
/// pose mirrored about the line of sight, on the mirror's side) must still end at the true pose.
#[test]
fn ml_leaves_the_mirror_basin_of_a_bad_start() {
    let m = Pprs::paper();
    let mut rng = streams::pose_rng(23, 0);
    let s = Sensing {
        noise: noise_um(1.0),
        ..Sensing::default()
    };
    let cfg = EstimatorConfig {
        noise_mm: s.noise.psd_sigma_mm,
        ..EstimatorConfig::default()
    };
    let (mut cases, mut draws) = (0, 0);
    while cases < 50 {
        let Some(p) = random_admissible_pose(&m, &mut rng) else {
            continue;
        };
        let psd = m.world_from_psd(&p.to_isometry());
        let aim = s.aim(&psd);
        let start = ml::mirror(&aim, &psd);
        assert!(
            picks_mirror(&aim, &psd, &start),
            "case {cases}: start not mirrored"
        );
        let mut noisy = streams::sensing_rng(23, cases);
        for _ in 0..20 {
            let r = s.read_noisy(&aim, &psd, &mut noisy).expect("on the PSD");
            let e = ml::estimate(&aim, &r, &m.platform_from_psd, &cfg, &s.noise, Some(&start))
                .unwrap_or_else(|e| panic!("case {cases}: {e:?}"));
            assert!(
                !picks_mirror(&aim, &psd, &e.world_from_psd),
                "case {cases}: ml stayed in the mirror's basin at {:?} (true {p:?})",
                e.pose
            );
            draws += 1;
        }
        cases += 1;
    }
    assert_eq!(draws, 1000);
}

/// A small noisy experiment through the command line, comparing every estimator with the bound
/// at every measurement: byte-identical at 1 and 2 threads and when split into shards and
/// merged, with the sensing block filled in for every estimator.
#[test]
fn a_noisy_experiment_is_deterministic_across_threads_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("noisy.toml");
    std::fs::write(
        &spec,
        "name = \"noisy\"\nseed = 5\ntrials = 1200\n\
         [sensing]\ntargets = \"ring:8:6\"\npsd_noise_um = 0.003\npointing_noise_urad = 0.002\nreadings_per_ray = 2\n\
         compare = [\"paper\", \"paper-lsq\", \"ml\"]\nbound = \"per-measurement\"\n\
         [estimator]\nmethod = \"ml\"\n",
    )
    .unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let spec_s = spec.to_str().unwrap();
    let det = |p: &str| {
        let text = std::fs::read_to_string(p).unwrap();
        let at = text.find("\n  \"timing\": ").expect("a timing key");
        text[..at].to_string()
    };
    for threads in ["1", "2"] {
        common::losloc_ok(&[
            "run",
            spec_s,
            "-q",
            "--threads",
            threads,
            "-o",
            &out(&format!("t{threads}.json")),
        ]);
    }
    assert_eq!(det(&out("t1.json")), det(&out("t2.json")));
    for k in ["0", "1", "2"] {
        common::losloc_ok(&[
            "run",
            spec_s,
            "-q",
            "--shard",
            &format!("{k}/3"),
            "-o",
            &out(&format!("s{k}.json")),
        ]);
    }
    common::losloc_ok(&[
        "merge",
        &out("s2.json"),
        &out("s0.json"),
        &out("s1.json"),
        "-o",
        &out("m.json"),
    ]);
    assert_eq!(det(&out("t1.json")), det(&out("m.json")));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out("t1.json")).unwrap()).unwrap();
    let s = &v["sensing"];
    assert!(s["measurements"].as_u64().unwrap() > 1200, "{s}");
    for m in ["paper", "paper-lsq", "ml"] {
        let e = &s["estimators"][m];
        assert!(e["evaluated"].as_u64().unwrap() >= s["measurements"].as_u64().unwrap());
        eprintln!("{m} efficiency: {}", e["efficiency"]);
        for axis in ["x_mm", "y_mm", "z_mm", "gamma_deg", "beta_deg", "alpha_deg"] {
            let eff = e["efficiency"][axis].as_f64().unwrap();
            // No estimator beats the bound (1.1: the sampling error of the MSE); the paper's
            // estimator is far from it.
            assert!(eff > 0.0 && eff <= 1.1, "{m} {axis}: {eff}");
            if m == "paper" {
                assert!(eff < 0.5, "paper {axis}: {eff}");
            }
        }
    }
    let ml = s["estimators"]["ml"]["efficiency"]["gamma_deg"]
        .as_f64()
        .unwrap();
    assert!(ml > 0.8, "ml gamma efficiency {ml}");
    // Identical-mode check against itself passes, and the sensing rows are part of it.
    let report = common::losloc_ok(&[
        "check",
        &out("m.json"),
        "--against",
        &out("t1.json"),
        "--all",
    ]);
    assert!(
        report.contains("sensing.estimators.ml.mirror_pick_rate"),
        "{report}"
    );
}

/// The model of an averaged reading's covariance (`fisher::reading_covariance`, used by the
/// bound, the `ml` weights and the gross-error checks) against the measured covariance of 20,000
/// `read_noisy` draws per set-up: a tilted PSD, PSD and pointing noise on, 3 and 10 readings per
/// ray, and a resolution from 0.1x to 10x the PSD noise. The model averages over where the true
/// hit lies within a quantization step, so each draw shifts the PSD within its own plane by a
/// uniform fraction of a step along each axis (the rays, the plane and the Gaussian errors are
/// unchanged; every hit moves by that fraction).
#[test]
fn averaged_quantized_readings_have_the_modelled_covariance() {
    let m = Pprs::paper();
    let psd = m.world_from_psd(&TABLE1_DESIRED.to_isometry());
    let n = 20_000;
    let sigma_mm = 1e-3;
    let mut worst = 0.0f64;
    for repeats in [3u32, 10] {
        for factor in [0.1, 0.3, 1.0, 3.0, 10.0] {
            let noise = SensorNoise {
                psd_sigma_mm: sigma_mm,
                resolution_mm: factor * sigma_mm,
                pointing_sigma_rad: 3e-6,
                readings_per_ray: repeats,
            };
            let s = Sensing {
                noise,
                ..Sensing::default()
            };
            let aim = s.aim(&psd);
            let mut rng = streams::sensing_rng(16, u64::from(repeats));
            let mut shift = streams::pose_rng(16, u64::from(repeats));
            let mut sum = [[0.0; 2]; 4];
            let mut sq = [[[0.0; 2]; 2]; 4];
            for _ in 0..n {
                let (a, b) = (
                    shift.random_range(0.0..noise.resolution_mm),
                    shift.random_range(0.0..noise.resolution_mm),
                );
                let mut at = psd;
                at.trans = psd.trans + psd.rot.column(0) * a + psd.rot.column(2) * b;
                let exact = s.read(&aim, &at).unwrap();
                let r = s.read_noisy(&aim, &at, &mut rng).unwrap();
                for ray in 0..4 {
                    let e = [r[ray][0] - exact[ray][0], r[ray][1] - exact[ray][1]];
                    for i in 0..2 {
                        sum[ray][i] += e[i];
                        for j in 0..2 {
                            sq[ray][i][j] += e[i] * e[j];
                        }
                    }
                }
            }
            for (ray, u) in aim.directions().iter().enumerate() {
                let model = fisher::reading_covariance(&noise, &psd, *u).unwrap();
                let mean = sum[ray].map(|v| v / n as f64);
                let cov: [[f64; 2]; 2] = std::array::from_fn(|i| {
                    std::array::from_fn(|j| sq[ray][i][j] / n as f64 - mean[i] * mean[j])
                });
                let scale = (model[0][0] * model[1][1]).sqrt();
                let what = format!(
                    "M = {repeats}, res = {factor} sigma, ray {ray}: measured {cov:?}, model {model:?}"
                );
                for i in 0..2 {
                    // The model's error is mean-zero: 5 standard errors.
                    assert!(
                        mean[i].abs() < 5.0 * (model[i][i] / n as f64).sqrt(),
                        "{what}: mean {mean:?}"
                    );
                    let rel = cov[i][i] / model[i][i] - 1.0;
                    worst = worst.max(rel.abs());
                    assert!(rel.abs() < 0.04, "{what}: variance off by {rel:+.4}");
                }
                // The tilt and the pointing noise correlate the coordinates.
                let off = (cov[0][1] - model[0][1]) / scale;
                worst = worst.max(off.abs());
                assert!(off.abs() < 0.03, "{what}: covariance off by {off:+.4}");
            }
        }
    }
    eprintln!("worst relative difference from the model: {worst:.4}");
}

/// The experiment: a PSD whose noise is 1% of its resolution, ten readings averaged per
/// ray. The readings round alike and averaging removes none of the rounding error; a bound that
/// divided it by ten made every efficiency about 0.1. With the averaged-rounding model `ml` meets
/// the bound on every axis and the paper's estimator stays below it.
#[test]
fn quantized_averaged_readings_ml_meets_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("q.toml");
    std::fs::write(
        &spec,
        "name = \"q\"\nseed = 2\ntrials = 2000\n\
         [sensing]\npsd_noise_um = 0.001\npsd_resolution_um = 0.1\nreadings_per_ray = 10\n\
         compare = [\"paper\", \"paper-lsq\", \"ml\"]\nbound = \"per-measurement\"\n\
         [estimator]\nmethod = \"ml\"\n",
    )
    .unwrap();
    let out = dir.path().join("q.json");
    common::losloc_ok(&[
        "run",
        spec.to_str().unwrap(),
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let est = &v["sensing"]["estimators"];
    for m in ["paper", "paper-lsq", "ml"] {
        let eff = &est[m]["efficiency"];
        eprintln!("{m} efficiency: {eff}");
        for axis in ["x_mm", "y_mm", "z_mm", "gamma_deg", "beta_deg", "alpha_deg"] {
            let e = eff[axis].as_f64().unwrap();
            if m == "ml" {
                assert!((0.85..=1.1).contains(&e), "ml {axis}: efficiency {e}");
            } else {
                assert!(e > 0.0 && e <= 1.1, "{m} {axis}: efficiency {e}");
            }
        }
    }
    assert_eq!(est["ml"]["failed"], 0, "{}", est["ml"]);
}

/// Runs a noisy `ml` experiment with `extra` `[sensing]` keys; its summary as JSON.
fn noisy_ml_run(dir: &std::path::Path, name: &str, extra: &str) -> serde_json::Value {
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(
        &spec,
        format!(
            "name = \"study\"\nseed = 9\ntrials = 300\n\
             [sensing]\npsd_noise_um = 0.003\n{extra}\n[estimator]\nmethod = \"ml\"\n"
        ),
    )
    .unwrap();
    let out = dir.join(format!("{name}.json"));
    common::losloc_ok(&[
        "run",
        spec.to_str().unwrap(),
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

/// The summary without the blocks a study may change: the sensing block (and its state), the
/// echoed experiment (its `[sensing]` keys differ), its hash and the timing.
fn loop_blocks(v: &serde_json::Value) -> serde_json::Value {
    let mut v = v.clone();
    let o = v.as_object_mut().unwrap();
    for key in ["sensing", "experiment", "timing", "experiment_hash"] {
        o.remove(key);
    }
    if let Some(state) = o.get_mut("state").and_then(|s| s.as_object_mut()) {
        state.remove("sensing");
    }
    v
}

/// The comparison and the bound per measurement are opt-in: without `compare` the sensing block
/// holds only what every trial computes (the bound at the desired pose against the tolerance),
/// with `compare = ["ml"]` exactly that estimator, with the bound at the desired pose unless asked
/// for per measurement. The loop's outcome is the same whatever the study.
#[test]
fn the_comparison_and_the_per_measurement_bound_are_opt_in() {
    let dir = tempfile::tempdir().unwrap();
    let none = noisy_ml_run(dir.path(), "none", "");
    let s = &none["sensing"];
    assert!(s["tolerance"]["trials"].as_u64().unwrap() > 0, "{s}");
    for absent in ["estimators", "crlb_std", "measurements", "efficiency_bound"] {
        assert!(s.get(absent).is_none(), "{absent} in {s}");
    }

    let ml = noisy_ml_run(dir.path(), "ml", "compare = [\"ml\"]");
    let s = &ml["sensing"];
    let names: Vec<&String> = s["estimators"].as_object().unwrap().keys().collect();
    assert_eq!(names, ["ml"], "{s}");
    assert_eq!(s["efficiency_bound"], "desired", "{s}");
    assert!(
        s.get("crlb_std").is_none() && s.get("measurements").is_none(),
        "{s}"
    );
    let e = &s["estimators"]["ml"];
    assert!(e["evaluated"].as_u64().unwrap() >= 300, "{e}");
    assert_eq!(ml["experiment"]["sensing"]["compare"][0], "ml");

    let full = noisy_ml_run(
        dir.path(),
        "full",
        "compare = [\"ml\", \"paper\", \"paper-lsq\"]\nbound = \"per-measurement\"",
    );
    let s = &full["sensing"];
    assert_eq!(s["estimators"].as_object().unwrap().len(), 3, "{s}");
    assert_eq!(s["efficiency_bound"], "per-measurement", "{s}");
    let measured = s["measurements"].as_u64().unwrap();
    assert_eq!(
        s["estimators"]["ml"]["evaluated"].as_u64().unwrap(),
        measured
    );
    // The study's tolerance block (the bound at the desired pose) is every run's.
    assert_eq!(s["tolerance"], none["sensing"]["tolerance"]);

    let bound_only = noisy_ml_run(dir.path(), "bound", "bound = \"per-measurement\"");
    let s = &bound_only["sensing"];
    assert_eq!(s["measurements"].as_u64().unwrap(), measured, "{s}");
    assert_eq!(s["crlb_std"], full["sensing"]["crlb_std"]);
    assert!(s.get("estimators").is_none(), "{s}");

    for other in [&ml, &full, &bound_only] {
        assert_eq!(loop_blocks(other), loop_blocks(&none));
    }
}

/// An unknown or repeated estimator in `compare`, or an unknown `bound`: a usage error naming the
/// key and the value, and no output.
#[test]
fn a_bad_study_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    for (keys, wanted) in [
        (
            "compare = [\"ml\", \"mle\"]",
            ["sensing.compare", "\"mle\""],
        ),
        (
            "compare = [\"ml\", \"paper\", \"ml\"]",
            ["sensing.compare[2]", "\"ml\""],
        ),
        ("bound = \"true-pose\"", ["sensing.bound", "\"true-pose\""]),
    ] {
        let spec = dir.path().join("bad.toml");
        std::fs::write(
            &spec,
            format!("name = \"bad\"\ntrials = 10\n[sensing]\npsd_noise_um = 0.003\n{keys}\n"),
        )
        .unwrap();
        let out = dir.path().join("bad.json");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_losloc"))
            .args([
                "run",
                spec.to_str().unwrap(),
                "-q",
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{keys}: {err}");
        for w in wanted {
            assert!(err.contains(w), "{keys}: {w} not in {err}");
        }
        assert!(!out.exists(), "{keys}: partial output");
    }
}
