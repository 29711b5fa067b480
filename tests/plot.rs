//! The SVG figures (`losloc::report::plot`): parsed as XML, they hold the expected series, axes, labels
//! and titles, their geometry follows the data (log scale, tolerance lines, bar heights), and the
//! same input gives the same bytes.

mod common;

use common::svg::{parse, Element};
use losloc::experiment::runner::{self, RunOptions, TrialContext};
use losloc::experiment::{ExperimentSpec, PoseSource};
use losloc::localization::IterationRecord;
use losloc::report::plot::{self, CaseShares, PlotError, SweepSample, Tolerance, AXIS_COLORS};
use losloc::report::read::SummaryFile;
use losloc::report::trial::TrialReport;
use losloc::summary::{Summary, TrialRange};
use losloc::Localizer;
use std::collections::BTreeMap;

fn hex(c: &plotters::style::RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

fn texts(els: &[Element]) -> Vec<&str> {
    els.iter()
        .filter(|e| e.name == "text")
        .map(|e| e.text.as_str())
        .collect()
}

fn title(els: &[Element]) -> &str {
    let t: Vec<&Element> = els.iter().filter(|e| e.name == "title").collect();
    assert_eq!(t.len(), 1, "one <title>");
    &t[0].text
}

/// Polylines of a colour with more than two points (legend swatches have two).
fn series<'a>(els: &'a [Element], color: &str) -> Vec<&'a Element> {
    els.iter()
        .filter(|e| e.name == "polyline" && e.attr("stroke") == color && e.points().len() > 2)
        .collect()
}

/// The y pixel of the dashed (tolerance) lines with x in `xs`: black horizontal polylines of a
/// few pixels, repeated at one y.
fn dashed_rows_in(els: &[Element], xs: std::ops::Range<i32>) -> Vec<i32> {
    let mut rows = BTreeMap::new();
    for e in els
        .iter()
        .filter(|e| e.name == "polyline" && e.attr("stroke") == "#000000")
    {
        let p = e.points();
        if p.len() == 2 && p[0].1 == p[1].1 && p[1].0 - p[0].0 <= 8 && xs.contains(&p[0].0) {
            *rows.entry(p[0].1).or_insert(0) += 1;
        }
    }
    rows.into_iter()
        .filter(|(_, n)| *n >= 5)
        .map(|(y, _)| y)
        .collect()
}

fn dashed_rows(els: &[Element]) -> Vec<i32> {
    dashed_rows_in(els, 0..i32::MAX)
}

fn spec(file: &str) -> ExperimentSpec {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(file);
    ExperimentSpec::from_file(&path).expect("shipped experiment")
}

/// The Table 1 noise experiment with `repeats` seeds, optionally measured `run_all` times.
fn noise_summary(repeats: u64, run_all: Option<usize>) -> Summary<ExperimentSpec> {
    let mut s = spec("paper-table1-noise.toml");
    if let PoseSource::Cases(c) = &mut s.poses {
        c.repeats = repeats;
    }
    s.trials = repeats;
    if let Some(n) = run_all {
        s.r#loop.run_all = true;
        s.r#loop.max_iterations = n;
    }
    let range = TrialRange {
        start: 0,
        end: s.trials(),
    };
    let opts = RunOptions {
        threads: 1,
        progress: None,
        rows: None,
        cancel: None,
    };
    let acc = runner::run(&s, range, opts).expect("runs");
    Summary::build(s, range, acc, false).expect("serializes")
}

fn table1_report() -> (TrialReport, Localizer) {
    let s = spec("paper-table1.toml");
    let ctx = TrialContext::new(&s);
    let p = ctx.poses(0).unwrap().input;
    let mut records: Vec<IterationRecord> = Vec::new();
    let (_, r) = ctx
        .run_trial(0, &mut Default::default(), &mut records)
        .unwrap();
    let cfg = ctx.localizer.config;
    let report = TrialReport::new(&p.start, &p.desired, &r, &records, |o| {
        cfg.within_tolerance(o)
    });
    (report, ctx.localizer)
}

