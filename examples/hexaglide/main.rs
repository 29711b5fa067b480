//! A third mechanism, written outside the library against its public API only: a 6-PUS
//! hexaglide (`hexaglide.rs`), run as a seeded batch through the engine, its summary written as
//! JSON.
//!
//! Run: `cargo run --release --example hexaglide -- [--trials N] [--threads T] [--seed S]
//! [-o summary.json]`.

mod hexaglide;

use std::error::Error;
use std::io::Write;

use hexaglide::{Hexaglide, HexaglideParams};
use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::ExperimentSpec;
use losloc::mechanism::Kinematics;
use losloc::summary::{Summary, TrialRange};
use serde::Serialize;

/// What the summary echoes: the base experiment, with the mechanism it ran on.
#[derive(Serialize)]
struct Echo<'a> {
    mechanism: Mechanism,
    experiment: &'a ExperimentSpec,
}

#[derive(Serialize)]
struct Mechanism {
    kind: &'static str,
    #[serde(flatten)]
    params: HexaglideParams,
}

/// The base experiment: the default's sensing, estimator, actuation and loop, poses around the
/// hexaglide's home in a box it mostly reaches.
const EXPERIMENT: &str = r#"
name = "hexaglide"
seed = 7
trials = 2048
[poses]
start_half_width_mm = 5.0
start_half_width_deg = 3.0
desired_half_width_mm = 4.0
desired_half_width_deg = 2.0
"#;

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let (mut trials, mut threads, mut seed, mut out) = (None, 0usize, None, None);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--trials" => trials = Some(value()?.parse::<u64>()?),
            "--threads" => threads = value()?.parse()?,
            "--seed" => seed = Some(value()?.parse::<u64>()?),
            "-o" => out = Some(value()?),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let mut text = EXPERIMENT.to_string();
    if let Some(n) = trials {
        text = text.replace("trials = 2048", &format!("trials = {n}"));
    }
    if let Some(s) = seed {
        text = text.replace("seed = 7", &format!("seed = {s}"));
    }
    let spec = ExperimentSpec::from_toml_str(&text, "hexaglide")?;
    let params = HexaglideParams::default();
    let hexaglide = Hexaglide::new(params)?;
    let range = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    let opts = RunOptions {
        threads,
        progress: None,
        rows: None,
        cancel: None,
    };
    let acc = runner::run_with(&spec, hexaglide, range, opts)?;
    let echo = Echo {
        mechanism: Mechanism {
            kind: hexaglide.kind(),
            params,
        },
        experiment: &spec,
    };
    let summary = Summary::build(echo, range, acc, true)?;
    let json = summary.to_json()?;
    match out {
        Some(path) => {
            let dir = std::path::Path::new(&path)
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(std::path::Path::new("."));
            let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
            tmp.write_all(json.as_bytes())?;
            tmp.persist(&path)?;
        }
        None => std::io::stdout().write_all(json.as_bytes())?,
    }
    Ok(())
}
