//! Convergence profiles: a summary's per-iteration absolute offsets (median and 5-95% band per
//! axis, like the paper's Figure 5) and one trial's offsets, translation and rotation apart.

use super::panels::{Line, LogPanel};
use super::{drawing, render, Area, PlotError, AXIS_COLORS, AXIS_LABELS, PANEL_H, PANEL_W};
use crate::experiment::ExperimentSpec;
use crate::report::trial::TrialReport;
use crate::summary::{Summary, AXES};

/// Convergence tolerances, drawn as dashed lines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Translation tolerance (mm).
    pub mm: f64,
    /// Rotation tolerance (deg).
    pub deg: f64,
}

/// The two panels of a summary's convergence profile.
pub(crate) struct SummaryProfile {
    translation: LogPanel,
    rotation: LogPanel,
}

fn band_lines(summary: &Summary<ExperimentSpec>, axes: std::ops::Range<usize>) -> Vec<Line> {
    axes.map(|i| {
        let mut line = Line {
            label: AXIS_LABELS[i].to_string(),
            color: AXIS_COLORS[i],
            points: Vec::new(),
            band: Vec::new(),
            markers: Vec::new(),
        };
        for it in &summary.per_iteration {
            let Some(b) = it.abs_offset.get(AXES[i]) else {
                continue;
            };
            let k = it.iteration as f64;
            if let Some(m) = b.p50 {
                line.points.push((k, m));
            }
            if let (Some(lo), Some(hi)) = (b.p05, b.p95) {
                line.band.push((k, lo, hi));
            }
        }
        line
    })
    .collect()
}

impl SummaryProfile {
    pub(crate) fn new(summary: &Summary<ExperimentSpec>) -> Result<Self, PlotError> {
        if summary.per_iteration.is_empty() {
            return Err(PlotError::NoData {
                what: "per_iteration",
            });
        }
        let k_max = summary.per_iteration.len();
        let lp = &summary.experiment.r#loop;
        let band = Some("5-95% of trials".to_string());
        let counts: Vec<(f64, u64)> = summary
            .per_iteration
            .iter()
            .map(|it| (it.iteration as f64, it.count))
            .collect();
        Ok(SummaryProfile {
            translation: LogPanel {
                title: "Translation: median |offset| (n: trials measured)".into(),
                y_desc: "|offset| [mm]".into(),
                k_max,
                tolerance: Some((lp.tolerance_mm, format!("tolerance {} mm", lp.tolerance_mm))),
                lines: band_lines(summary, 0..3),
                band_label: band.clone(),
                counts: counts.clone(),
            },
            rotation: LogPanel {
                title: "Rotation: median |offset| (n: trials measured)".into(),
                y_desc: "|offset| [deg]".into(),
                k_max,
                tolerance: Some((
                    lp.tolerance_deg,
                    format!("tolerance {} deg", lp.tolerance_deg),
                )),
                lines: band_lines(summary, 3..6),
                band_label: band,
                counts,
            },
        })
    }

    pub(crate) fn draw_translation(&self, area: &Area<'_>) -> Result<(), PlotError> {
        self.translation.draw(area)
    }

    pub(crate) fn draw_rotation(&self, area: &Area<'_>) -> Result<(), PlotError> {
        self.rotation.draw(area)
    }
}

fn trial_lines(report: &TrialReport, axes: std::ops::Range<usize>) -> Vec<Line> {
    axes.map(|i| {
        let pts: Vec<(f64, f64, bool)> = report
            .iterations
            .iter()
            .map(|it| (it.iteration as f64, it.offset[i].abs(), it.within_tolerance))
            .collect();
        Line {
            label: AXIS_LABELS[i].to_string(),
            color: AXIS_COLORS[i],
            points: pts.iter().map(|p| (p.0, p.1)).collect(),
            band: Vec::new(),
            markers: pts,
        }
    })
    .collect()
}

/// One trial's absolute offsets per axis against the measurement index (log scale), translation
/// and rotation side by side; filled markers are measurements within tolerance. No tolerance lines
/// (a [`TrialReport`] does not carry the tolerance): see [`trial_svg_with_tolerance`].
pub fn trial_svg(report: &TrialReport) -> Result<String, PlotError> {
    trial_figure(report, None)
}

/// [`trial_svg`] with the tolerance lines.
pub fn trial_svg_with_tolerance(
    report: &TrialReport,
    tolerance: Tolerance,
) -> Result<String, PlotError> {
    trial_figure(report, Some(tolerance))
}

fn trial_title(report: &TrialReport) -> String {
    let fmt = |p: &[f64; 6]| {
        p.iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let outcome = match report.converged_at {
        Some(k) => format!("{}, within tolerance at measurement {k}", report.outcome),
        None => report.outcome.clone(),
    };
    format!(
        "Trial ({}) -> ({}): {outcome}",
        fmt(&report.start_pose),
        fmt(&report.desired_pose)
    )
}

fn trial_figure(report: &TrialReport, tol: Option<Tolerance>) -> Result<String, PlotError> {
    if report.iterations.is_empty() {
        return Err(PlotError::NoData {
            what: "measurements",
        });
    }
    let title = trial_title(report);
    let k_max = report
        .iterations
        .iter()
        .map(|i| i.iteration)
        .max()
        .unwrap_or(1);
    let panel = |name: &str, unit: &str, axes, tol: Option<f64>| LogPanel {
        title: format!("{name}: |offset| (filled: within tolerance)"),
        y_desc: format!("|offset| [{unit}]"),
        k_max,
        tolerance: tol.map(|t| (t, format!("tolerance {t} {unit}"))),
        lines: trial_lines(report, axes),
        band_label: None,
        counts: Vec::new(),
    };
    let translation = panel("Translation", "mm", 0..3, tol.map(|t| t.mm));
    let rotation = panel("Rotation", "deg", 3..6, tol.map(|t| t.deg));
    render((2 * PANEL_W, PANEL_H + 40), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 16)).map_err(drawing)?;
        let (left, right) = root.split_horizontally(PANEL_W);
        translation.draw(&left)?;
        rotation.draw(&right)
    })
}