#[test]
fn summary_figure_has_six_median_series_axes_tolerances_and_titles() {
    let s = noise_summary(60, Some(5));
    let svg = plot::summary_svg(&s).unwrap();
    let els = parse(&svg);
    assert_eq!(els[0].name, "svg");
    assert_eq!(title(&els), "paper-table1-noise (60 trials)");
    let t = texts(&els);
    for label in [
        "paper-table1-noise (60 trials)",
        "Translation: median |offset| (n: trials measured)",
        "Rotation: median |offset| (n: trials measured)",
        "|offset| [mm]",
        "|offset| [deg]",
        "measurement k",
        "x",
        "y",
        "z",
        "gamma",
        "beta",
        "alpha",
        "5-95% of trials",
        "tolerance 0.00012 mm",
        "tolerance 0.00035 deg",
        "measurement at convergence",
        "trials",
        "offset / tolerance",
    ] {
        assert!(t.contains(&label), "missing text {label:?} in {t:?}");
    }
    assert!(t
        .iter()
        .any(|x| x.starts_with("Convergence iteration (60 of 60 converged")));
    assert!(t.contains(&"n=60"), "trial counts per measurement");
    // Log-axis ticks.
    assert!(t.contains(&"1e-3") && t.contains(&"1e-1"), "{t:?}");
    // One median polyline per axis, one point per measurement, and a 5-95% band polygon each.
    for c in AXIS_COLORS {
        let lines = series(&els, &hex(&c));
        assert_eq!(lines.len(), 1, "one median series of colour {}", hex(&c));
        assert_eq!(lines[0].points().len(), 5);
        let bands = els
            .iter()
            .filter(|e| e.name == "polygon" && e.attr("fill") == hex(&c))
            .count();
        assert_eq!(bands, 1, "one band of colour {}", hex(&c));
    }
    // Two tolerance lines in the profile panels, and +-1 in the residual panel.
    assert_eq!(dashed_rows(&els).len(), 4, "{:?}", dashed_rows(&els));
}

#[test]
fn profile_is_on_a_log_scale_and_crosses_the_tolerance_where_the_data_do() {
    let (report, loc) = table1_report();
    let tol = Tolerance {
        mm: loc.config.tolerance_mm,
        deg: loc.config.tolerance_deg,
    };
    let svg = plot::trial_svg_with_tolerance(&report, tol).unwrap();
    let els = parse(&svg);
    assert!(title(&els).starts_with("Trial (0, 300, 0, 0, 0, 0) -> (9, 306, -10, -5, 7, -2)"));
    // Panels: translation left of x = 520, rotation right of it; one tolerance line each.
    let left = dashed_rows_in(&els, 0..520);
    let right = dashed_rows_in(&els, 520..1040);
    assert_eq!((left.len(), right.len()), (1, 1), "{left:?} {right:?}");
    for (axis, c) in AXIS_COLORS.iter().enumerate() {
        let line = series(&els, &hex(c));
        assert_eq!(line.len(), 1);
        let pts = line[0].points();
        assert_eq!(pts.len(), 5);
        // Each row is about -0.02 times the previous one: equal steps on a log axis (+-2 px),
        // which a linear axis would not give.
        let steps: Vec<i32> = pts.windows(2).map(|w| w[1].1 - w[0].1).collect();
        assert!(steps.iter().all(|d| *d > 20), "falling offsets: {steps:?}");
        assert!(
            steps.iter().all(|d| (d - steps[0]).abs() <= 2),
            "log scale: {steps:?}"
        );
        // Above the tolerance line (smaller pixel y) exactly where the offset exceeds it.
        let (t, y_tol) = if axis < 3 {
            (tol.mm, left[0])
        } else {
            (tol.deg, right[0])
        };
        for (it, p) in report.iterations.iter().zip(&pts) {
            assert_eq!(
                it.offset[axis].abs() > t,
                p.1 < y_tol,
                "axis {axis} k {}",
                it.iteration
            );
        }
    }
    // Filled markers for measurements within tolerance (3, 4, 5), open ones before.
    let circles: Vec<&Element> = els.iter().filter(|e| e.name == "circle").collect();
    let filled = circles.iter().filter(|e| e.attr("fill") != "none").count();
    assert_eq!(circles.len(), 30);
    assert_eq!(filled, 18);
    // Without the tolerance there is no dashed line.
    let plain = parse(&plot::trial_svg(&report).unwrap());
    assert!(dashed_rows(&plain).is_empty());
}

