//! The reproduction report: `docs/REPRODUCTION.md` and `docs/figures/` are exactly what
//! `losloc reproduce` makes now (the library computes the numbers and figures, the binary writes
//! the prose), the report's runs are the batch runner's trials, and its verdicts follow from the
//! numbers.
//!
//! After a change of the numerics, regenerate the committed report with
//! `cargo run --release -- reproduce --out docs` (or `LOSLOC_BLESS=1 cargo test --release --test
//! reproduce`, which writes the report and then fails: blessing is not a check), review the diff,
//! and commit it, then run the test without `LOSLOC_BLESS`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::spec::MechanismSpec;
use losloc::experiment::{ExperimentSpec, PoseSource};
use losloc::hexapod::HexapodParams;
use losloc::localization::StartMode;
use losloc::report::reproduce::{paper, run_all, HEXAPOD_TABLE1_NOISE_TOML, HEXAPOD_TABLE1_TOML};
use losloc::summary::TrialRange;

/// File name of the report in its folder (`losloc reproduce --out DIR` writes DIR/REPORT_FILE).
const REPORT_FILE: &str = "REPRODUCTION.md";
/// Folder of the figures, beside the report.
const FIGURES_DIR: &str = "figures";

/// A report folder's files: the Markdown, and `(file name, SVG)` of each figure, by name.
#[derive(Debug, PartialEq)]
struct ReportFiles {
    markdown: String,
    figures: Vec<(String, String)>,
}

const REGENERATE: &str = "regenerate it: cargo run --release -- reproduce --out docs \
(or LOSLOC_BLESS=1 cargo test --release --test reproduce), review the diff and commit it";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `losloc reproduce --out DIR`, run as a user runs it.
fn write_report(dir: &Path) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_losloc"))
        .args(["reproduce", "--out"])
        .arg(dir)
        .output()
        .expect("losloc reproduce runs");
    assert!(
        out.status.success(),
        "losloc reproduce --out {}: {:?}\n{}",
        dir.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The report written to a temporary folder once per test binary: (folder, files).
fn fresh() -> &'static (tempfile::TempDir, ReportFiles) {
    static FRESH: OnceLock<(tempfile::TempDir, ReportFiles)> = OnceLock::new();
    FRESH.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        write_report(dir.path());
        let files = read_tree(dir.path());
        (dir, files)
    })
}

/// A report folder as written: the Markdown and every file under `figures/`, by name.
fn read_tree(dir: &Path) -> ReportFiles {
    let markdown = std::fs::read_to_string(dir.join(REPORT_FILE)).unwrap_or_default();
    let mut figures: Vec<(String, String)> = std::fs::read_dir(dir.join(FIGURES_DIR))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    (name, std::fs::read_to_string(e.path()).unwrap_or_default())
                })
                .collect()
        })
        .unwrap_or_default();
    figures.sort();
    ReportFiles { markdown, figures }
}

fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  committed: {x}\n  fresh:     {y}", i + 1);
        }
    }
    format!(
        "one is a prefix of the other ({} vs {} lines)",
        a.lines().count(),
        b.lines().count()
    )
}

#[test]
fn committed_report_is_up_to_date() {
    let docs = root().join("docs");
    if std::env::var_os("LOSLOC_BLESS").is_some() {
        // Blessing writes the report and fails, so that a run with LOSLOC_BLESS set never passes
        // as a check.
        write_report(&docs);
        panic!(
            "LOSLOC_BLESS is set: wrote docs/{REPORT_FILE} and docs/{FIGURES_DIR}/ without checking \
             them; review the diff, commit it, and rerun without LOSLOC_BLESS"
        );
    }
    let (_, fresh) = fresh();
    let committed = read_tree(&docs);
    assert!(
        committed.markdown == fresh.markdown,
        "docs/{REPORT_FILE} is out of date ({}); {REGENERATE}",
        first_difference(&committed.markdown, &fresh.markdown)
    );
    let names = |f: &ReportFiles| f.figures.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&committed),
        names(fresh),
        "docs/{FIGURES_DIR}/ holds other files than the report makes (delete the extra ones); {REGENERATE}"
    );
    for ((name, a), (_, b)) in committed.figures.iter().zip(&fresh.figures) {
        assert!(
            a == b,
            "docs/{FIGURES_DIR}/{name} is out of date ({}); {REGENERATE}",
            first_difference(a, b)
        );
    }
}

