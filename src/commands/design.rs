//! `losloc design`: the target layout that minimizes a criterion of the bound
//! ([`losloc::design`]), written as JSON, with an optional figure.

use std::path::Path;

use losloc::design::{self, DesignError, DesignSettings};

use super::output::{self, Dest};
use super::{load_spec, usage, Failure};
use crate::cli::DesignArgs;

/// A library error in the flags' words where it is about a flag.
fn failure(e: DesignError) -> Failure {
    match e {
        DesignError::Poses(m) => Failure::Usage(format!(
            "--poses {m}: need 1 to {} desired poses",
            design::MAX_POSES
        )),
        DesignError::Threads(why) => Failure::Runtime(format!("--threads: {why}")),
        DesignError::Search(why) => Failure::Runtime(format!("the search failed: {why}")),
        other => usage(other),
    }
}

/// A spec error's reason and value, without its origin (`<spec>`).
fn reason_of(e: &losloc::experiment::SpecError) -> String {
    let text = e.to_string();
    text.strip_prefix("<spec>: ").unwrap_or(&text).to_string()
}

pub fn design(args: DesignArgs) -> Result<u8, Failure> {
    let mut dests = vec![output::or_stdout("-o", args.output.as_deref())];
    dests.extend(args.plot.as_deref().map(|p| Dest::new("--plot", p)));
    let inputs: Vec<(&str, &Path)> = args
        .experiment
        .iter()
        .map(|p| ("the experiment", p.as_path()))
        .collect();
    let mut outs = output::prepare(&dests, &inputs)?.into_iter();
    let json_out = outs
        .next()
        .ok_or_else(|| Failure::Runtime("no output (a bug)".into()))?;
    let plot_out = outs.next();
    let mut spec = load_spec(args.experiment.as_deref())?;
    if let Some(t) = &args.targets {
        spec.sensing.targets_mm = t.targets.as_slice().to_vec();
        spec.validate()
            .map_err(|e| Failure::Usage(format!("--targets {}: {}", t.pattern, reason_of(&e))))?;
    }
    let mut settings = DesignSettings::for_spec(&spec);
    if let Some(n) = args.rays {
        settings.rays = n as usize;
    }
    settings.criterion = args.criterion.criterion();
    settings.poses = args.poses as usize;
    settings.seed = args.seed.unwrap_or(spec.seed);
    settings.starts = args.starts as usize;
    settings.max_iterations = args.max_iterations;
    let threads = args.threads.map_or(0, |t| t as usize);
    let d = design::design(&spec, &settings, threads).map_err(failure)?;
    let json = d.to_json(&spec);
    // Both drawn before either is written: a figure that fails leaves no design behind.
    let svg = match plot_out {
        Some(out) => Some((
            out,
            design::design_svg(&d, spec.sensing.psd_half_size_mm).map_err(usage)?,
        )),
        None => None,
    };
    if let Some((out, svg)) = svg {
        out.write_all(svg.as_bytes())?;
    }
    json_out.write_all(json.as_bytes())?;
    Ok(0)
}