#[test]
fn histogram_bars_follow_the_counts() {
    let s = noise_summary(200, None);
    let els = parse(&plot::iterations_svg(&s).unwrap());
    let hist = &s.state.converged_at;
    let bars: Vec<&Element> = els
        .iter()
        .filter(|e| e.name == "rect" && e.attr("fill") == "#1F77B4")
        .collect();
    // Iterations 1 ..= max; then a grey bar for the trials that did not converge.
    let max = hist.max().unwrap();
    assert_eq!(bars.len(), max as usize);
    let h3 = bars[2].num("height");
    let h4 = bars[3].num("height");
    let (c3, c4) = (hist.get(3), hist.get(4));
    assert!(c3 > 0 && c4 > 0, "{c3} {c4}");
    let expect = h3 as f64 * c4 as f64 / c3 as f64;
    assert!((h4 as f64 - expect).abs() <= 1.5, "{h4} vs {expect}");
    assert_eq!(bars[0].num("height"), 0);
    let t = texts(&els);
    let share3 = format!("{c3} ({:.1}%)", 100.0 * c3 as f64 / 200.0);
    assert!(t.contains(&share3.as_str()), "{share3} in {t:?}");
    assert!(t.contains(&"not converged"));
}

#[test]
fn residual_boxes_are_within_the_tolerance() {
    let s = noise_summary(100, None);
    let els = parse(&plot::residuals_svg(&s).unwrap());
    let rows = dashed_rows(&els);
    assert_eq!(rows.len(), 2, "+-1 tolerance lines");
    for c in AXIS_COLORS {
        let whiskers: Vec<&Element> = els
            .iter()
            .filter(|e| e.name == "polyline" && e.attr("stroke") == hex(&c))
            .collect();
        assert_eq!(whiskers.len(), 1, "one whisker per axis");
        let p = whiskers[0].points();
        assert_eq!(p[0].0, p[1].0, "vertical");
        for (_, y) in p {
            assert!(y > rows[0] && y < rows[1], "5-95% inside +-1: {y} {rows:?}");
        }
        let boxes = els
            .iter()
            .filter(|e| e.name == "rect" && e.attr("fill") == hex(&c))
            .count();
        assert_eq!(boxes, 1, "one box per axis");
    }
    assert!(texts(&els).contains(&"gamma"));
}

#[test]
fn same_summary_same_bytes_and_different_summaries_differ() {
    let a = noise_summary(40, None);
    let b = noise_summary(40, None);
    assert_eq!(
        plot::summary_svg(&a).unwrap(),
        plot::summary_svg(&b).unwrap()
    );
    let c = noise_summary(41, None);
    assert_ne!(
        plot::summary_svg(&a).unwrap(),
        plot::summary_svg(&c).unwrap()
    );
}

#[test]
fn sweep_draws_one_line_per_other_parameter() {
    let sample = |eta: f64, sigma: f64| SweepSample {
        values: BTreeMap::from([
            ("eta".into(), eta.into()),
            ("sigma_um".into(), sigma.into()),
        ]),
        mean_iterations: Some(3.0 + 10.0 * eta + sigma),
        convergence_rate: Some(1.0 - sigma),
        converged: 1000,
        trials: 1000,
        truly_within: Some(0.9 - sigma),
    };
    let samples: Vec<SweepSample> = [0.01, 0.02, 0.03]
        .iter()
        .flat_map(|e| [0.1, 0.5].map(|s| sample(*e, s)))
        .collect();
    let els = parse(&plot::sweep_svg("eta", &samples).unwrap());
    assert_eq!(title(&els), "Sweep over eta (6 points)");
    let t = texts(&els);
    assert!(
        t.contains(&"sigma_um = 0.1") && t.contains(&"sigma_um = 0.5"),
        "{t:?}"
    );
    assert!(
        t.contains(&"Mean convergence iteration")
            && t.contains(&"Convergence rate")
            && t.contains(&"Truly within tolerance")
    );
    for c in &AXIS_COLORS[..2] {
        // One line in each of the three panels, three points each.
        let lines = series(&els, &hex(c));
        assert_eq!(lines.len(), 3, "{}", hex(c));
        assert!(lines.iter().all(|l| l.points().len() == 3));
    }
    // Separate summaries, the parameter read from their experiments.
    let s = noise_summary(20, None);
    let p = SweepSample::from_summary("actuation.sigma_um", &s).unwrap();
    assert_eq!(p.values["actuation.sigma_um"], 0.0333);
    let e = SweepSample::from_summary("actuation.sigma", &s).unwrap_err();
    assert!(e.to_string().contains("no key 'sigma'"), "{e}");
    let e = plot::sweep_svg("eta", &[]).unwrap_err();
    assert_eq!(
        e,
        PlotError::NoData {
            what: "sweep points"
        }
    );
}

