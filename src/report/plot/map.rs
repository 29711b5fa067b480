//! The heatmap of one statistic of a summary's map (`losloc plot SUMMARY --map STATISTIC`): the
//! bins over the map's two axes of the desired pose, coloured on a linear scale (viridis) with a
//! colour bar in the statistic's unit; bins no trial reached (or with nothing to average, e.g. no
//! converged trial) are drawn light grey and named in the legend as empty.
//!
//! A statistic is a dotted path into the map's grids as the summary writes them
//! ([`crate::summary::map::MapSummary`]): `trials`, `convergence_rate`, `converged_at_mean`,
//! `outcomes.converged`, `final_offset.x_mm.mean`, `final_offset.rotation_norm_deg.rms`,
//! `sensing.bound.gamma_deg.mean`, `sensing.above_tolerance_share.any`.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

use super::{drawing, render, summary_title, Area, PlotError};
use crate::experiment::ExperimentSpec;
use crate::summary::map::MapSummary;
use crate::summary::Summary;

/// Colour of a bin with nothing to show.
const EMPTY: RGBColor = RGBColor(0xe4, 0xe4, 0xe4);

/// Viridis at 0, 1/4, 1/2, 3/4 and 1.
const VIRIDIS: [(u8, u8, u8); 5] = [
    (0x44, 0x01, 0x54),
    (0x3b, 0x52, 0x8b),
    (0x21, 0x91, 0x8c),
    (0x5e, 0xc9, 0x62),
    (0xfd, 0xe7, 0x25),
];

/// The colour of `t` in `[0, 1]`, interpolated between the viridis stops.
fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The grids of a map as JSON, without its state and geometry: the tree of statistics.
fn statistics(map: &MapSummary) -> Value {
    let mut v = serde_json::to_value(map).unwrap_or(Value::Null);
    if let Some(o) = v.as_object_mut() {
        for k in ["axes", "bins", "edges", "state"] {
            o.remove(k);
        }
    }
    v
}

/// Every statistic's dotted path in `v` (the leaves that are grids).
fn statistic_paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Object(o) => {
            for (k, child) in o {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                statistic_paths(child, &p, out);
            }
        }
        Value::Array(_) => out.push(prefix.to_string()),
        _ => {}
    }
}

/// The grid at `path`: per bin a number, or `None` for an empty one.
fn grid_at(v: &Value, path: &str) -> Option<Vec<Vec<Option<f64>>>> {
    let mut at = v;
    for part in path.split('.') {
        at = at.as_object()?.get(part)?;
    }
    at.as_array()?
        .iter()
        .map(|row| {
            row.as_array()
                .map(|r| r.iter().map(Value::as_f64).collect::<Vec<_>>())
        })
        .collect()
}

/// The unit a statistic is in, for the colour bar.
fn unit_of(statistic: &str) -> &'static str {
    let parts: Vec<&str> = statistic.split('.').collect();
    if parts[0] == "trials" || parts[0] == "outcomes" {
        "trials"
    } else if parts[0] == "convergence_rate" || statistic.contains("share") {
        "share of the bin's trials"
    } else if parts[0] == "converged_at_mean" {
        "measurement"
    } else if parts.iter().any(|p| p.ends_with("_mm")) {
        "mm"
    } else if parts.iter().any(|p| p.ends_with("_deg")) {
        "deg"
    } else {
        "value"
    }
}

/// `"x_mm"` as an axis label: `"x (mm)"`.
fn axis_label(key: &str) -> String {
    match key.rsplit_once('_') {
        Some((name, unit)) => format!("desired {name} ({unit})"),
        None => key.to_string(),
    }
}

/// The smallest and largest value, spread apart when they are equal (a flat map).
fn value_range(grid: &[Vec<Option<f64>>]) -> Option<(f64, f64)> {
    let values = grid.iter().flatten().flatten().copied();
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return None;
    }
    if lo < hi {
        return Some((lo, hi));
    }
    let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.5 };
    Some((lo - pad, hi + pad))
}

/// A tick label: a few significant digits.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0" } else { s }.to_string()
    }
}

/// What one heatmap draws.
struct Heatmap<'a> {
    map: &'a MapSummary,
    statistic: &'a str,
    grid: Vec<Vec<Option<f64>>>,
    range: (f64, f64),
}

