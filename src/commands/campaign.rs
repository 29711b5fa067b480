//! `losloc campaign`: a simulated calibration campaign, written as a readings file and the drawn
//! values beside it (`docs/calibration.md`).

use std::path::{Path, PathBuf};

use losloc::calibration::campaign::{self, Design};
use losloc::calibration::{readings, sections};
use losloc::experiment::sampling::PoseBox;
use losloc::experiment::spec::PoseSource;
use losloc::experiment::ExperimentSpec;

use super::{load_one_spec, output, Failure};
use crate::cli::{CampaignArgs, PoseDesignArg};

/// `x.csv`'s truth file: `x.truth.json`.
pub fn truth_path(csv: &Path) -> PathBuf {
    csv.with_extension("truth.json")
}

fn design(spec: &ExperimentSpec, args: &CampaignArgs) -> Result<Design, Failure> {
    let PoseSource::Random(r) = &spec.poses else {
        return Err(Failure::Usage(format!(
            "{}: a campaign draws its poses in [poses]'s desired box, and this experiment lists \
             cases (source = \"cases\")",
            args.experiment.display()
        )));
    };
    if args.index >= spec.trials() {
        return Err(Failure::Usage(format!(
            "--index {}: the experiment has {} trials (0 to {})",
            args.index,
            spec.trials(),
            spec.trials() - 1
        )));
    }
    Ok(Design {
        home: spec.home_pose(),
        pose_box: PoseBox {
            half_width_mm: r.desired_half_width_mm,
            half_width_deg: r.desired_half_width_deg,
        },
        margin_mm: r.joint_margin_mm,
        max_draws: r.max_draws,
        seed: spec.seed,
        index: args.index,
        poses: args.poses as usize,
        d_optimal: args.design == PoseDesignArg::DOptimal,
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
    let comments = [
        format!("losloc {} campaign", env!("CARGO_PKG_VERSION")),
        format!(
            "experiment {} (seed {}), trial {}'s machine, {} poses in the desired box (design {}), \
             {} redrawn",
            spec.name,
            spec.seed,
            d.index,
            d.poses,
            if d.d_optimal { "d-optimal" } else { "random" },
            c.redrawn
        ),
        format!("the drawn as-built values: {}", truth.display()),
    ];
    let csv = readings::write(&c.rows, &comments);
    let mut values = sections::all(&c.truth);
    values["experiment"] = spec.name.clone().into();
    values["trial"] = d.index.into();
    let json = format!("{}\n", serde_json::to_string_pretty(&values)?);
    if let (Some(a), Some(b)) = (outs.next(), outs.next()) {
        a.write_all(csv.as_bytes())?;
        b.write_all(json.as_bytes())?;
    }
    Ok(0)
}
