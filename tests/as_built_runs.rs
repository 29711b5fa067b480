//! The as-built keys as a user meets them: bad values refused (exit 2, the key path and the value
//! named, nothing written), a tolerance study byte-identical at any thread count and across
//! shards, its trials replayed by `trial --from-experiment`, and the machine stream moving no
//! other stream's draw.

mod common;

use common::{losloc_output, parse_json};
use serde_json::Value;

/// A small tolerance study of the hexapod: every tolerance on, 2,100 trials (three chunks of the runner).
const TOLERANCES: &str = "name = \"tol\"\nseed = 7\ntrials = 2100\n\
[mechanism]\nkind = \"6-UPS\"\n\
[machine]\ngeometry_sigma_um = 100.0\njoint_offset_sigma_um = 50.0\n\
[actuation]\neta_sigma = 0.002\nbacklash_um = 0.2\n\
[sensing]\npsd_noise_um = 0.002\nsource_offset_sigma_um = 5.0\nsteering_gain_sigma = 1e-6\n\
steering_offset_sigma_urad = 1.0\npsd_offset_sigma_um = 5.0\npsd_rotation_sigma_urad = 5.0\n\
psd_scale_sigma = 1e-7\n";

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn ok(args: &[&str]) -> String {
    let out = losloc_output(args);
    assert!(
        out.status.success(),
        "losloc {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The summary without its timing.
fn deterministic(path: &str) -> Value {
    let mut v = parse_json(&std::fs::read_to_string(path).unwrap());
    v.as_object_mut().unwrap().remove("timing");
    v
}

#[test]
fn bad_as_built_values_are_refused_naming_the_key_and_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 7] = [
        (
            "[machine]\ngeometry_sigma_um = -1.0",
            &["machine.geometry_sigma_um", "-1"],
        ),
        (
            "[machine]\njoint_offset_um = [1.0, 2.0]",
            &["machine.joint_offset_um", "length 2"],
        ),
        (
            "[machine]\nlink_mm = [164.0, 164.0, nan]",
            &["machine.link_mm[2]", "nan"],
        ),
        (
            "[mechanism]\nkind = \"6-UPS\"\n[machine]\nlink_mm = [164.0, 164.0, 164.0]",
            &["machine.link_mm", "3xPPRS", "6-UPS"],
        ),
        (
            "[actuation]\neta = [0.02, 0.02, 0.02, 0.02, 0.02, -1.5]",
            &["actuation.eta[5]", "-1.5"],
        ),
        (
            "[actuation]\nbacklash_um = nan",
            &["actuation.backlash_um", "nan"],
        ),
        (
            "[sensing]\npsd_scale_error = [0.0, 0.9]",
            &["sensing.psd_scale_error[1]", "0.9"],
        ),
    ];
    for (i, (body, needles)) in cases.iter().enumerate() {
        let exp = write(
            dir.path(),
            &format!("bad{i}.toml"),
            &format!("name = \"bad\"\n{body}\n"),
        );
        let out_path = dir.path().join(format!("bad{i}.json"));
        let out = losloc_output(&["run", &exp, "-q", "-o", out_path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{body}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{body}: `{n}` not in {err}");
        }
        assert!(!out_path.exists(), "{body}: an output was written");
    }
}

#[test]
fn a_tolerance_study_is_the_same_at_any_thread_count_and_across_shards() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "tol.toml", TOLERANCES);
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    ok(&["run", &exp, "-q", "--threads", "1", "-o", &p("t1.json")]);
    ok(&["run", &exp, "-q", "--threads", "2", "-o", &p("t2.json")]);
    ok(&["run", &exp, "-q", "--shard", "0/2", "-o", &p("s1.json")]);
    ok(&["run", &exp, "-q", "--shard", "1/2", "-o", &p("s2.json")]);
    ok(&["merge", &p("s2.json"), &p("s1.json"), "-o", &p("m.json")]);
    let one = deterministic(&p("t1.json"));
    assert_eq!(one, deterministic(&p("t2.json")));
    assert_eq!(one, deterministic(&p("m.json")));
    // Not vacuous: the machines differ, so the truth is not the estimate.
    let t = &one["true_offset"]["ended_with_estimate"]["translation_norm_mm"]["mean"];
    let e = &one["final_offset"]["translation_norm_mm"]["mean"];
    assert_ne!(t, e);
    assert!(
        one["outcomes"]["converged"].as_u64().unwrap() > 300,
        "{}",
        one["outcomes"]
    );
}

#[test]
fn trial_from_experiment_replays_a_drawn_machine() {
    let dir = tempfile::tempdir().unwrap();
    let exp = write(dir.path(), "tol.toml", TOLERANCES);
    let rows = dir.path().join("rows.csv");
    let sum = dir.path().join("s.json");
    ok(&[
        "run",
        &exp,
        "-q",
        "--trials-out",
        rows.to_str().unwrap(),
        "-o",
        sum.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(&rows).unwrap();
    for index in [0usize, 17, 311] {
        let row: Vec<&str> = csv.lines().nth(index + 1).unwrap().split(',').collect();
        let i = index.to_string();
        let t = parse_json(&ok(&[
            "trial",
            "--from-experiment",
            &exp,
            "--index",
            &i,
            "--json",
        ]));
        assert_eq!(t["outcome"], row[13], "trial {index}");
        let last = t["iterations"].as_array().unwrap().last().unwrap();
        for k in 0..6 {
            let batch: f64 = row[16 + k].parse().unwrap();
            assert_eq!(
                last["offset"][k].as_f64().unwrap(),
                batch,
                "trial {index} axis {k}"
            );
        }
    }
}

#[test]
fn the_machine_stream_moves_no_other_draw() {
    // The same experiment with and without tolerances: the same pose pairs (the pose stream) and
    // the same sampler rejections; only the machine differs.
    let dir = tempfile::tempdir().unwrap();
    let with = write(dir.path(), "with.toml", TOLERANCES);
    let without: String = TOLERANCES
        .lines()
        .filter(|l| !l.contains("sigma") && !l.contains("backlash"))
        .map(|l| format!("{l}\n"))
        .collect();
    let without = write(dir.path(), "without.toml", &without);
    let rows = |exp: &str, name: &str| {
        let out = dir.path().join(name);
        let sum = dir.path().join(format!("{name}.json"));
        ok(&[
            "run",
            exp,
            "-q",
            "--trials-out",
            out.to_str().unwrap(),
            "-o",
            sum.to_str().unwrap(),
        ]);
        let v = deterministic(sum.to_str().unwrap());
        (std::fs::read_to_string(out).unwrap(), v)
    };
    let (a, sa) = rows(&with, "a.csv");
    let (b, sb) = rows(&without, "b.csv");
    let poses = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.split(',').take(13).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(poses(&a), poses(&b));
    assert_eq!(sa["sampler"], sb["sampler"]);
    assert_ne!(a, b, "the tolerances moved the trials");
}
