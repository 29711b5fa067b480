//! The log-scale panel shared by the convergence profile and the trial figure: magnitudes against
//! the measurement index, one line per axis, an optional 5-95% band, markers and a tolerance line.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{drawing, Area, PlotError};

/// One axis' series in a [`LogPanel`].
pub(crate) struct Line {
    /// Legend text.
    pub label: String,
    /// Stroke colour.
    pub color: RGBColor,
    /// `(k, value)`, ascending k.
    pub points: Vec<(f64, f64)>,
    /// `(k, low, high)`: the band, empty for none.
    pub band: Vec<(f64, f64, f64)>,
    /// `(k, value, filled)`: markers, empty for none.
    pub markers: Vec<(f64, f64, bool)>,
}

/// A panel of magnitudes on a log axis against the measurement index `1..=k_max`.
pub(crate) struct LogPanel {
    /// Caption.
    pub title: String,
    /// Label of the y axis.
    pub y_desc: String,
    /// Largest measurement index.
    pub k_max: usize,
    /// Horizontal dashed line, with its legend text.
    pub tolerance: Option<(f64, String)>,
    /// The series.
    pub lines: Vec<Line>,
    /// Legend text of the band (drawn once, grey), when any line has one.
    pub band_label: Option<String>,
    /// `(k, trials)` written in grey above the x axis (empty: none).
    pub counts: Vec<(f64, u64)>,
}

/// Powers of ten around every positive value of the panel; `(1e-6, 1)` when there is none.
pub(crate) fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(hi > 0.0) {
        return (1e-6, 1.0);
    }
    let lo = 10f64.powi(lo.log10().floor() as i32);
    let mut hi = 10f64.powi(hi.log10().ceil() as i32);
    if hi <= lo {
        hi = lo * 10.0;
    }
    (lo, hi)
}

/// `1e-5`, `2e-5`: tick labels of a log axis.
pub(crate) fn log_tick(v: &f64) -> String {
    format!("{v:.0e}")
}

/// Integer ticks only (the measurement index).
pub(crate) fn integer_tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        String::new()
    }
}

impl LogPanel {
    fn bounds(&self) -> (f64, f64) {
        let tol = self.tolerance.iter().map(|(t, _)| *t);
        let lines = self.lines.iter().flat_map(|l| {
            let p = l.points.iter().map(|p| p.1);
            let b = l.band.iter().flat_map(|b| [b.1, b.2]);
            let m = l.markers.iter().map(|m| m.1);
            p.chain(b).chain(m)
        });
        log_bounds(tol.chain(lines))
    }

    /// Draws the panel into `area`.
    pub fn draw(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let (lo, hi) = self.bounds();
        let y = Clamp(lo);
        let x_max = self.k_max.max(1) as f64 + 0.5;
        let mut chart = self.chart(area, x_max, lo..hi)?;
        self.draw_bands(&mut chart, y)?;
        self.draw_lines(&mut chart, y)?;
        self.draw_counts(&mut chart, lo)?;
        self.draw_tolerance(&mut chart, x_max)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(drawing)
    }

    /// The chart with its caption, axes and labels.
    fn chart<'a, 'b>(
        &self,
        area: &'a Area<'b>,
        x_max: f64,
        y: std::ops::Range<f64>,
    ) -> Result<LogChart<'a, 'b>, PlotError> {
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(0.5..x_max, y.log_scale())
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("measurement k")
            .y_desc(self.y_desc.as_str())
            .x_labels(self.k_max.max(1) + 1)
            .x_label_formatter(&integer_tick)
            .y_label_formatter(&log_tick)
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(drawing)?;
        Ok(chart)
    }

    /// Each line's band, filled pale; the first one drawn carries the band's legend.
    fn draw_bands(&self, chart: &mut LogChart<'_, '_>, y: Clamp) -> Result<(), PlotError> {
        let mut band_labelled = false;
        for line in self.lines.iter().filter(|l| !l.band.is_empty()) {
            let mut poly: Vec<(f64, f64)> = line.band.iter().map(|b| (b.0, y.at(b.2))).collect();
            poly.extend(line.band.iter().rev().map(|b| (b.0, y.at(b.1))));
            let anno = chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    line.color.mix(0.15).filled(),
                )))
                .map_err(drawing)?;
            if let (false, Some(label)) = (band_labelled, &self.band_label) {
                band_labelled = true;
                anno.label(label.as_str()).legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLACK.mix(0.15).filled())
                });
            }
        }
        Ok(())
    }

    /// Each line with its legend, and its markers (filled or hollow).
    fn draw_lines(&self, chart: &mut LogChart<'_, '_>, y: Clamp) -> Result<(), PlotError> {
        for line in &self.lines {
            let color = line.color;
            chart
                .draw_series(LineSeries::new(
                    line.points.iter().map(|p| (p.0, y.at(p.1))),
                    color.stroke_width(2),
                ))
                .map_err(drawing)?
                .label(line.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(line.markers.iter().map(|m| {
                    let style = if m.2 {
                        color.filled()
                    } else {
                        color.stroke_width(1)
                    };
                    Circle::new((m.0, y.at(m.1)), 4, style)
                }))
                .map_err(drawing)?;
        }
        Ok(())
    }

    /// `n=...` in grey just above the x axis (at `lo`).
    fn draw_counts(&self, chart: &mut LogChart<'_, '_>, lo: f64) -> Result<(), PlotError> {
        let grey = TextStyle::from(("sans-serif", 11).into_font())
            .color(&RGBColor(0x70, 0x70, 0x70))
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        chart
            .draw_series(
                self.counts
                    .iter()
                    .map(|(k, n)| Text::new(format!("n={n}"), (*k, lo * 1.15), grey.clone())),
            )
            .map_err(drawing)?;
        Ok(())
    }

    /// The tolerance as a dashed line across the panel, with its legend.
    fn draw_tolerance(&self, chart: &mut LogChart<'_, '_>, x_max: f64) -> Result<(), PlotError> {
        let Some((tol, label)) = &self.tolerance else {
            return Ok(());
        };
        chart
            .draw_series(DashedLineSeries::new(
                [(0.5, *tol), (x_max, *tol)],
                8,
                5,
                BLACK.stroke_width(1),
            ))
            .map_err(drawing)?
            .label(label.as_str())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        Ok(())
    }
}

/// The chart of a [`LogPanel`]: measurement index against a log axis.
type LogChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, LogCoord<f64>>>;

/// Values at or below the bottom of the log axis (or not finite) are drawn on it.
#[derive(Clone, Copy)]
struct Clamp(f64);

impl Clamp {
    fn at(self, v: f64) -> f64 {
        if v.is_finite() && v > self.0 {
            v
        } else {
            self.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_bounds_are_powers_of_ten_around_positive_values() {
        let (lo, hi) = log_bounds([3e-7, 0.0, -1.0, f64::NAN, 0.2].into_iter());
        assert_eq!((lo, hi), (1e-7, 1.0));
        assert_eq!(log_bounds([0.0].into_iter()), (1e-6, 1.0));
        let (lo, hi) = log_bounds([1e-3].into_iter());
        assert_eq!((lo, hi), (1e-3, 1e-2));
    }

    #[test]
    fn ticks() {
        assert_eq!(log_tick(&1e-5), "1e-5");
        assert_eq!(integer_tick(&3.0), "3");
        assert_eq!(integer_tick(&2.5), "");
    }
}
