//! A sweep: the mean convergence iteration and the convergence rate against a swept parameter,
//! one line per combination of the other swept parameters.
//!
//! Samples come from a sweep summary's `points` (each with its `values` and `summary`:
//! [`sweep_samples`]) or from separate summaries, whose parameter is read from
//! each resolved experiment by a dotted key path such as `actuation.sigma_um`
//! ([`SweepSample::from_summary`]). The x axis is a numeric parameter; a named one (such as
//! `estimator`) labels the lines.

use std::collections::BTreeMap;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::{drawing, render, Area, PlotError, AXIS_COLORS, PANEL_H, PANEL_W};
use crate::experiment::spec::sweep::SweepValue;
use crate::experiment::sweep::SweepSummary;
use crate::experiment::ExperimentSpec;
use crate::summary::Summary;

/// One point of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSample {
    /// Swept parameter -> value at this point (a number, or a name such as an estimator's).
    pub values: BTreeMap<String, SweepValue>,
    /// Mean measurement index at convergence (none when no trial converged).
    pub mean_iterations: Option<f64>,
    /// Share of trials that converged.
    pub convergence_rate: Option<f64>,
}

fn lookup<'a>(json: &'a serde_json::Value, path: &str) -> Result<&'a serde_json::Value, String> {
    let mut at = json;
    for key in path.split('.') {
        at = at.get(key).ok_or_else(|| {
            let keys = match at.as_object() {
                Some(o) => o.keys().cloned().collect::<Vec<_>>().join(", "),
                None => "none (not a table)".into(),
            };
            format!("no key '{key}' (keys here: {keys})")
        })?;
    }
    Ok(at)
}

impl SweepSample {
    /// The sample of one summary, its parameter read at dotted `path` (e.g. `actuation.eta`,
    /// `loop.tolerance_mm`) from the summary's experiment.
    pub fn from_summary(path: &str, summary: &Summary<ExperimentSpec>) -> Result<Self, PlotError> {
        let err = |reason: String| PlotError::SweepParameter {
            path: path.to_string(),
            reason,
        };
        let json = serde_json::to_value(&summary.experiment).map_err(|e| err(e.to_string()))?;
        let at = lookup(&json, path).map_err(err)?;
        let value =
            sweep_value(at).ok_or_else(|| err(format!("{at} is not a number or a name")))?;
        Ok(SweepSample {
            values: BTreeMap::from([(path.to_string(), value)]),
            mean_iterations: summary.iterations.mean,
            convergence_rate: summary.iterations.convergence_rate,
        })
    }
}

/// A JSON number or string as a swept value.
fn sweep_value(v: &serde_json::Value) -> Option<SweepValue> {
    match v {
        serde_json::Value::Number(n) => n.as_f64().map(SweepValue::Number),
        serde_json::Value::String(s) => Some(SweepValue::Text(s.clone())),
        _ => None,
    }
}

/// The samples of a sweep summary, one per point in its order.
pub fn sweep_samples(sweep: &SweepSummary) -> Vec<SweepSample> {
    sweep
        .points
        .iter()
        .map(|p| SweepSample {
            values: p.values.clone(),
            mean_iterations: p.summary.iterations.mean,
            convergence_rate: p.summary.iterations.convergence_rate,
        })
        .collect()
}

/// ` (numeric: a, b)`: the numeric parameters of a sample, for error messages.
fn numeric_keys(s: &SweepSample) -> String {
    let keys: Vec<&str> = s
        .values
        .iter()
        .filter(|(_, v)| v.as_f64().is_some())
        .map(|(k, _)| k.as_str())
        .collect();
    if keys.is_empty() {
        String::new()
    } else {
        format!(" (numeric: {})", keys.join(", "))
    }
}

/// `(x, mean iterations, convergence rate)`.
type Row = (f64, Option<f64>, Option<f64>);

/// One line: the other parameters' values, and its rows sorted by x.
type Series = (String, Vec<Row>);

