//! SVG figures of summaries and trials (the `plotters` crate, SVG backend, no system fonts).
//!
//! What a summary holds, drawn as the paper draws it: the convergence profile (per axis, the
//! median absolute offset against the measurement index on a log scale with its 5-95% band and the
//! tolerance, translation and rotation in two panels, like the paper's Figure 5), the histogram of
//! the convergence iteration, and the residual distribution at convergence (per axis, box and
//! whiskers in units of the tolerance). [`summary_svg`] puts the four panels in one figure;
//! [`profile_svg`], [`iterations_svg`] and [`residuals_svg`] draw them alone. [`trial_svg`] draws
//! one trial's offsets, [`sweep_svg`] the mean iterations and convergence rate of several summaries
//! against a swept parameter, [`case_shares_svg`] the share of seeds converging at each iteration
//! per case (Table B1).
//!
//! Text is written as SVG `<text>` elements and laid out with plotters' built-in estimate of text
//! width (no font files are read), so the figures build on machines without fontconfig; the viewer
//! renders the text with its own sans-serif font. Every coordinate is an integer pixel, so the same
//! input gives the same bytes. Each figure carries a `<title>`. Magnitudes that are zero (or below
//! the axis) are drawn on the bottom of the log axis.

mod bars;
mod panels;
mod profile;
mod residuals;
mod sweep;

use plotters::prelude::*;

use crate::experiment::ExperimentSpec;
use crate::summary::Summary;

pub use bars::{case_shares_svg, CaseShares};
pub use profile::{trial_svg, trial_svg_with_tolerance, Tolerance};
pub use sweep::{sweep_samples, sweep_svg, SweepSample};

/// Why a figure could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The drawing backend failed (a broken invariant: the SVG backend writes to a string).
    #[error("drawing the figure failed: {0}")]
    Drawing(String),
    /// There is nothing to draw: `what` names the missing data.
    #[error("nothing to draw: the input has no {what}")]
    NoData {
        /// The missing data, e.g. `"per_iteration"`.
        what: &'static str,
    },
    /// A sweep's parameter could not be read from a summary's experiment.
    #[error("sweep parameter '{path}': {reason}")]
    SweepParameter {
        /// The dotted key path, e.g. `actuation.sigma_um`.
        path: String,
        /// Why it could not be read.
        reason: String,
    },
}

pub(crate) fn drawing<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Drawing(e.to_string())
}

/// The SVG area type every panel draws on.
pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Colour of each offset axis, in the order of [`crate::summary::AXES`].
pub const AXIS_COLORS: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

/// Display names of the offset axes, in the order of [`crate::summary::AXES`].
pub const AXIS_LABELS: [&str; 6] = ["x", "y", "z", "gamma", "beta", "alpha"];

/// Width of a one-panel-wide figure (px).
pub(crate) const PANEL_W: u32 = 520;
/// Height of a one-panel-high figure (px).
pub(crate) const PANEL_H: u32 = 400;

/// Draws into a `w` x `h` SVG and returns its text, with `title` as the SVG's `<title>`.
pub(crate) fn render(
    (w, h): (u32, u32),
    title: &str,
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        draw(&root)?;
        root.present().map_err(drawing)?;
    }
    Ok(with_title(svg, title))
}

/// Inserts `<title>` right after the opening `<svg ...>` tag.
fn with_title(svg: String, title: &str) -> String {
    let Some(open) = svg.find("<svg") else {
        return svg;
    };
    let Some(end) = svg[open..].find('>') else {
        return svg;
    };
    let at = open + end + 1;
    let mut out = String::with_capacity(svg.len() + title.len() + 16);
    out.push_str(&svg[..at]);
    out.push_str("\n<title>");
    out.push_str(&xml_escape(title));
    out.push_str("</title>");
    out.push_str(&svg[at..]);
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The title line of a summary's figures: the experiment's name and trial count.
fn summary_title(s: &Summary<ExperimentSpec>) -> String {
    format!("{} ({} trials)", s.experiment.name, s.trials)
}

/// The summary's figure: convergence profile (translation, rotation), convergence-iteration
/// histogram and residuals, in a 2 x 2 grid.
pub fn summary_svg(summary: &Summary<ExperimentSpec>) -> Result<String, PlotError> {
    let title = summary_title(summary);
    render((2 * PANEL_W, 2 * PANEL_H + 40), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 22)).map_err(drawing)?;
        let cells = root.split_evenly((2, 2));
        let profile = profile::SummaryProfile::new(summary)?;
        profile.draw_translation(&cells[0])?;
        profile.draw_rotation(&cells[1])?;
        bars::draw_iterations(&cells[2], summary)?;
        residuals::draw(&cells[3], summary)
    })
}

/// The convergence profile alone: translation and rotation panels side by side.
pub fn profile_svg(summary: &Summary<ExperimentSpec>) -> Result<String, PlotError> {
    let title = format!("Convergence profile: {}", summary_title(summary));
    render((2 * PANEL_W, PANEL_H + 40), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 22)).map_err(drawing)?;
        let (left, right) = root.split_horizontally(PANEL_W);
        let profile = profile::SummaryProfile::new(summary)?;
        profile.draw_translation(&left)?;
        profile.draw_rotation(&right)
    })
}

/// The histogram of the convergence iteration alone.
pub fn iterations_svg(summary: &Summary<ExperimentSpec>) -> Result<String, PlotError> {
    let title = format!("Convergence iteration: {}", summary_title(summary));
    render((PANEL_W, PANEL_H), &title, |root| {
        bars::draw_iterations(root, summary)
    })
}

/// The residual distribution at convergence alone.
pub fn residuals_svg(summary: &Summary<ExperimentSpec>) -> Result<String, PlotError> {
    let title = format!("Residuals at convergence: {}", summary_title(summary));
    render((PANEL_W, PANEL_H), &title, |root| {
        residuals::draw(root, summary)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn title_goes_after_the_svg_tag_and_is_escaped() {
        let s = with_title("<svg a=\"1\">\n<rect/>\n</svg>".into(), "a < b & c");
        assert_eq!(
            s,
            "<svg a=\"1\">\n<title>a &lt; b &amp; c</title>\n<rect/>\n</svg>"
        );
        assert_eq!(with_title("no svg".into(), "t"), "no svg");
    }
}