#[test]
fn report_links_every_figure_it_writes_and_only_those() {
    let (_, files) = fresh();
    let mut linked: Vec<String> = files
        .markdown
        .match_indices(&format!("]({FIGURES_DIR}/"))
        .map(|(i, m)| {
            let rest = &files.markdown[i + m.len()..];
            rest[..rest.find(')').expect("closing parenthesis")].to_string()
        })
        .collect();
    linked.sort();
    let written: Vec<String> = files.figures.iter().map(|(n, _)| n.clone()).collect();
    assert_eq!(linked, written);
    for (name, svg) in &files.figures {
        assert!(svg.starts_with("<svg") && svg.contains("<title>"), "{name}");
    }
}

#[test]
fn report_states_the_verdicts_the_numbers_give() {
    let md = &fresh().1.markdown;
    // Table 1 agrees (tests/table1.rs checks the numbers themselves) ...
    assert!(
        md.contains(
            "| Table 1, systematic error only | 5 rows of offsets | all 30 entries within "
        ) && md.contains(" of the printed values | agrees |"),
        "Table 1 verdict"
    );
    // ... Table B1 does not, in either start mode (docs/model.md), and the report says why.
    assert_eq!(md.matches("| does not reproduce as printed (").count(), 2);
    assert!(md.contains("### 3.3 Why the iteration counts disagree"));
    assert!(md.contains("no threshold on the noise-free residual sorts the cases"));
    // Start poses beyond the joint limits and beyond a singularity are marked (docs/model.md lists
    // them).
    assert!(md.contains(
        "**J** the start pose needs joints beyond +-30 mm (B1-2, B1-4, B1-6, B1-8, B1-13 and B1-20)"
    ));
    assert!(md.contains(
        "beyond a direct-kinematic singularity from home (B1-1, B1-3, B1-6, B1-9, B1-12, B1-15 and B1-16)"
    ));
    assert!(md.contains("| B1-6 | JS | 3 |"));
    // Every paper value of Table B1 appears, as printed.
    for c in &paper::TABLE_B1 {
        let printed = format!("{:.6}, {:.6}", c.max_offset_mm, c.max_offset_deg);
        assert!(md.contains(&printed), "{printed}");
    }
    // Nothing that changes from run to run.
    for word in [
        "wall_s",
        "trials_per_s",
        " s)",
        "seconds",
        "2024",
        "2025",
        "2026",
    ] {
        assert!(!md.contains(word), "{word:?} in the report");
    }
}

fn b1_spec(repeats: u64, mode: StartMode) -> ExperimentSpec {
    let mut s = ExperimentSpec::from_file(&root().join("experiments/paper-b1.toml")).unwrap();
    if let PoseSource::Cases(c) = &mut s.poses {
        c.repeats = repeats;
        s.trials = repeats * c.cases.len() as u64;
    }
    s.r#loop.start_mode = mode;
    s
}

#[test]
fn report_runs_are_the_batch_runners_trials_at_any_thread_count() {
    for mode in [StartMode::Exact, StartMode::FromHome] {
        let spec = b1_spec(8, mode);
        let range = TrialRange {
            start: 0,
            end: spec.trials(),
        };
        let opts = RunOptions {
            threads: 2,
            progress: None,
            rows: None,
            cancel: None,
        };
        let acc = runner::run(&spec, range, opts).unwrap();
        let one = run_all(&spec, 1).unwrap();
        let two = run_all(&spec, 2).unwrap();
        assert_eq!(
            serde_json::to_string(&one.summary.state).unwrap(),
            serde_json::to_string(&acc).unwrap(),
            "{mode:?}: the report's accumulator is the runner's"
        );
        assert_eq!(one.trials, two.trials);
        assert_eq!(one.trials.len() as u64, spec.trials());
        // Each trial's offsets are its measurements; the last is its final offset.
        for t in &one.trials {
            assert_eq!(t.offsets.len(), t.result.iterations);
            assert_eq!(t.offsets.last().copied(), t.result.final_offset);
        }
    }
}

