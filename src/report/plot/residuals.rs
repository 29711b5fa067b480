//! The residual distribution at convergence: per axis, the signed offset at the last measurement of
//! converged trials in units of its tolerance (mm axes over `tolerance_mm`, angles over
//! `tolerance_deg`), as box (25-75%), whiskers (5-95%), median and min/max markers. The quantiles
//! come from the summary's exact state (`state.final_offset`), i.e. the same sketches as its
//! `final_offset` figures.

use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;

use super::{drawing, Area, PlotError, AXIS_COLORS, AXIS_LABELS};
use crate::experiment::ExperimentSpec;
use crate::summary::Summary;

/// The drawn statistics of one axis, over its tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AxisBox {
    pub min: f64,
    pub p05: f64,
    pub p25: f64,
    pub p50: f64,
    pub p75: f64,
    pub p95: f64,
    pub max: f64,
}

pub(crate) fn boxes(summary: &Summary<ExperimentSpec>) -> Option<[AxisBox; 6]> {
    let lp = &summary.experiment.r#loop;
    let mut out = [AxisBox {
        min: 0.0,
        p05: 0.0,
        p25: 0.0,
        p50: 0.0,
        p75: 0.0,
        p95: 0.0,
        max: 0.0,
    }; 6];
    for (i, (b, m)) in out
        .iter_mut()
        .zip(&summary.state.final_offset.axes)
        .enumerate()
    {
        let tol = if i < 3 {
            lp.tolerance_mm
        } else {
            lp.tolerance_deg
        };
        let q = |p: f64| m.quantile(p).map(|v| v / tol);
        *b = AxisBox {
            min: m.min()? / tol,
            p05: q(0.05)?,
            p25: q(0.25)?,
            p50: q(0.5)?,
            p75: q(0.75)?,
            p95: q(0.95)?,
            max: m.max()? / tol,
        };
    }
    Some(out)
}

/// Draws the residual panel.
pub(crate) fn draw(area: &Area<'_>, summary: &Summary<ExperimentSpec>) -> Result<(), PlotError> {
    let boxes = boxes(summary).ok_or(PlotError::NoData {
        what: "converged trials",
    })?;
    let reach = boxes
        .iter()
        .map(|b| b.min.abs().max(b.max.abs()))
        .fold(1.0f64, f64::max)
        * 1.1;
    let fmt = |v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(i) => AXIS_LABELS.get(*i as usize).copied().unwrap_or("").into(),
        _ => String::new(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "Residual at convergence / tolerance ({} trials)",
                summary.iterations.converged
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((0..5).into_segmented(), -reach..reach)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(TRANSPARENT)
        .x_desc("axis (box 25-75%, whiskers 5-95%, dots min and max)")
        .y_desc("offset / tolerance")
        .x_label_formatter(&fmt)
        .y_label_formatter(&|v| format!("{:.1}", if v.abs() < 1e-9 { 0.0 } else { *v }))
        .draw()
        .map_err(drawing)?;
    for t in [-1.0, 1.0] {
        chart
            .draw_series(DashedLineSeries::new(
                [(SegmentValue::Exact(0), t), (SegmentValue::Last, t)],
                8,
                5,
                BLACK.stroke_width(1),
            ))
            .map_err(drawing)?;
    }
    for (i, b) in boxes.iter().enumerate() {
        draw_box(&mut chart, i as i32, b, AXIS_COLORS[i], reach * 0.006)?;
    }
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<
        plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordi32>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

fn draw_box(
    chart: &mut Chart<'_, '_>,
    i: i32,
    b: &AxisBox,
    color: RGBColor,
    half_line: f64,
) -> Result<(), PlotError> {
    let c = || SegmentValue::CenterOf(i);
    let whisker = PathElement::new(vec![(c(), b.p05), (c(), b.p95)], color.stroke_width(2));
    let mut body = Rectangle::new(
        [
            (SegmentValue::Exact(i), b.p25),
            (SegmentValue::Exact(i + 1), b.p75),
        ],
        color.mix(0.35).filled(),
    );
    body.set_margin(0, 0, 18, 18);
    let mut median = Rectangle::new(
        [
            (SegmentValue::Exact(i), b.p50 - half_line),
            (SegmentValue::Exact(i + 1), b.p50 + half_line),
        ],
        BLACK.filled(),
    );
    median.set_margin(0, 0, 18, 18);
    chart.draw_series([whisker]).map_err(drawing)?;
    chart.draw_series([body, median]).map_err(drawing)?;
    chart
        .draw_series([b.min, b.max].map(|v| Circle::new((c(), v), 3, color.filled())))
        .map_err(drawing)?;
    Ok(())
}