#[test]
fn a_sweep_over_estimators_and_psd_noise_draws_a_line_per_estimator() {
    // Noise levels at which trials still converge, so that every point has a mean iteration.
    let spec = ExperimentSpec::from_toml_str(
        "name = \"s\"\ntrials = 20\n[sweep]\nestimator = [\"paper\", \"ml\"]\n\
         psd_noise_um = [0.0, 0.0003, 0.001]\n",
        "s.toml",
    )
    .unwrap();
    let out = losloc::experiment::sweep::run_sweep(&spec, 1, None).unwrap();
    let json: serde_json::Value = serde_json::from_str(&out.to_json().unwrap()).unwrap();
    assert_eq!(json["points"][3]["values"]["estimator"], "ml");
    assert_eq!(json["points"][3]["values"]["psd_noise_um"], 0.0);
    let SummaryFile::Sweep(read) = SummaryFile::parse("s.json", &out.to_json().unwrap()).unwrap()
    else {
        panic!("a sweep summary");
    };
    let samples = plot::sweep_samples(&read);
    assert_eq!(samples.len(), 6);
    let els = parse(&plot::sweep_svg("psd_noise_um", &samples).unwrap());
    assert_eq!(title(&els), "Sweep over psd_noise_um (6 points)");
    let t = texts(&els);
    assert!(
        t.contains(&"estimator = paper") && t.contains(&"estimator = ml"),
        "{t:?}"
    );
    for c in &AXIS_COLORS[..2] {
        let lines = series(&els, &hex(c));
        assert_eq!(lines.len(), 3, "{}", hex(c));
        assert!(lines.iter().all(|l| l.points().len() == 3));
    }
    let e = plot::sweep_svg("estimator", &samples).unwrap_err();
    assert!(e.to_string().contains("not numbers"), "{e}");
    // A named parameter read from a summary's experiment.
    let s = &out.points[3].summary;
    let p = SweepSample::from_summary("estimator.method", s).unwrap();
    assert_eq!(p.values["estimator.method"], "ml");
}

#[test]
fn case_shares_stack_to_the_full_height() {
    let cases: Vec<CaseShares> = (1..=4)
        .map(|i| CaseShares {
            label: i.to_string(),
            shares: [0.25 * (i - 1) as f64, 1.0 - 0.25 * (i - 1) as f64, 0.0, 0.0],
            note: if i == 2 { "4".into() } else { "3".into() },
        })
        .collect();
    let els = parse(&plot::case_shares_svg("B1 test", &cases).unwrap());
    assert_eq!(title(&els), "B1 test");
    // Bars left of the legend column (which starts at x = 870), one per case and share.
    let bars = |color: &str| -> Vec<&Element> {
        els.iter()
            .filter(|e| e.name == "rect" && e.attr("fill") == color && e.num("x") < 870)
            .collect()
    };
    let (green, orange) = (bars("#2CA02C"), bars("#FF7F0E"));
    assert_eq!(green.len(), 4);
    assert_eq!(orange.len(), 4);
    for i in 0..4 {
        let total = green[i].num("height") + orange[i].num("height");
        assert!(
            (total - orange[0].num("height")).abs() <= 1,
            "case {i}: {total}"
        );
    }
    assert!(green[3].num("height") > green[1].num("height"));
    let t = texts(&els);
    assert!(t.contains(&"converged at <= 3") && t.contains(&"not converged"));
    assert_eq!(
        t.iter().filter(|x| **x == "4").count(),
        2,
        "note and tick label"
    );
}

#[test]
fn nothing_to_draw_is_an_error() {
    let mut s = noise_summary(5, None);
    s.per_iteration.clear();
    assert_eq!(
        plot::profile_svg(&s).unwrap_err(),
        PlotError::NoData {
            what: "per_iteration"
        }
    );
    let (mut report, _) = table1_report();
    report.iterations.clear();
    assert!(matches!(
        plot::trial_svg(&report),
        Err(PlotError::NoData { .. })
    ));
    assert!(plot::case_shares_svg("t", &[]).is_err());
}

