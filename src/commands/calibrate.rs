//! `losloc calibrate`: the as-built values fitted to a readings file (`docs/calibration.md`).

use losloc::calibration::{self, readings, Calibration, CalibrationError};
use losloc::experiment::calibration as setup;
use losloc::experiment::ExperimentSpec;
use losloc::report::read::read_text;

use super::{load_one_spec, output, usage, Failure};
use crate::cli::CalibrateArgs;

fn fit(spec: &ExperimentSpec, args: &CalibrateArgs) -> Result<Calibration, Failure> {
    let name = args.readings.display().to_string();
    let text = read_text(&args.readings)?;
    let rows =
        readings::parse_with_lines(&text).map_err(|e| Failure::Usage(format!("{name}: {e}")))?;
    let loc = spec.localizer();
    let groups = setup::groups(args.fit.as_deref().map(|list| list.split(',')))
        .map_err(|e| Failure::Usage(format!("--fit: {e}")))?;
    let opts = setup::options(spec, &loc, groups, args.holdout);
    calibration::calibrate(&setup::start(&loc), &rows, &opts).map_err(|e| match e {
        CalibrationError::Prediction(_) | CalibrationError::Fit(_) => {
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
        let fragment = report.toml(&args.readings.display().to_string());
        t.write_all(fragment.as_bytes())?;
    }
    Ok(0)
}
