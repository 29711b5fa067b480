//! A sweep: the mean convergence iteration and the convergence rate against a swept parameter,
//! one line per combination of the other swept parameters.
//!
//! Samples come from a sweep summary's `points` (each with its `values` and `summary`:
//! [`sweep_samples`]) or from separate summaries, whose parameter is read from
//! each resolved experiment by a dotted key path such as `actuation.sigma_um`
//! ([`SweepSample::from_summary`]). The x axis is a numeric parameter; a named one (such as
//! `estimator`) labels the lines.
//!
//! The axes carry the parameter's name and unit ([`axis_label`]: `psd_noise_um` is
//! `"PSD noise sigma [um]"`); the legend lies below both panels, off the data; a point computed from fewer
//! than [`FEW_TRIALS`] trials (a mean iteration of few converged trials, a rate of few trials) is
//! drawn hollow, with its `n` beside it.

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
    /// Trials that converged: the `n` of the mean iteration.
    pub converged: u64,
    /// Trials: the `n` of the convergence rate.
    pub trials: u64,
    /// Share of trials whose true offset (true minus desired pose) is within the tolerance.
    pub truly_within: Option<f64>,
}

/// Below this many trials a point is drawn hollow, its `n` written beside it.
pub const FEW_TRIALS: u64 = 30;