/// A sweep over `psd_noise_um` with two lines, the last point of the first line the mean of
/// `few` converged trials out of 5,000.
fn psd_sweep_samples(few: u64) -> Vec<SweepSample> {
    let mut out = Vec::new();
    for (m, method) in ["paper", "ml"].iter().enumerate() {
        for (i, psd) in [0.0, 0.001, 0.01, 0.1].iter().enumerate() {
            let converged = if m == 0 && i == 3 {
                few
            } else {
                4000 - 1000 * i as u64
            };
            out.push(SweepSample {
                values: BTreeMap::from([
                    ("estimator".into(), (*method).into()),
                    ("psd_noise_um".into(), (*psd).into()),
                ]),
                mean_iterations: Some(3.5 + i as f64),
                convergence_rate: Some(converged as f64 / 5000.0),
                converged,
                trials: 5000,
                truly_within: Some(converged as f64 / 5000.0),
            });
        }
    }
    out
}

#[test]
fn sweep_points_of_few_trials_are_hollow_and_show_their_n() {
    let els = parse(&plot::sweep_svg("psd_noise_um", &psd_sweep_samples(3)).unwrap());
    let color = hex(&AXIS_COLORS[0]);
    // Points in the panels (above the legend's strip, which has a swatch of each line).
    let circles = |fill: &str, stroke: &str| {
        els.iter()
            .filter(|e| e.name == "circle" && e.attr("fill") == fill && e.attr("stroke") == stroke)
            .filter(|e| e.num("cy") < 440)
            .count()
    };
    // One hollow point (the mean of 3 trials, left panel; its rate is of 5,000 trials), written
    // with its n; the other eleven of the line's twelve points (three panels) filled.
    assert_eq!(circles("none", &color), 1, "{els:?}");
    assert_eq!(circles(&color, "none"), 11);
    let t = texts(&els);
    assert_eq!(t.iter().filter(|s| s.starts_with("n=")).count(), 1, "{t:?}");
    assert!(t.contains(&"n=3"), "{t:?}");
    assert!(t
        .iter()
        .any(|s| s.starts_with("hollow: computed from fewer than 30")));
    // At the threshold, every point is filled and no key is drawn.
    let els = parse(&plot::sweep_svg("psd_noise_um", &psd_sweep_samples(30)).unwrap());
    let t = texts(&els);
    assert!(
        !t.iter()
            .any(|s| s.starts_with("n=") || s.starts_with("hollow")),
        "{t:?}"
    );
}

#[test]
fn sweep_legend_lies_below_every_panel_off_the_data() {
    let els = parse(&plot::sweep_svg("psd_noise_um", &psd_sweep_samples(3)).unwrap());
    // The lowest pixel of the data (lines and points) and of the axes' labels.
    let data_bottom = els
        .iter()
        .filter(|e| e.name == "polyline" && e.points().len() > 2)
        .flat_map(|e| e.points().into_iter().map(|p| p.1))
        .max()
        .expect("lines");
    let axis_label = els
        .iter()
        .find(|e| e.name == "text" && e.text.starts_with("PSD noise sigma [um]"))
        .expect("the x axis' label");
    for label in ["estimator = paper", "estimator = ml"] {
        let e = els
            .iter()
            .find(|e| e.name == "text" && e.text == label)
            .unwrap_or_else(|| panic!("{label} in the legend"));
        assert!(
            e.num("y") > data_bottom,
            "{label} at y {} over the data",
            e.num("y")
        );
        assert!(
            e.num("y") > axis_label.num("y"),
            "{label} above the axis label"
        );
    }
}

#[test]
fn sweep_axes_are_named_with_their_units() {
    assert_eq!(plot::axis_label("psd_noise_um"), "PSD noise sigma [um]");
    assert_eq!(
        plot::axis_label("actuation.sigma_um"),
        "actuation noise sigma [um]"
    );
    assert_eq!(plot::axis_label("eta"), "actuation error ratio eta [-]");
    assert_eq!(plot::axis_label("something_else"), "something_else");
    let t_of = |x: &str, s: &[SweepSample]| -> Vec<String> {
        texts(&parse(&plot::sweep_svg(x, s).unwrap()))
            .into_iter()
            .map(String::from)
            .collect()
    };
    let t = t_of("psd_noise_um", &psd_sweep_samples(3));
    // All three panels, on a log axis (the noise spans two decades).
    let n = t
        .iter()
        .filter(|s| *s == "PSD noise sigma [um] (log scale)")
        .count();
    assert_eq!(n, 3, "{t:?}");
    assert!(!t.iter().any(|s| s == "psd_noise_um"), "{t:?}");
}
