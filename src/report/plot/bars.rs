//! Bar charts: the histogram of the convergence iteration, and per case the share of seeds that
//! converge at each iteration (Table B1).

use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::panels::integer_tick;
use super::{drawing, render, Area, PlotError, PANEL_H, PANEL_W};
use crate::experiment::ExperimentSpec;
use crate::summary::Summary;

const BAR: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
const GREY: RGBColor = RGBColor(0x99, 0x99, 0x99);

/// Labels and counts of the histogram: every iteration from 1 to the largest seen (at least 2),
/// then the trials that did not converge.
fn iteration_bars(summary: &Summary<ExperimentSpec>) -> Vec<(String, u64)> {
    let hist = &summary.state.converged_at;
    let hi = hist.max().unwrap_or(0).max(2);
    let mut bars: Vec<(String, u64)> = (1..=hi).map(|k| (k.to_string(), hist.get(k))).collect();
    let failed = summary.trials.saturating_sub(hist.count());
    bars.push(("not converged".to_string(), failed));
    bars
}

fn share(c: u64, n: u64) -> String {
    if n == 0 {
        return String::new();
    }
    format!("{c} ({:.1}%)", 100.0 * c as f64 / n as f64)
}

/// "Convergence iteration (N of M converged, mean X)".
fn iterations_caption(summary: &Summary<ExperimentSpec>) -> String {
    match summary.iterations.mean {
        Some(m) => format!(
            "Convergence iteration ({} of {} converged, mean {m:.3})",
            summary.iterations.converged, summary.trials
        ),
        None => format!(
            "Convergence iteration (none of {} converged)",
            summary.trials
        ),
    }
}

/// The histogram of the convergence iteration of a summary (and its non-converged trials).
pub(crate) fn draw_iterations(
    area: &Area<'_>,
    summary: &Summary<ExperimentSpec>,
) -> Result<(), PlotError> {
    let bars = iteration_bars(summary);
    if bars.is_empty() {
        return Err(PlotError::NoData { what: "trials" });
    }
    let n = bars.len() as i32;
    let y_max = bars.iter().map(|b| b.1).max().unwrap_or(1).max(1) as f64 * 1.15;
    let caption = iterations_caption(summary);
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    let fmt = |v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(i) => labels.get(*i as usize).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..y_max)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(TRANSPARENT)
        .x_desc("measurement at convergence")
        .y_desc("trials")
        .x_label_formatter(&fmt)
        .y_label_formatter(&integer_tick)
        .draw()
        .map_err(drawing)?;
    let color = |label: &str| if label == "not converged" { GREY } else { BAR };
    chart
        .draw_series(bars.iter().enumerate().map(|(i, (label, c))| {
            let i = i as i32;
            let mut r = Rectangle::new(
                [
                    (SegmentValue::Exact(i), 0.0),
                    (SegmentValue::Exact(i + 1), *c as f64),
                ],
                color(label).filled(),
            );
            r.set_margin(0, 0, 8, 8);
            r
        }))
        .map_err(drawing)?;
    let style =
        TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Center, VPos::Bottom));
    chart
        .draw_series(bars.iter().enumerate().map(|(i, (_, c))| {
            Text::new(
                share(*c, summary.trials),
                (SegmentValue::CenterOf(i as i32), *c as f64),
                style.clone(),
            )
        }))
        .map_err(drawing)?;
    Ok(())
}

/// One case of [`case_shares_svg`].
#[derive(Clone, Debug, PartialEq)]
pub struct CaseShares {
    /// Tick label under the bar.
    pub label: String,
    /// Shares (0..=1) converging at 3 or fewer, at 4, at 5 or more measurements, and not
    /// converging.
    pub shares: [f64; 4],
    /// Text above the bar (e.g. the paper's iteration count).
    pub note: String,
}

/// Legend names of the four stacked shares of [`CaseShares::shares`].
pub const SHARE_NAMES: [&str; 4] = [
    "converged at <= 3",
    "converged at 4",
    "converged at >= 5",
    "not converged",
];

const SHARE_COLORS: [RGBColor; 4] = [
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0xd6, 0x27, 0x28),
    GREY,
];

/// Per case, the stacked shares of seeds converging at <= 3, 4, >= 5 measurements and not
/// converging, with each case's note above its bar.
pub fn case_shares_svg(title: &str, cases: &[CaseShares]) -> Result<String, PlotError> {
    if cases.is_empty() {
        return Err(PlotError::NoData { what: "cases" });
    }
    render((2 * PANEL_W, PANEL_H), title, |root| {
        let root = root.titled(title, ("sans-serif", 16)).map_err(drawing)?;
        let (chart, legend) = root.split_horizontally(2 * PANEL_W - LEGEND_W);
        draw_case_shares(&chart, cases)?;
        draw_share_legend(&legend)
    })
}

const LEGEND_W: u32 = 170;

fn draw_share_legend(area: &Area<'_>) -> Result<(), PlotError> {
    let style =
        TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (s, name) in SHARE_NAMES.iter().enumerate() {
        let y = 60 + 24 * s as i32;
        area.draw(&Rectangle::new(
            [(8, y - 7), (24, y + 7)],
            SHARE_COLORS[s].filled(),
        ))
        .map_err(drawing)?;
        area.draw(&Text::new(*name, (32, y), style.clone()))
            .map_err(drawing)?;
    }
    Ok(())
}

fn draw_case_shares(area: &Area<'_>, cases: &[CaseShares]) -> Result<(), PlotError> {
    let n = cases.len() as i32;
    let labels: Vec<String> = cases.iter().map(|c| c.label.clone()).collect();
    let fmt = |v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(i) => labels.get(*i as usize).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..110.0)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(TRANSPARENT)
        .x_labels(cases.len())
        .x_desc("case")
        .y_desc("share of seeds [%]")
        .x_label_formatter(&fmt)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(drawing)?;
    for (s, color) in SHARE_COLORS.into_iter().enumerate() {
        chart
            .draw_series(cases.iter().enumerate().map(|(i, c)| {
                let below: f64 = c.shares[..s].iter().sum();
                let i = i as i32;
                let mut r = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), 100.0 * below),
                        (SegmentValue::Exact(i + 1), 100.0 * (below + c.shares[s])),
                    ],
                    color.filled(),
                );
                r.set_margin(0, 0, 4, 4);
                r
            }))
            .map_err(drawing)?;
    }
    let style =
        TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Center, VPos::Bottom));
    chart
        .draw_series(cases.iter().enumerate().map(|(i, c)| {
            Text::new(
                c.note.clone(),
                (SegmentValue::CenterOf(i as i32), 108.0),
                style.clone(),
            )
        }))
        .map_err(drawing)?;
    Ok(())
}