/// The axis label of a swept parameter (a sweep key, or the last part of a dotted key path):
/// its name and unit, e.g. `"PSD noise sigma [um]"`; an unknown key is its own label.
pub fn axis_label(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let label = match last {
        "eta" => "actuation error ratio eta [-]",
        "sigma_um" => "actuation noise sigma [um]",
        "psd_noise_um" => "PSD noise sigma [um]",
        "psd_resolution_um" => "PSD resolution [um]",
        "pointing_noise_urad" => "pointing noise sigma [urad]",
        "readings_per_ray" => "readings per ray [-]",
        "tolerance_mm" => "tolerance [mm]",
        "tolerance_deg" => "tolerance [deg]",
        "target_half_spacing_mm" => "target half-spacing [mm]",
        "start_half_width_mm" => "start box half-width [mm]",
        "start_half_width_deg" => "start box half-width [deg]",
        "geometry_sigma_um" => "joint positions sigma [um]",
        "joint_offset_sigma_um" => "encoder zeros sigma [um]",
        "eta_sigma" => "eta sigma per joint [-]",
        "backlash_um" => "backlash [um]",
        "source_offset_sigma_um" => "source offset sigma [um]",
        "steering_gain_sigma" => "steering gain sigma [-]",
        "steering_offset_sigma_urad" => "steering offset sigma [urad]",
        "psd_offset_sigma_um" => "PSD offset sigma [um]",
        "psd_rotation_sigma_urad" => "PSD rotation sigma [urad]",
        "psd_scale_sigma" => "PSD scale sigma [-]",
        "psd_distortion_per_mm2" => "PSD distortion k [1/mm^2]",
        "calibration_poses" => "calibration campaign poses [-]",
        _ => return key.to_string(),
    };
    label.to_string()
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
            converged: summary.iterations.converged,
            trials: summary.trials,
            truly_within: summary.true_offset.within_tolerance.share_of_trials,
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

/// The samples of a sweep summary, one per point in its order; a point with a calibration study
/// gives two, its loop believing the model and its loop believing each trial's calibration (the
/// named parameter `belief`, `"model"` or `"calibrated"`, labels their lines).
pub fn sweep_samples(sweep: &SweepSummary) -> Vec<SweepSample> {
    let mut out = Vec::new();
    for p in &sweep.points {
        let s = &p.summary;
        let mut first = SweepSample {
            values: p.values.clone(),
            mean_iterations: s.iterations.mean,
            convergence_rate: s.iterations.convergence_rate,
            converged: s.iterations.converged,
            trials: s.trials,
            truly_within: s.true_offset.within_tolerance.share_of_trials,
        };
        let Some(c) = &s.calibration else {
            out.push(first);
            continue;
        };
        let belief = |name: &str| {
            let mut v = p.values.clone();
            v.insert("belief".into(), SweepValue::Text(name.into()));
            v
        };
        first.values = belief("model");
        let l = &c.calibrated_loop;
        out.push(first);
        out.push(SweepSample {
            values: belief("calibrated"),
            mean_iterations: l.iterations.mean,
            convergence_rate: l.iterations.convergence_rate,
            converged: l.iterations.converged,
            trials: l.outcomes.values().sum(),
            truly_within: l.true_offset.within_tolerance.share_of_trials,
        });
    }
    out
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

/// `(x, mean iterations, convergence rate, converged, trials, truly within tolerance)`.
type Row = (f64, Option<f64>, Option<f64>, u64, u64, Option<f64>);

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
        let point = (
            v,
            s.mean_iterations,
            s.convergence_rate,
            s.converged,
            s.trials,
            s.truly_within,
        );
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
    /// The number of trials the value was computed from.
    n: fn(&Row) -> u64,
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
    for (i, (_, pts)) in all.iter().enumerate() {
        draw_series(&mut chart, p, pts, i)?;
    }
    Ok(())
}

/// Line `index` of a panel: its points filled, or hollow with their `n` beside them when
/// computed from fewer than [`FEW_TRIALS`] trials (the `n` of the lines raised in turn, so that
/// two hollow points at one place keep their labels apart).
fn draw_series(
    chart: &mut SweepChart<'_, '_>,
    p: &Panel<'_>,
    pts: &[Row],
    index: usize,
) -> Result<(), PlotError> {
    let color = AXIS_COLORS[index % AXIS_COLORS.len()];
    let raise = 14 + 11 * (index % 3) as i32;
    let xy: Vec<((f64, f64), u64)> = pts
        .iter()
        .filter_map(|q| Some(((q.0, (p.pick)(q)?), (p.n)(q))))
        .collect();
    chart
        .draw_series(LineSeries::new(
            xy.iter().map(|(q, _)| *q),
            color.stroke_width(2),
        ))
        .map_err(drawing)?;
    let (many, few): (Vec<_>, Vec<_>) = xy.iter().partition(|(_, n)| *n >= FEW_TRIALS);
    chart
        .draw_series(many.iter().map(|(q, _)| Circle::new(*q, 4, color.filled())))
        .map_err(drawing)?;
    chart
        .draw_series(few.iter().map(|(q, n)| {
            EmptyElement::at(*q)
                + Circle::new((0, 0), 5, WHITE.filled())
                + Circle::new((0, 0), 5, color.stroke_width(2))
                + Text::new(
                    format!("n={n}"),
                    (7, -raise),
                    ("sans-serif", 11).into_font().color(&color),
                )
        }))
        .map_err(drawing)?;
    Ok(())
}

/// A sweep panel's chart: the swept parameter (or its log10) against a linear axis.
type SweepChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The height of one legend row, and of the strip's margins.
const LEGEND_ROW: u32 = 18;

/// The legend's rows: one per line (none for a single unlabelled line), then the hollow
/// points' key when a point is hollow.
fn legend_rows(all: &[Series]) -> Vec<(Option<RGBColor>, String)> {
    let mut rows: Vec<(Option<RGBColor>, String)> = all
        .iter()
        .enumerate()
        .filter(|(_, (l, _))| !l.is_empty())
        .map(|(i, (l, _))| (Some(AXIS_COLORS[i % AXIS_COLORS.len()]), l.clone()))
        .collect();
    let hollow = all
        .iter()
        .flat_map(|(_, p)| p.iter())
        .any(|q| (q.1.is_some() && q.3 < FEW_TRIALS) || (q.2.is_some() && q.4 < FEW_TRIALS));
    if hollow {
        rows.push((
            None,
            format!(
                "hollow: computed from fewer than {FEW_TRIALS} trials (n beside it: converged \
                 trials for the mean, all trials for the rate)"
            ),
        ));
    }
    rows
}

/// The legend, in two columns in its own strip below the panels (never over the data).
fn draw_legend(area: &Area<'_>, rows: &[(Option<RGBColor>, String)]) -> Result<(), PlotError> {
    let half = rows.iter().filter(|r| r.0.is_some()).count().div_ceil(2);
    for (i, (color, label)) in rows.iter().enumerate() {
        // Lines: the first half in the left column, the rest in the right; the key below them.
        let (x, row) = match color {
            Some(_) if i >= half => (PANEL_W as i32 + 60, i - half),
            Some(_) => (60, i),
            None => (60, half),
        };
        let row_y = 4 + row as i32 * LEGEND_ROW as i32;
        let mid = row_y + LEGEND_ROW as i32 / 2;
        if let Some(c) = color {
            area.draw(&PathElement::new(
                vec![(x, mid), (x + 24, mid)],
                c.stroke_width(2),
            ))
            .map_err(drawing)?;
            area.draw(&Circle::new((x + 12, mid), 4, c.filled()))
                .map_err(drawing)?;
        } else {
            area.draw(&Circle::new((x + 12, mid), 5, BLACK.stroke_width(2)))
                .map_err(drawing)?;
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 32, row_y + 3),
            ("sans-serif", 12).into_font(),
        ))
        .map_err(drawing)?;
    }
    Ok(())
}

