//! `losloc calibrate`: the as-built values fitted to a readings file (`docs/calibration.md`).

use losloc::calibration::{self, readings, sections, Calibration, Group, Options, Start};
use losloc::experiment::streams::TrialRng;
use losloc::experiment::ExperimentSpec;
use losloc::report::read::read_text;

use super::{load_one_spec, output, usage, Failure};
use crate::cli::CalibrateArgs;

/// The groups of `--fit` (every group without it).
fn groups(fit: Option<&str>) -> Result<Vec<Group>, Failure> {
    let Some(list) = fit else {
        return Ok(Group::ALL.to_vec());
    };
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let g = Group::parse(name).ok_or_else(|| {
            let known: Vec<&str> = Group::ALL.iter().map(|g| g.name()).collect();
            Failure::Usage(format!(
                "--fit: unknown group `{name}` (known: {})",
                known.join(", ")
            ))
        })?;
        if !out.contains(&g) {
            out.push(g);
        }
    }
    if out.is_empty() {
        return Err(Failure::Usage("--fit: no group named".into()));
    }
    out.sort();
    Ok(out)
}

fn fit(spec: &ExperimentSpec, args: &CalibrateArgs) -> Result<Calibration, Failure> {
    let name = args.readings.display().to_string();
    let text = read_text(&args.readings)?;
    let rows =
        readings::parse_with_lines(&text).map_err(|e| Failure::Usage(format!("{name}: {e}")))?;
    let loc = spec.localizer();
    let noise = loc.sensing.noise;
    let start = Start {
        model: &loc.mechanism,
        values: loc
            .as_built
            .values::<_, TrialRng>(&loc.mechanism, loc.actuation.eta, None),
        tolerances: loc.as_built.tolerances,
    };
    let opts = Options {
        groups: groups(args.fit.as_deref())?,
        holdout: args.holdout,
        sensor_sigma_mm: (!noise.is_exact())
            .then(|| noise.reading_sigma_mm(spec.mechanism.source_distance_mm())),
    };
    calibration::calibrate(&start, &rows, &opts).map_err(|e| match e {
        calibration::CalibrationError::Prediction(_) | calibration::CalibrationError::Fit(_) => {
            Failure::Runtime(format!("{name}: {e}"))
        }
        other => Failure::Usage(format!("{name}: {other}")),
    })
}

pub fn calibrate(args: CalibrateArgs) -> Result<u8, Failure> {
    let spec = load_one_spec(&args.experiment, "a calibration")?;
    if args.toml && args.output.is_none() {
        return Err(usage(
            "--toml prints the fragment on stdout: name the report's file with -o",
        ));
    }
    let inputs = [
        ("the experiment", args.experiment.as_path()),
        ("the readings", args.readings.as_path()),
    ];
    let out = output::prepare_one(output::or_stdout("-o", args.output.as_deref()), &inputs)?;
    let toml_out = args
        .toml
        .then(|| output::prepare_one(output::Dest::stdout(), &inputs))
        .transpose()?;
    let report = fit(&spec, &args)?;
    out.write_all(report.to_json()?.as_bytes())?;
    if let Some(t) = toml_out {
        let groups: Vec<Group> = report
            .groups
            .iter()
            .filter_map(|g| Group::parse(g))
            .collect();
        let comments = toml_comments(&report, &args);
        t.write_all(sections::toml_fragment(&report.values, &groups, &comments).as_bytes())?;
    }
    Ok(0)
}

fn toml_comments(report: &Calibration, args: &CalibrateArgs) -> Vec<String> {
    let mut c = vec![format!(
        "losloc {} calibrate {}: rank {} of {} parameters",
        env!("CARGO_PKG_VERSION"),
        args.readings.display(),
        report.rank,
        report.parameter_count
    )];
    let held: Vec<&str> = report
        .parameters
        .iter()
        .filter(|p| !p.identified)
        .map(|p| p.name.as_str())
        .collect();
    if !held.is_empty() {
        c.push(format!(
            "not identified alone (one representative of their unidentifiable directions, held at \
             the start values there; see the report): {}",
            held.join(", ")
        ));
    }
    c
}
