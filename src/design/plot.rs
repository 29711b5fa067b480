//! A designed layout (`losloc design --plot`): the PSD's active area (mm) with the square the
//! targets may lie in, the experiment's own targets and the designed ones; beside it the bound map
//! of each layout: every desired pose at its (x, z) (mm), coloured by its worst axis's bound over
//! that axis's tolerance (log scale, one scale for both maps, with its colour bar). A pose with no
//! bound is drawn as an open black ring.

use plotters::prelude::*;

use super::Design;
use crate::report::plot::{drawing, render, Area, PlotError, PANEL_H};

const OWN: RGBColor = RGBColor(0x7f, 0x7f, 0x7f);
const NEW: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const SIDE: u32 = 440;

/// Viridis-like colour of `t` in `[0, 1]` (five stops, linear between them).
fn colour(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (0x44, 0x01, 0x54),
        (0x3b, 0x52, 0x8b),
        (0x21, 0x91, 0x8c),
        (0x5e, 0xc9, 0x62),
        (0xfd, 0xe7, 0x25),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Per pose, `log10` of the worst axis's bound over its tolerance (`None`: no bound).
fn worst(bounds: &[[f64; 6]], tolerance: &[f64; 6]) -> Vec<Option<f64>> {
    bounds
        .iter()
        .map(|b| {
            let r = b.iter().zip(tolerance).fold(0.0f64, |a, (s, t)| {
                if s.is_finite() {
                    a.max(s / t)
                } else {
                    f64::NAN
                }
            });
            (r > 0.0 && r.is_finite()).then(|| r.log10())
        })
        .collect()
}

fn draw_layout(area: &Area<'_>, design: &Design, psd_half_mm: f64) -> Result<(), PlotError> {
    let h = psd_half_mm * 1.05;
    // Headroom above the active area for the legend.
    let top = psd_half_mm * 1.9;
    let mut chart = ChartBuilder::on(area)
        .caption("Targets on the PSD", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(-h..h, -h..top)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .x_desc("x_L (mm)")
        .y_desc("z_L (mm)")
        .draw()
        .map_err(drawing)?;
    let square = |a: f64| vec![(-a, -a), (a, -a), (a, a), (-a, a), (-a, -a)];
    chart
        .draw_series(LineSeries::new(square(psd_half_mm), BLACK.stroke_width(2)))
        .map_err(drawing)?
        .label("active area")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    let a = design.margin.usable_half_size_mm;
    chart
        .draw_series(DashedLineSeries::new(square(a), 6, 4, BLACK.into()))
        .map_err(drawing)?
        .label(format!(
            "targets' square (margin {:.3} mm)",
            design.margin.margin_mm
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
    let points = |t: &[[f64; 2]]| t.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    chart
        .draw_series(
            points(&design.before.targets_mm)
                .into_iter()
                .map(|p| Circle::new(p, 7, OWN.stroke_width(2))),
        )
        .map_err(drawing)?
        .label(format!("experiment's ({})", design.before.targets_mm.len()))
        .legend(|(x, y)| Circle::new((x + 8, y), 5, OWN.stroke_width(2)));
    chart
        .draw_series(
            points(&design.after.targets_mm)
                .into_iter()
                .map(|p| Circle::new(p, 4, NEW.filled())),
        )
        .map_err(drawing)?
        .label(format!(
            "designed ({}, criterion {})",
            design.after.targets_mm.len(),
            design.settings.criterion.name()
        ))
        .legend(|(x, y)| Circle::new((x + 8, y), 4, NEW.filled()));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(drawing)
}

/// One bound map: the poses at (x, z), coloured on `[lo, hi]` (log10 of worst bound / tolerance).
fn draw_map(
    area: &Area<'_>,
    design: &Design,
    values: &[Option<f64>],
    (lo, hi): (f64, f64),
    title: &str,
) -> Result<(), PlotError> {
    let xs: Vec<(f64, f64)> = design.poses.iter().map(|p| (p.0[0], p.0[2])).collect();
    let span = |f: fn(&(f64, f64)) -> f64| {
        let (a, b) = xs
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let pad = ((b - a) * 0.05).max(0.5);
        (a - pad)..(b + pad)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(span(|p| p.0), span(|p| p.1))
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .x_desc("desired x (mm)")
        .y_desc("desired z (mm)")
        .draw()
        .map_err(drawing)?;
    let width = (hi - lo).max(1e-12);
    chart
        .draw_series(xs.iter().zip(values).map(|(p, v)| match v {
            Some(v) => Circle::new(*p, 4, colour((v - lo) / width).filled()),
            None => Circle::new(*p, 4, BLACK.stroke_width(1)),
        }))
        .map_err(drawing)?;
    Ok(())
}

/// The colour bar of `[lo, hi]` (log10 of worst bound / tolerance), labelled in plain ratios.
fn draw_bar(area: &Area<'_>, (lo, hi): (f64, f64)) -> Result<(), PlotError> {
    let top = if hi > lo { hi } else { lo + 1.0 };
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(10)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, lo..top)
        .map_err(drawing)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("worst bound / tolerance (log)")
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .y_label_formatter(&|v| format!("{:.3}", 10f64.powf(*v)))
        .draw()
        .map_err(drawing)?;
    let n = 64;
    let step = (top - lo) / n as f64;
    chart
        .draw_series((0..n).map(|i| {
            let y = lo + i as f64 * step;
            Rectangle::new(
                [(0.0, y), (1.0, y + step)],
                colour(i as f64 / (n - 1) as f64).filled(),
            )
        }))
        .map_err(drawing)?;
    Ok(())
}

/// The figure of a design, drawn on a PSD of half-size `psd_half_mm` (mm).
pub fn design_svg(design: &Design, psd_half_mm: f64) -> Result<String, PlotError> {
    let before = worst(&design.bound_before, &design.tolerance);
    let after = worst(&design.bound_after, &design.tolerance);
    let (lo, hi) = before
        .iter()
        .chain(&after)
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let range = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let title = format!(
        "Layout design: {} points, criterion {}, {} poses",
        design.after.targets_mm.len(),
        design.settings.criterion.name(),
        design.poses.len()
    );
    render((3 * SIDE + 130, PANEL_H + 60), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 20)).map_err(drawing)?;
        let (panels, bar) = root.split_horizontally(3 * SIDE);
        let cells = panels.split_evenly((1, 3));
        draw_layout(&cells[0], design, psd_half_mm)?;
        let share = |s: f64| format!("{:.1}% within tolerance", 100.0 * s);
        let t_before = format!(
            "Bound, experiment's targets ({})",
            share(design.before.share_within_tolerance)
        );
        draw_map(&cells[1], design, &before, range, &t_before)?;
        let t_after = format!(
            "Bound, designed targets ({})",
            share(design.after.share_within_tolerance)
        );
        draw_map(&cells[2], design, &after, range, &t_after)?;
        draw_bar(&bar, range)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_runs_from_the_first_stop_to_the_last() {
        assert_eq!(colour(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(colour(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(colour(f64::NAN), colour(0.0));
        assert_eq!(colour(2.0), colour(1.0));
    }
}