#[test]
fn transcribed_tables_match_the_shipped_experiments() {
    let spec = b1_spec(1, StartMode::Exact);
    let PoseSource::Cases(c) = &spec.poses else {
        panic!("paper-b1 lists cases")
    };
    assert_eq!(c.cases.len(), paper::TABLE_B1.len());
    let mut counts = BTreeMap::new();
    for (i, (case, p)) in c.cases.iter().zip(&paper::TABLE_B1).enumerate() {
        assert_eq!(case.start, p.start, "B1-{} start", i + 1);
        assert_eq!(case.desired, p.desired, "B1-{} desired", i + 1);
        assert_eq!(
            case.label.as_deref(),
            Some(format!("B1-{}", i + 1).as_str())
        );
        *counts.entry(p.iterations).or_insert(0) += 1;
        assert!(p.max_offset_mm < 0.00012 && p.max_offset_deg < 0.00035);
    }
    // The paper prints 3 iterations for 19 cases and 4 for case 2.
    assert_eq!(counts, BTreeMap::from([(3, 19), (4, 1)]));
    assert_eq!(paper::TABLE_B1[1].iterations, 4);
    let t1 = ExperimentSpec::from_file(&root().join("experiments/paper-table1.toml")).unwrap();
    let PoseSource::Cases(c) = &t1.poses else {
        panic!("paper-table1 lists cases")
    };
    assert_eq!(c.cases[0].start, paper::TABLE1_START);
    assert_eq!(c.cases[0].desired, paper::TABLE1_DESIRED);
}

#[test]
fn hexapod_experiments_are_the_papers_on_the_default_hexapod() {
    for (embedded, file) in [
        (HEXAPOD_TABLE1_TOML, "paper-table1.toml"),
        (HEXAPOD_TABLE1_NOISE_TOML, "paper-table1-noise.toml"),
    ] {
        let paper = ExperimentSpec::from_file(&root().join("experiments").join(file)).unwrap();
        let mut hex = ExperimentSpec::from_toml_str(embedded, "embedded").unwrap();
        assert_eq!(
            hex.mechanism,
            MechanismSpec::Hexapod(HexapodParams::default()),
            "{file}: the default hexapod"
        );
        assert_eq!(
            hex.name,
            format!("hexapod-{}", paper.name.trim_start_matches("paper-"))
        );
        // Nothing but the mechanism and the name differs from the paper's experiment.
        hex.mechanism = paper.mechanism.clone();
        hex.name = paper.name.clone();
        assert_eq!(hex, paper, "{file}");
    }
}

#[test]
fn hexapod_section_is_added_last_and_states_what_the_numbers_give() {
    let md = &fresh().1.markdown;
    let method = md
        .find("\n## 4. How this report is made\n")
        .expect("section 4");
    let hex = md
        .find("\n## 5. The Table 1 motion on the 6-UPS hexapod (no paper numbers)\n")
        .expect("section 5");
    assert!(method < hex, "the hexapod section follows the others");
    let section = &md[hex..];
    assert!(!section[1..].contains("\n## "), "section 5 is the last");
    assert!(section.contains("has no numbers for any other mechanism"));
    assert!(section.contains("[mechanism] kind = \"6-UPS\""));
    // docs/mechanisms.md's facts, from the computed numbers: the offsets shrink by about -eta per
    // measurement on both mechanisms (the sentence's condition: every ratio of measurements 2-4
    // within 1%), and with noise most seeds converge at 3 and the rest at 4.
    assert!(
        section.contains("within 1% of -eta = -0.02 on both mechanisms."),
        "row ratios"
    );
    assert!(
        section.contains(
            "the same shape on both mechanisms (on the hexapod: most seeds at measurement 3, the rest at 4)"
        ),
        "convergence shape"
    );
    // Both mechanisms, row by row: 5 measurements, 4 ratios, and the statistics table's header.
    assert_eq!(section.matches("| 6-UPS |").count(), 5 + 4 + 1);
    assert_eq!(section.matches("| 3xPPRS |").count(), 5 + 4 + 1);
}