fn series(x: &str, samples: &[SweepSample]) -> Result<Vec<Series>, PlotError> {
    let mut out: Vec<Series> = Vec::new();
    for s in samples {
        let v = s.values.get(x).ok_or_else(|| PlotError::SweepParameter {
            path: x.to_string(),
            reason: format!(
                "not a swept parameter (swept: {})",
                s.values.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        })?;
        let v = v.as_f64().ok_or_else(|| PlotError::SweepParameter {
            path: x.to_string(),
            reason: format!(
                "its values are names ({v}, ...), not numbers: plot against a numeric parameter{}",
                numeric_keys(s)
            ),
        })?;
        let label = s
            .values
            .iter()
            .filter(|(k, _)| k.as_str() != x)
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        let point = (v, s.mean_iterations, s.convergence_rate);
        match out.iter_mut().find(|(l, _)| *l == label) {
            Some((_, pts)) => pts.push(point),
            None => out.push((label, vec![point])),
        }
    }
    for (_, pts) in &mut out {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(out)
}

/// Where the positive values of the swept parameter span two decades or more, the x axis is
/// logarithmic: values are drawn at `log10(x)`, and 0 one decade left of the smallest positive
/// value (labelled 0).
fn log_axis(all: &mut [Series]) -> Option<f64> {
    let xs = all.iter().flat_map(|(_, p)| p.iter().map(|p| p.0));
    if xs.clone().any(|x| x < 0.0) {
        return None;
    }
    let lo = xs
        .clone()
        .filter(|x| *x > 0.0)
        .fold(f64::INFINITY, f64::min);
    let hi = xs.fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi / lo >= 100.0) {
        return None;
    }
    let zero_at = lo.log10().floor() - 1.0;
    for (_, pts) in all.iter_mut() {
        for q in pts.iter_mut() {
            q.0 = if q.0 > 0.0 { q.0.log10() } else { zero_at };
        }
    }
    Some(zero_at)
}

fn x_range(all: &[Series]) -> std::ops::Range<f64> {
    let xs = all.iter().flat_map(|(_, p)| p.iter().map(|p| p.0));
    let lo = xs.clone().fold(f64::INFINITY, f64::min);
    let hi = xs.fold(f64::NEG_INFINITY, f64::max);
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1.0) * 0.5
    };
    (lo - pad)..(hi + pad)
}

struct Panel<'a> {
    x_desc: &'a str,
    title: &'a str,
    y_desc: &'a str,
    y: std::ops::Range<f64>,
    pick: fn(&Row) -> Option<f64>,
}

/// The label of the tick at `10^n`: plain from 0.0001 to 10000, `1e{n}` beyond (not hundreds of
/// digits).
fn decade_label(n: i32) -> String {
    if n.abs() <= 4 {
        format!("{}", 10f64.powi(n))
    } else {
        format!("1e{n}")
    }
}