/// Mean convergence iteration, convergence rate (on the estimate) and the share truly within
/// tolerance (the true offset's) against the swept parameter `x`, one line per combination of the
/// other swept parameters (samples in any order).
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
    let x_desc = axis_label(x);
    let mean = Panel {
        x_desc: &x_desc,
        title: "Mean convergence iteration",
        y_desc: "measurement at convergence",
        y: 0.0..top,
        pick: |q| q.1,
        n: |q| q.3,
    };
    let rate = Panel {
        x_desc: &x_desc,
        title: "Convergence rate",
        y_desc: "converged [%]",
        y: 0.0..105.0,
        pick: |q| q.2.map(|r| 100.0 * r),
        n: |q| q.4,
    };
    let truth = Panel {
        x_desc: &x_desc,
        title: "Truly within tolerance",
        y_desc: "true offset within tolerance [%]",
        y: 0.0..105.0,
        pick: |q| q.5.map(|r| 100.0 * r),
        n: |q| q.4,
    };
    let legend = legend_rows(&all);
    let colored = legend.iter().filter(|r| r.0.is_some()).count();
    let legend_h = match legend.len() {
        0 => 0,
        n => (colored.div_ceil(2) + n - colored) as u32 * LEGEND_ROW + 12,
    };
    render((3 * PANEL_W, PANEL_H + 40 + legend_h), &title, |root| {
        let (top, strip) = root.split_vertically(PANEL_H + 40);
        let panels = top.titled(&title, ("sans-serif", 22)).map_err(drawing)?;
        let (left, rest) = panels.split_horizontally(PANEL_W);
        let (middle, right) = rest.split_horizontally(PANEL_W);
        draw_panel(&left, &mean, &all, xr.clone(), log_zero)?;
        draw_panel(&middle, &rate, &all, xr.clone(), log_zero)?;
        draw_panel(&right, &truth, &all, xr, log_zero)?;
        draw_legend(&strip, &legend)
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
            truly_within: Some(1.0),
            converged: 100,
            trials: 100,
        }
    }

    #[test]
    fn the_x_axis_is_logarithmic_over_two_decades_with_zero_a_decade_left() {
        let mk = |xs: &[f64]| -> Vec<Series> {
            vec![(
                String::new(),
                xs.iter()
                    .map(|x| (*x, Some(1.0), Some(1.0), 100, 100, Some(1.0)))
                    .collect(),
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
            truly_within: Some(0.5),
            converged: 50,
            trials: 100,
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