impl Heatmap<'_> {
    fn colour(&self, v: Option<f64>) -> RGBColor {
        let (lo, hi) = self.range;
        v.map_or(EMPTY, |v| viridis((v - lo) / (hi - lo)))
    }

    fn draw_bins(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let [e0, e1] = &self.map.edges;
        let (x0, x1) = (e0[0], e0[e0.len() - 1]);
        let (y0, y1) = (e1[0], e1[e1.len() - 1]);
        let empty = self.grid.iter().flatten().filter(|v| v.is_none()).count();
        let caption = format!(
            "{} ({}; {empty} of {} bins empty)",
            self.statistic,
            unit_of(self.statistic),
            self.map.bins[0] * self.map.bins[1]
        );
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(axis_label(&self.map.axes[0]))
            .y_desc(axis_label(&self.map.axes[1]))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(drawing)?;
        let cells = self.grid.iter().enumerate().flat_map(|(i, row)| {
            row.iter().enumerate().map(move |(j, v)| {
                let fill = self.colour(*v).filled();
                Rectangle::new([(e0[i], e1[j]), (e0[i + 1], e1[j + 1])], fill)
            })
        });
        chart.draw_series(cells).map_err(drawing)?;
        Ok(())
    }

    fn draw_colour_bar(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let (lo, hi) = self.range;
        let mut chart = ChartBuilder::on(area)
            .margin_top(40)
            .margin_bottom(56)
            .margin_right(8)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(unit_of(self.statistic))
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(drawing)?;
        const STEPS: usize = 64;
        let step = (hi - lo) / STEPS as f64;
        let bands = (0..STEPS).map(|k| {
            let a = lo + step * k as f64;
            let fill = viridis((k as f64 + 0.5) / STEPS as f64).filled();
            Rectangle::new([(0.0, a), (1.0, a + step)], fill)
        });
        chart.draw_series(bands).map_err(drawing)?;
        let (w, h) = area.dim_in_pixel();
        let (x, y) = (w as i32 - 74, h as i32 - 30);
        area.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], EMPTY.filled()))
            .map_err(drawing)?;
        let style = ("sans-serif", 13)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Top));
        area.draw(&Text::new("empty", (x + 18, y), style))
            .map_err(drawing)
    }
}

/// The heatmap of `statistic` (a dotted path into the map's grids, e.g. `converged_at_mean`,
/// `final_offset.x_mm.mean`, `sensing.bound.gamma_deg.rms`) of the first map of `summary`.
///
/// # Errors
/// [`PlotError::NoData`] when the summary has no map, [`PlotError::MapStatistic`] when it has no
/// such statistic (the message lists those it has).
pub fn map_svg(summary: &Summary<ExperimentSpec>, statistic: &str) -> Result<String, PlotError> {
    let map = summary.maps.first().ok_or(PlotError::NoData {
        what: "maps (run an experiment with a [map] table)",
    })?;
    let tree = statistics(map);
    let unknown = || {
        let mut known = Vec::new();
        statistic_paths(&tree, "", &mut known);
        PlotError::MapStatistic {
            statistic: statistic.to_string(),
            known,
        }
    };
    let grid = grid_at(&tree, statistic).ok_or_else(unknown)?;
    let range = value_range(&grid).unwrap_or((0.0, 1.0));
    let heat = Heatmap {
        map,
        statistic,
        grid,
        range,
    };
    let title = format!("Map of {statistic}: {}", summary_title(summary));
    render((720, 560), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 20)).map_err(drawing)?;
        let (left, right) = root.split_horizontally(600);
        heat.draw_bins(&left)?;
        heat.draw_colour_bar(&right)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_and_labels() {
        assert_eq!(unit_of("trials"), "trials");
        assert_eq!(unit_of("outcomes.converged"), "trials");
        assert_eq!(unit_of("final_offset.x_mm.mean"), "mm");
        assert_eq!(unit_of("true_offset.rotation_norm_deg.mean"), "deg");
        assert_eq!(
            unit_of("truly_within_tolerance_share"),
            "share of the bin's trials"
        );
        assert_eq!(unit_of("sensing.bound.gamma_deg.rms"), "deg");
        assert_eq!(
            unit_of("sensing.above_tolerance_share.x_mm"),
            "share of the bin's trials"
        );
        assert_eq!(unit_of("converged_at_mean"), "measurement");
        assert_eq!(axis_label("gamma_deg"), "desired gamma (deg)");
        assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(value_range(&[vec![None, Some(2.0)]]), Some((1.0, 3.0)));
        assert_eq!(value_range(&[vec![None]]), None);
        assert_eq!(tick(&0.25), "0.25");
        assert_eq!(tick(&1.2e-5), "1.20e-5");
    }
}