fn draw_panel(
    area: &Area<'_>,
    p: &Panel<'_>,
    all: &[Series],
    x: std::ops::Range<f64>,
    log_zero: Option<f64>,
) -> Result<(), PlotError> {
    let x_label = |v: &f64| match log_zero {
        Some(z) if (*v - z).abs() < 1e-9 => "0".to_string(),
        Some(z) if *v < z + 0.5 => String::new(),
        Some(_) if (v - v.round()).abs() < 1e-9 => decade_label(v.round() as i32),
        _ => String::new(),
    };
    let x_desc = match log_zero {
        Some(_) => format!("{} (log scale)", p.x_desc),
        None => p.x_desc.to_string(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x, p.y.clone())
        .map_err(drawing)?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(TRANSPARENT);
    if log_zero.is_some() {
        mesh.x_label_formatter(&x_label);
    }
    mesh.x_desc(x_desc)
        .y_desc(p.y_desc)
        .draw()
        .map_err(drawing)?;
    for (i, (label, pts)) in all.iter().enumerate() {
        let color = AXIS_COLORS[i % AXIS_COLORS.len()];
        let xy: Vec<(f64, f64)> = pts
            .iter()
            .filter_map(|q| Some((q.0, (p.pick)(q)?)))
            .collect();
        let anno = chart
            .draw_series(LineSeries::new(xy.iter().copied(), color.stroke_width(2)))
            .map_err(drawing)?;
        if !label.is_empty() {
            anno.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        chart
            .draw_series(xy.iter().map(|q| Circle::new(*q, 4, color.filled())))
            .map_err(drawing)?;
    }
    if all.iter().any(|(l, _)| !l.is_empty()) {
        draw_legend(&mut chart, p, all)?;
    }
    Ok(())
}

/// The legend, in a lower corner away from where the lines end (lower left when they end low:
/// falling curves leave it empty).
fn draw_legend<'a, 'b: 'a>(
    chart: &mut SweepChart<'a, 'b>,
    p: &Panel<'_>,
    all: &[Series],
) -> Result<(), PlotError> {
    let ends: Vec<f64> = all
        .iter()
        .filter_map(|(_, pts)| pts.iter().rev().find_map(|q| (p.pick)(q)))
        .collect();
    let mid = 0.5 * (p.y.start + p.y.end);
    let high = !ends.is_empty() && ends.iter().sum::<f64>() / ends.len() as f64 > mid;
    let corner = if high {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::LowerLeft
    };
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(drawing)
}

/// A sweep panel's chart: the swept parameter (or its log10) against a linear axis.
type SweepChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Mean convergence iteration and convergence rate against the swept parameter `x`, one line per
/// combination of the other swept parameters (samples in any order).
pub fn sweep_svg(x: &str, samples: &[SweepSample]) -> Result<String, PlotError> {
    if samples.is_empty() {
        return Err(PlotError::NoData {
            what: "sweep points",
        });
    }
    let mut all = series(x, samples)?;
    let log_zero = log_axis(&mut all);
    let top = all
        .iter()
        .flat_map(|(_, p)| p.iter().filter_map(|q| q.1))
        .fold(1.0f64, f64::max)
        .ceil()
        + 1.0;
    let title = format!("Sweep over {x} ({} points)", samples.len());
    let xr = x_range(&all);
    let mean = Panel {
        x_desc: x,
        title: "Mean convergence iteration",
        y_desc: "measurement at convergence",
        y: 0.0..top,
        pick: |q| q.1,
    };
    let rate = Panel {
        x_desc: x,
        title: "Convergence rate",
        y_desc: "converged [%]",
        y: 0.0..105.0,
        pick: |q| q.2.map(|r| 100.0 * r),
    };
    render((2 * PANEL_W, PANEL_H + 40), &title, |root| {
        let root = root.titled(&title, ("sans-serif", 22)).map_err(drawing)?;
        let (left, right) = root.split_horizontally(PANEL_W);
        draw_panel(&left, &mean, &all, xr.clone(), log_zero)?;
        draw_panel(&right, &rate, &all, xr, log_zero)
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn decade_labels_are_compact() {
        assert_eq!(super::decade_label(-2), "0.01");
        assert_eq!(super::decade_label(3), "1000");
        assert_eq!(super::decade_label(300), "1e300");
        assert_eq!(super::decade_label(-300), "1e-300");
    }

    use super::*;

    fn sample(eta: f64, sigma: f64, mean: f64) -> SweepSample {
        SweepSample {
            values: BTreeMap::from([
                ("eta".into(), eta.into()),
                ("sigma_um".into(), sigma.into()),
            ]),
            mean_iterations: Some(mean),
            convergence_rate: Some(1.0),
        }
    }

    #[test]
    fn the_x_axis_is_logarithmic_over_two_decades_with_zero_a_decade_left() {
        let mk = |xs: &[f64]| -> Vec<Series> {
            vec![(
                String::new(),
                xs.iter().map(|x| (*x, Some(1.0), Some(1.0))).collect(),
            )]
        };
        let mut wide = mk(&[0.0, 0.001, 0.01, 1.0]);
        assert_eq!(log_axis(&mut wide), Some(-4.0));
        let xs: Vec<f64> = wide[0].1.iter().map(|q| q.0).collect();
        assert_eq!(xs, vec![-4.0, -3.0, -2.0, 0.0]);
        // Less than two decades, or negative values: linear, untouched.
        for v in [vec![0.01, 0.02, 0.05], vec![-1.0, 0.001, 1.0]] {
            let mut narrow = mk(&v);
            assert_eq!(log_axis(&mut narrow), None);
            assert_eq!(narrow[0].1.iter().map(|q| q.0).collect::<Vec<_>>(), v);
        }
    }

    #[test]
    fn series_group_by_the_other_parameters_and_sort_by_x() {
        let s = [
            sample(0.02, 0.1, 4.0),
            sample(0.01, 0.1, 3.0),
            sample(0.01, 1.0, 5.0),
        ];
        let all = series("eta", &s).unwrap();
        assert_eq!(all.len(), 2);
        assert_eq!(all[0].0, "sigma_um = 0.1");
        assert_eq!(
            all[0].1.iter().map(|p| p.0).collect::<Vec<_>>(),
            [0.01, 0.02]
        );
        assert_eq!(all[1].0, "sigma_um = 1");
        let e = series("tolerance_mm", &s).unwrap_err().to_string();
        assert!(
            e.contains("tolerance_mm") && e.contains("eta, sigma_um"),
            "{e}"
        );
    }

    fn sweep_summary(toml: &str) -> SweepSummary {
        let spec =
            ExperimentSpec::from_toml_str(&format!("name = \"s\"\ntrials = 10\n{toml}"), "s.toml")
                .unwrap();
        crate::experiment::sweep::run_sweep(&spec, 1, None).unwrap()
    }

    #[test]
    fn samples_from_a_sweep_summary() {
        let sweep = sweep_summary("[sweep]\neta = [0.01, 0.02]\n");
        let s = sweep_samples(&sweep);
        assert_eq!(s.len(), 2);
        for (sample, point) in s.iter().zip(&sweep.points) {
            assert_eq!(sample.values, point.values);
            assert_eq!(sample.mean_iterations, point.summary.iterations.mean);
            assert_eq!(
                sample.convergence_rate,
                point.summary.iterations.convergence_rate
            );
        }
        assert_eq!(s[1].values["eta"], 0.02);
        assert!(s[0].mean_iterations.is_some());
    }

    fn named(method: &str, psd: f64, mean: f64) -> SweepSample {
        SweepSample {
            values: BTreeMap::from([
                ("estimator".into(), method.into()),
                ("psd_noise_um".into(), psd.into()),
            ]),
            mean_iterations: Some(mean),
            convergence_rate: Some(0.5),
        }
    }

    #[test]
    fn a_named_parameter_labels_the_lines() {
        let s = [
            named("ml", 0.1, 4.0),
            named("paper", 0.1, 5.0),
            named("paper", 0.0, 3.0),
            named("ml", 0.0, 3.0),
        ];
        let all = series("psd_noise_um", &s).unwrap();
        let labels: Vec<&str> = all.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(labels, ["estimator = ml", "estimator = paper"]);
        assert_eq!(all[1].1.iter().map(|p| p.0).collect::<Vec<_>>(), [0.0, 0.1]);
        let svg = sweep_svg("psd_noise_um", &s).unwrap();
        assert!(
            svg.contains("estimator = paper"),
            "the legend names the lines"
        );
        // A named parameter is no x axis.
        let e = series("estimator", &s).unwrap_err().to_string();
        assert!(
            e.contains("'estimator'") && e.contains("names") && e.contains("psd_noise_um"),
            "{e}"
        );
    }

    #[test]
    fn named_values_are_read_from_a_sweep_summary() {
        let sweep = sweep_summary("[sweep]\nestimator = [\"ml\"]\npsd_noise_um = [0.1]\n");
        let s = sweep_samples(&sweep);
        assert_eq!(s[0].values["estimator"], "ml");
        assert_eq!(s[0].values["psd_noise_um"], 0.1);
    }
}
