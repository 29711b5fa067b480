//! `losloc campaign`: a simulated calibration campaign, written as a readings file and the drawn
//! values beside it (`docs/calibration.md`).

use losloc::calibration::campaign::{self, Design};
use losloc::calibration::files::truth_path;
use losloc::experiment::calibration::{self as setup, SetupError};
use losloc::experiment::ExperimentSpec;

use super::{load_one_spec, output, Failure};
use crate::cli::{CampaignArgs, PoseDesignArg};

fn design(spec: &ExperimentSpec, args: &CampaignArgs) -> Result<Design, Failure> {
    let d_optimal = args.design == PoseDesignArg::DOptimal;
    setup::design(spec, args.index, args.poses as usize, d_optimal).map_err(|e| match e {
        SetupError::Index { index, .. } => Failure::Usage(format!("--index {index}: {e}")),
        e => Failure::Usage(format!("{}: {e}", args.experiment.display())),
    })
}

pub fn campaign(args: CampaignArgs) -> Result<u8, Failure> {
    let spec = load_one_spec(&args.experiment, "a campaign")?;
    let d = design(&spec, &args)?;
    let truth = truth_path(&args.output);
    let mut outs = output::prepare(
        &[
            output::Dest::new("-o", &args.output),
            output::Dest::new("-o (its truth file)", &truth),
        ],
        &[("the experiment", args.experiment.as_path())],
    )?
    .into_iter();
    let c =
        campaign::campaign(&spec.localizer(), &d).map_err(|e| Failure::Runtime(e.to_string()))?;
    let csv = c.readings_file(&spec.name, &d, &truth.display().to_string());
    let json = c.truth_json(&spec.name, d.index)?;
    if let (Some(a), Some(b)) = (outs.next(), outs.next()) {
        a.write_all(csv.as_bytes())?;
        b.write_all(json.as_bytes())?;
    }
    Ok(0)
}
